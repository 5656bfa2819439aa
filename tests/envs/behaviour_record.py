"""A few fixed-seed CPU steps of ControllerEnv and PlannerEnv (with the committed controller), as arrays.

`python tests/envs/behaviour_record.py OUT.npz` writes them; tests/envs/data/behaviour_before.npz was
written this way by the code before the locomotion core (commit 422ad6c, PlannerEnv driving ControllerEnv
through its private step), and tests/envs/test_behaviour_kept.py checks that today's code gives the same.
Only public env API is used, so the same function ran on both.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[2]
CONTROLLER_POLICY = ROOT / "assets" / "checkpoints" / "controller" / "policy.pt"


def _put(out: dict, name: str, t) -> None:
    out.setdefault(name, []).append(t.detach().cpu().numpy().astype(np.float64).copy())


def record_controller(steps: int = 6) -> dict[str, np.ndarray]:
    """2 worlds, time limit 4 steps (staggered starts: resets inside the window), random actions."""
    from helom.envs.controller import ControllerEnv, ControllerEnvConfig

    cfg = ControllerEnvConfig(num_envs=2, seed=1)
    cfg.termination = dataclasses.replace(cfg.termination, max_episode_steps=4)
    env = ControllerEnv(cfg)
    out: dict[str, list] = {}
    obs = env.reset()
    _put(out, "critic", obs["critic"])
    gen = torch.Generator().manual_seed(5)
    for _ in range(steps):
        obs, rew, done, extras = env.step(torch.randn(2, env.num_actions, generator=gen) * 0.5)
        _put(out, "critic", obs["critic"])
        _put(out, "reward", rew)
        _put(out, "done", done)
        _put(out, "time_outs", extras["time_outs"])
        _put(out, "qpos", env.sim.t.qpos)
    return {f"controller/{k}": np.stack(v) for k, v in out.items()}


def record_planner(steps: int = 7) -> dict[str, np.ndarray]:
    """2 worlds, 0.1 s episodes (a reset at step 5), the committed frozen controller, random actions."""
    from helom.envs.planner import PlannerEnv, PlannerEnvConfig
    from helom.envs.planner_train import load_frozen_policy
    from kernels.planner_rewards import PlannerTerminationConfig

    cfg = PlannerEnvConfig(
        num_envs=2,
        seed=4,
        termination=PlannerTerminationConfig(episode_length_s=0.1),
        stagger_episodes=False,  # recorded before the option existed
    )
    env = PlannerEnv(cfg, load_frozen_policy(CONTROLLER_POLICY))
    sim = env.inner.sim  # the locomotion core's simulator (old and new code alike)
    out: dict[str, list] = {}
    obs = env.reset()
    _put(out, "critic", obs["critic"])
    gen = torch.Generator().manual_seed(7)
    for _ in range(steps):
        obs, rew, done, extras = env.step(torch.rand(2, env.num_actions, generator=gen) * 2.4 - 1.2)
        _put(out, "critic", obs["critic"])
        _put(out, "reward", rew)
        _put(out, "done", done)
        _put(out, "time_outs", extras["time_outs"])
        _put(out, "qpos", sim.t.qpos)
        _put(out, "ctrl", sim.t.ctrl)
        _put(out, "episode_terms", torch.stack(list(extras["episode"].values())))
    return {f"planner/{k}": np.stack(v) for k, v in out.items()}


if __name__ == "__main__":
    torch.set_num_threads(1)
    np.savez_compressed(sys.argv[1], **record_controller(), **record_planner())
    print(sys.argv[1])
