"""The env and OnPolicyRunner of each training stage, from its resolved tree (helom/train/config.py).

    cfg = train_config("controller", sets=["runner.save_interval=50"]).resolved()
    runner, env = build_controller(cfg, log_dir)
    runner.learn(cfg.iterations)

Each run's checkpoints carry the resolved learner config and the env's record (model_<N>.json beside
each, helom/rl/runner.py); scripts/train.py also writes the whole tree as <log-dir>/train_config.json.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from helom.envs.controller import ControllerEnv
    from helom.envs.planner import PlannerEnv
    from helom.rl.runner import OnPolicyRunner
    from helom.train.config import ControllerTrainConfig, PlannerTrainConfig, TrainConfig


def build_controller(
    cfg: ControllerTrainConfig, log_dir: str | Path | None = None
) -> tuple[OnPolicyRunner, ControllerEnv]:
    """ControllerEnv on `cfg.env` with the actuator model `cfg.actuator` attached, and its runner.

    `cfg` must be resolved (`cfg.resolved()`); raises ValueError for a bad actuator model (checked
    before the env is built)."""
    from helom.envs.controller import ControllerEnv
    from helom.rl.runner import OnPolicyRunner
    from helom.sim.actuator_options import ActuatorModel

    _check_resolved(cfg)
    actuators = ActuatorModel.from_config(cfg.actuator)
    env_cfg = copy.deepcopy(cfg.env)  # the env writes its stream seeds into its config
    env = ControllerEnv(env_cfg)
    env_record = dataclasses.asdict(env_cfg)
    env_record.update(actuators.attach(env.sim))
    runner = OnPolicyRunner(env, copy.deepcopy(cfg.runner), log_dir=log_dir, env_cfg=env_record)
    return runner, env


def build_planner(
    cfg: PlannerTrainConfig, log_dir: str | Path | None = None
) -> tuple[OnPolicyRunner, PlannerEnv]:
    """PlannerEnv on `cfg.env` over the frozen controller `cfg.controller`, and its runner.

    `cfg` must be resolved (`cfg.resolved()`); raises ValueError without a controller."""
    from helom.envs.planner import PlannerEnv
    from helom.envs.planner_train import load_frozen_policy
    from helom.rl.runner import OnPolicyRunner

    _check_resolved(cfg)
    if cfg.controller is None:
        raise ValueError(
            "PlannerTrainConfig.controller: the frozen controller (an exported policy.pt or a checkpoint) "
            "is required (scripts/train.py --controller)"
        )
    controller = load_frozen_policy(cfg.controller, cfg.env.device, role="controller")
    env = PlannerEnv(copy.deepcopy(cfg.env), controller)
    runner = OnPolicyRunner(env, copy.deepcopy(cfg.runner), log_dir=log_dir, env_cfg=env.config_dict())
    return runner, env


def build(cfg: TrainConfig, log_dir: str | Path | None = None):
    """`build_controller` or `build_planner` by the tree's stage; returns (runner, env)."""
    if cfg.stage == "controller":
        return build_controller(cfg, log_dir)
    return build_planner(cfg, log_dir)


def _check_resolved(cfg: TrainConfig) -> None:
    if cfg.num_envs is None or cfg.iterations is None or cfg.env.seed != cfg.seed:
        raise ValueError(f"{type(cfg).__name__}: build from cfg.resolved() (device defaults, derived seeds)")
