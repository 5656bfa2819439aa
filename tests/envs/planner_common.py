"""What the PlannerEnv tests share (test_planner_env, test_planner_disturb, test_planner_graph): a random
controller exported as `OnPolicyRunner.export` does (TorchScript + sidecar with the Controller task's
export_info, so the loading path is the real one) and small array helpers."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import torch

from helom.envs.controller import ControllerEnv, ControllerEnvConfig
from helom.model.scene import SceneConfig
from helom.rl.config import controller_config
from helom.rl.estimator import DreamWaQEstimator
from helom.rl.export import export_policy
from helom.rl.models import ActorCritic

N = 4
"""Worlds of the tests' PlannerEnv."""


def export_random_controller(out: Path) -> Path:
    """A random controller (DreamWaQ estimator, H = 11) exported with the Controller task's sidecar."""
    torch.manual_seed(0)
    cenv = ControllerEnv(ControllerEnvConfig(num_envs=1), SceneConfig(with_object=False))
    cfg = controller_config()
    model = dataclasses.replace(cfg.model, actor_hidden_dims=[32], critic_hidden_dims=[32])
    est_cfg = dataclasses.replace(cfg.estimator, encoder_hidden_dims=[32], decoder_hidden_dims=[32])
    est = DreamWaQEstimator(est_cfg, cenv.obs_dims["policy"])
    ac = ActorCritic(model, cenv.obs_dims, cenv.num_actions, est.output_dim)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "ONNX export skipped" where the onnx package is absent
        export_policy(ac, est, out, env_info=cenv.export_info())
    return out


def to_np(t: torch.Tensor) -> np.ndarray:
    return t.detach().cpu().numpy().astype(np.float64)


def yaw(q: np.ndarray) -> np.ndarray:
    """ZYX yaw of (w, x, y, z) quaternions (..., 4)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi
