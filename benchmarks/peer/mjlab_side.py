"""mjlab's side of the peer benchmark: its own Go1 task, env and rsl_rl runner (benchmarks/peer/protocol.py).

    MUJOCO_GL=disable PYTHONPATH=/tmp/site_mjlab:$PWD python -m benchmarks.peer.mjlab_side --device cuda

Runs with mjlab's site directory only (mjlab 1.6.0, mujoco 3.11, mujoco-warp 3.11, rsl-rl-lib 5.4.2):
it imports nothing of this project but protocol.py (standard library only). The env, runner and PPO
settings are mjlab's registered ones for the task, as its train script builds them (TF32 matmuls via
configure_torch_backends, rsl_rl's learn(init_at_random_ep_len=True)), except: the logger is
"tensorboard" with no log folder (no files, no W&B) and the seed comes from --seed.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import asdict

from benchmarks.peer import protocol as P


def run(a: argparse.Namespace) -> dict:
    os.environ.setdefault("MUJOCO_GL", "disable")  # no GL context: the benchmark renders nothing
    os.environ.setdefault("MJLAB_WARP_QUIET", "1")
    import mjlab.tasks  # noqa: F401  (registers the tasks)
    import torch
    from mjlab.envs import ManagerBasedRlEnv
    from mjlab.rl import RslRlVecEnvWrapper
    from mjlab.tasks.registry import load_env_cfg, load_rl_cfg, load_runner_cls
    from mjlab.utils.torch import configure_torch_backends

    if a.device == "cpu":
        torch.set_num_threads(1)
    device = "cuda:0" if a.device == "cuda" else a.device
    configure_torch_backends()
    env_cfg = load_env_cfg(P.TASK)
    env_cfg.scene.num_envs = a.num_envs
    env_cfg.seed = a.seed
    env = ManagerBasedRlEnv(cfg=env_cfg, device=device)
    rl_cfg = load_rl_cfg(P.TASK)
    rl_cfg.seed = a.seed
    agent = asdict(rl_cfg)
    agent["logger"] = "tensorboard"
    wrapped = RslRlVecEnvWrapper(env, clip_actions=rl_cfg.clip_actions)
    runner_cls = load_runner_cls(P.TASK)
    n = a.num_envs
    row: dict = {
        "stack": "mjlab",
        "task": P.TASK,
        "num_envs": n,
        "device": device,
        "versions": P.versions(["mjlab", "warp-lang", "mujoco", "mujoco-warp", "rsl-rl-lib", "torch"]),
        "naconmax": int(env.sim.wp_data.naconmax),
        "njmax": int(env.sim.wp_data.njmax),
        "cuda_graph": bool(getattr(env.sim, "use_cuda_graph", False)),
        "runner": f"{runner_cls.__module__}.{runner_cls.__qualname__}",
    }

    # physics only: decimation x sim.step() (one captured mjwarp.step graph each, on CUDA)
    sim, decimation = env.sim, env_cfg.decimation

    def physics() -> None:
        for _ in range(decimation):
            sim.step()

    for _ in range(max(2, a.warmup_steps // 4)):
        physics()
    row["physics"] = P.rate(n, a.physics_steps, P.timed(device, a.physics_steps, physics))
    row["physics"]["physics_steps_per_s"] = row["physics"]["env_steps_per_s"] * decimation

    runner = runner_cls(wrapped, agent, None, device)
    policy = runner.get_inference_policy(device)
    state = {"obs": wrapped.get_observations()}

    def collect() -> None:
        with torch.inference_mode():
            state["obs"] = wrapped.step(policy(state["obs"]))[0]

    for _ in range(a.warmup_steps):
        collect()
    row["collection"] = P.rate(n, a.collect_steps, P.timed(device, a.collect_steps, collect))

    if a.train_iterations > 0:
        runner.learn(a.train_warmup, init_at_random_ep_len=True)
        steps_per_it = n * agent["num_steps_per_env"]
        secs = P.timed(device, 1, lambda: runner.learn(a.train_iterations))
        row["training"] = {
            "iterations": a.train_iterations,
            "env_steps": steps_per_it * a.train_iterations,
            "seconds": secs,
            "env_steps_per_s": steps_per_it * a.train_iterations / secs,
            "tf32": True,
        }
    row["machine"] = P.machine(a.device)
    row["module_paths"] = P.module_paths(["warp", "mujoco", "mujoco_warp", "torch"])
    return row


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    P.add_arguments(p)
    a = p.parse_args(argv)
    P.emit(run(a), a.out)


if __name__ == "__main__":
    main(sys.argv[1:])
