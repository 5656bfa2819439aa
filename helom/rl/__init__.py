"""RL algorithm package (pure PyTorch): PPO + DreamWaQ estimator + L2C2, structured after rsl_rl.

runner (loop, logging, checkpoints, export) -> algorithm (PPO, storage) -> models (actor-critic, estimator).
See README.md in this folder for the design and why rsl-rl-lib is not used.
"""

from .config import (
    CriticConfig,
    EstimatorConfig,
    L2C2Config,
    ModelConfig,
    PPOConfig,
    RunnerConfig,
    config_from_dict,
    config_to_dict,
    controller_config,
    planner_config,
)
from .env import VecEnv
from .estimator import DreamWaQEstimator
from .export import ExportedPolicy, export_policy, write_sidecar
from .history import ObservationHistory
from .models import ActorCritic, Critic, GaussianActor
from .normalizer import EmpiricalNormalizer
from .ppo import PPO, l2c2_smoothness_loss
from .rng import set_seed
from .runner import OnPolicyRunner
from .storage import RolloutStorage, compute_gae

__all__ = [
    "PPO",
    "ActorCritic",
    "Critic",
    "CriticConfig",
    "DreamWaQEstimator",
    "EmpiricalNormalizer",
    "EstimatorConfig",
    "ExportedPolicy",
    "GaussianActor",
    "L2C2Config",
    "ModelConfig",
    "ObservationHistory",
    "OnPolicyRunner",
    "PPOConfig",
    "RolloutStorage",
    "RunnerConfig",
    "VecEnv",
    "compute_gae",
    "config_from_dict",
    "config_to_dict",
    "controller_config",
    "export_policy",
    "l2c2_smoothness_loss",
    "planner_config",
    "set_seed",
    "write_sidecar",
]
