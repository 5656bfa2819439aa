"""Same state, same numbers? mjlab's and this project's Go1 task evaluated on one snapshot (CPU, two steps).

    MUJOCO_GL=disable PYTHONPATH=SITE_MJLAB:$PWD python -m benchmarks.peer.crosscheck dump  --out snap.npz
    PYTHONPATH=$PWD python -m benchmarks.peer.crosscheck compare --snapshot snap.npz

`dump` (mjlab's stack) steps mjlab's env with random actions, then, on the state reached, recomputes
kinematics, sensors and the critic observation and reward terms, and saves the state (qpos, qvel, ctrl,
command, actions, foot contact/air timers, swing peaks) with mjlab's numbers. `compare` (this stack) loads
that state into Go1VelocityEnv, runs mj_forward and its observation and reward kernels, and prints the
largest differences per observation group and reward term (our terms x weight vs mjlab's weight x term).
Differences come from the two simulators' versions (mujoco-warp 3.11 / 4.0: contact forces after the
solver), not from the task definition, where the check is meant to be exact.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from benchmarks.peer.task_config import ACTOR_OBS, CRITIC_EXTRA_OBS


def dump(out: Path, num_envs: int, steps: int, seed: int) -> None:
    os.environ.setdefault("MUJOCO_GL", "disable")
    import mjlab.tasks  # noqa: F401
    import torch
    from mjlab.envs import ManagerBasedRlEnv
    from mjlab.tasks.registry import load_env_cfg

    torch.manual_seed(seed)
    cfg = load_env_cfg("Mjlab-Velocity-Flat-Unitree-Go1")
    cfg.scene.num_envs = num_envs
    cfg.seed = seed
    env = ManagerBasedRlEnv(cfg=cfg, device="cpu")
    env.reset()
    for _ in range(steps):
        env.step(0.5 * torch.randn(num_envs, 12))
    env.sim.forward()
    env.sim.sense()
    # As after a step in which some world was reset (every step at thousands of worlds): mjlab's contact
    # sensor drops its per-substep copy and reads the sensors as they are after mj_forward.
    env.scene["feet_ground_contact"]._invalidate_cache()
    feet = env.scene["feet_ground_contact"]._air_time_state
    names = list(env.reward_manager._term_names)
    swing = env.reward_manager._term_cfgs[names.index("foot_swing_height")].func
    d = env.sim.data
    snap = {
        "qpos": d.qpos.cpu().numpy(),
        "qvel": d.qvel.cpu().numpy(),
        "ctrl": d.ctrl.cpu().numpy(),
        "qacc_warmstart": d.qacc_warmstart.cpu().numpy(),
        "sensordata": d.sensordata.cpu().numpy(),
        "command": env.command_manager.get_command("twist").cpu().numpy(),
        "action": env.action_manager.action.cpu().numpy(),
        "last_action": env.action_manager.prev_action.cpu().numpy(),
        "contact_time": feet.current_contact_time.cpu().numpy(),
        "air_time": feet.current_air_time.cpu().numpy(),
        "peak": swing.peak_heights.cpu().numpy(),
    }
    # update_history=True: recompute (without it, compute() returns the observations of the last step)
    snap["critic"] = env.observation_manager.compute(update_history=True)["critic"].cpu().numpy()
    env.reward_manager.compute(dt=env.step_dt)
    step = env.reward_manager._step_reward.cpu().numpy()  # weight x term (no dt), per term
    snap["reward_names"] = np.array(names)
    snap["reward_weighted"] = step
    np.savez(out, **snap)
    print(f"dumped {num_envs} worlds after {steps} steps to {out}")


def compare(snapshot: Path) -> dict[str, float]:
    import mujoco_warp as mjw
    import warp as wp

    from benchmarks.peer import kernels_signals as KS
    from benchmarks.peer.go1_env import Go1EnvConfig, Go1VelocityEnv

    s = np.load(snapshot)
    n = s["qpos"].shape[0]
    env = Go1VelocityEnv(Go1EnvConfig(num_envs=n))
    d = env.sim.d
    for name in ("qpos", "qvel", "ctrl", "qacc_warmstart"):
        getattr(d, name).assign(s[name].astype(np.float32))
    for name, arr in (
        ("command", env.command),
        ("action", env.action),
        ("last_action", env.last_action),
        ("contact_time", env.contact),
        ("air_time", env.air),
        ("peak", env.peak),
    ):
        arr.assign(s[name].astype(np.float32))
    with wp.ScopedDevice(env.sim.device):
        mjw.forward(env.sim.m, d)
        env._observe()
        env._rewards()
    ours = env.critic.numpy()
    out: dict[str, float] = {}
    col = 0
    for name, size in (*ACTOR_OBS, *CRITIC_EXTRA_OBS):
        out[f"obs.{name}"] = float(np.abs(ours[:, col : col + size] - s["critic"][:, col : col + size]).max())
        col += size
    weights = np.array([getattr(env.cfg.task.rewards, "w_" + t) for t in KS.REWARD_TERMS])
    terms = env.terms.numpy() * weights
    names = list(s["reward_names"])
    for k, t in enumerate(KS.REWARD_TERMS):
        ref = s["reward_weighted"][:, names.index(t)]
        out[f"reward.{t}"] = float(np.abs(terms[:, k] - ref).max())
        out[f"reward.{t}.scale"] = float(np.abs(ref).max())
    for k, v in out.items():
        print(f"{k:40s} {v:.3g}")
    return out


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    a_dump = sub.add_parser("dump")
    a_dump.add_argument("--out", type=Path, required=True)
    a_dump.add_argument("--num-envs", type=int, default=8)
    a_dump.add_argument("--steps", type=int, default=40)
    a_dump.add_argument("--seed", type=int, default=3)
    a_cmp = sub.add_parser("compare")
    a_cmp.add_argument("--snapshot", type=Path, required=True)
    a = p.parse_args(argv)
    if a.cmd == "dump":
        dump(a.out, a.num_envs, a.steps, a.seed)
    else:
        compare(a.snapshot)


if __name__ == "__main__":
    main(sys.argv[1:])
