"""Benchmark end-to-end Controller training (collection + PPO/estimator update), env steps/s.

    python scripts/bench_train.py --device cuda --num-envs 4096 16384 --iterations 20
Builds the same runner as `scripts/train.py` (default PPO config: 24 steps per env, 5 epochs x 4
mini-batches), runs `--warmup` iterations (CUDA graph capture, allocator warm-up), then times
`--iterations` more with the device synchronized at both ends.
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

import train  # noqa: E402  (scripts/train.py: the runner a training run uses)


def bench(num_envs: int, device: str, iterations: int, warmup: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        a = train.parse_args(["--device", device, "--num-envs", str(num_envs), "--no-progress"])
        a.save_interval = 10**9  # no checkpoint inside the timed window
        runner, env = train.build_controller(device, num_envs, a, Path(tmp))
        runner.learn(warmup)
        wp.synchronize_device(env.sim.device)
        steps0, t0 = runner.total_env_steps, time.perf_counter()
        runner.learn(iterations)
        wp.synchronize_device(env.sim.device)
        dt = time.perf_counter() - t0
        steps = runner.total_env_steps - steps0
    return {
        "num_envs": num_envs,
        "device": device,
        "iterations": iterations,
        "seconds_per_iteration": dt / iterations,
        "train_env_steps_per_s": steps / dt,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default="cpu")
    p.add_argument("--num-envs", type=int, nargs="+", default=[16])
    p.add_argument("--iterations", type=int, default=None, help="timed iterations (cpu 2, cuda 20)")
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--out", default=None, help="append one JSON line per size here")
    a = p.parse_args()
    iterations = a.iterations or (2 if a.device == "cpu" else 20)
    for n in a.num_envs:
        r = bench(n, a.device, iterations, a.warmup)
        r.update(date=date.today().isoformat(), torch=torch.__version__)
        if a.device != "cpu":
            r["gpu"] = torch.cuda.get_device_name(0)
        print(json.dumps(r))
        if a.out:
            with open(a.out, "a") as f:
                f.write(json.dumps(r) + "\n")


if __name__ == "__main__":
    main()
