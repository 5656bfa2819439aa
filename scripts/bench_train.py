"""Benchmark end-to-end training (collection + PPO/estimator or L2C2 update), env steps/s.

    python scripts/bench_train.py --device cuda --num-envs 4096 16384 --iterations 20
    python scripts/bench_train.py --stage planner --controller assets/checkpoints/controller/policy.pt \
        --device cuda --num-envs 4096 --iterations 10
Builds the same runner as `scripts/train.py` (default PPO config: 24 steps per env, 5 epochs x 4
mini-batches), runs `--warmup` iterations (CUDA graph capture, allocator warm-up), then times
`--iterations` more with the device synchronized at both ends. Each row says whether the env's step
ran as CUDA graphs (`cuda_graphs`: false on the CPU, or after failed captures) and how (`graph_mode`:
"graph" = the whole step one graph, the planner's frozen controller network included; "segments" =
Warp graphs around an eager network, after a failed whole-step capture; "eager"), and whether the
PPO update's matrix products ran in TF32 (`update_tf32`: PPOConfig.tf32, CUDA only).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

import torch
import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parent))

import train  # noqa: E402  (scripts/train.py: the config a training run uses)

from helom.train.build import build  # noqa: E402


def bench(
    num_envs: int,
    device: str,
    iterations: int,
    warmup: int,
    stage: str = "controller",
    controller: str | None = None,
) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        args = ["--device", device, "--num-envs", str(num_envs), "--no-progress", "--stage", stage]
        args += ["--save-interval", str(10**9)]  # no checkpoint inside the timed window
        a = train.parse_args(args + (["--controller", controller] if controller else []))
        runner, env = build(train.train_config_from_args(a).resolved(), Path(tmp))
        sim = env.core.sim if stage == "planner" else env.sim
        runner.learn(warmup)
        wp.synchronize_device(sim.device)
        steps0, t0 = runner.total_env_steps, time.perf_counter()
        runner.learn(iterations)
        wp.synchronize_device(sim.device)
        dt = time.perf_counter() - t0
        steps = runner.total_env_steps - steps0
        used_graphs, mode = bool(env.uses_cuda_graphs), env.graph_mode  # after any capture fallback
        steps_per_env = runner.cfg.num_steps_per_env
        update_tf32 = runner.cfg.ppo.tf32 and wp.get_device(sim.device).is_cuda  # as PPO.update decides
    return {
        "stage": stage,
        "cuda_graphs": used_graphs,
        "graph_mode": mode,
        "update_tf32": update_tf32,
        "num_envs": num_envs,
        "device": device,
        "iterations": iterations,
        "steps_per_env": steps_per_env,
        "env_steps": steps,
        "seconds_per_iteration": dt / iterations,
        "train_env_steps_per_s": steps / dt,
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--stage", choices=["controller", "planner"], default="controller")
    p.add_argument("--controller", default=None, help="planner stage: the frozen controller (as train.py)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--num-envs", type=int, nargs="+", default=[16])
    p.add_argument("--iterations", type=int, default=None, help="timed iterations (cpu 2, cuda 20)")
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--out", default=None, help="append one JSON line per size here")
    a = p.parse_args(argv)
    if a.stage == "planner" and a.controller is None:
        p.error("--stage planner needs --controller (an exported controller policy.pt or checkpoint)")
    iterations = a.iterations or (2 if a.device == "cpu" else 20)
    for n in a.num_envs:
        r = bench(n, a.device, iterations, a.warmup, a.stage, a.controller)
        r.update(date=date.today().isoformat(), torch=torch.__version__)
        if a.device != "cpu":
            r["gpu"] = torch.cuda.get_device_name(0)
        print(json.dumps(r))
        if a.out:
            with open(a.out, "a") as f:
                f.write(json.dumps(r) + "\n")


if __name__ == "__main__":
    main()
