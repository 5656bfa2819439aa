"""What both sides of the peer benchmark measure, and how (imported by helom_side.py and mjlab_side.py).

Each side runs in its own process with its own site directory and prints one JSON row. Three phases,
each timed on the wall clock between two device-wide synchronizations (torch.cuda.synchronize waits for
every stream, Warp's included), after warm-up steps that compile kernels and capture graphs:

    physics     `decimation` physics steps per env step, nothing else (each stack's own graphs)
    collection  env steps with a deterministic forward pass of the trained-size actor per step:
                sim + observations + rewards + resets + policy inference, as in a rollout
    training    whole PPO iterations of each stack's own runner (24 steps per env, 5 epochs x 4
                mini-batches, [512, 256, 128] ELU actor and critic with observation normalization)

Rates are env steps per second (all worlds): num_envs * steps / seconds.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

TASK = "Mjlab-Velocity-Flat-Unitree-Go1"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments both sides take (scripts/bench_peer.py passes the same values to both)."""
    p.add_argument("--device", default="cuda", help="'cuda' or 'cpu'")
    p.add_argument("--num-envs", type=int, default=4096)
    p.add_argument("--physics-steps", type=int, default=100, help="env steps of the physics-only phase")
    p.add_argument("--collect-steps", type=int, default=200, help="env steps of the collection phase")
    p.add_argument("--warmup-steps", type=int, default=20, help="untimed env steps before each phase")
    p.add_argument("--train-iterations", type=int, default=10, help="timed PPO iterations (0: skip)")
    p.add_argument("--train-warmup", type=int, default=2, help="untimed PPO iterations before them")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", type=Path, default=None, help="write the JSON row here too")


def versions(names: list[str]) -> dict[str, str | None]:
    """Installed distribution versions (None when not installed)."""
    out: dict[str, str | None] = {}
    for n in names:
        try:
            out[n] = metadata.version(n)
        except metadata.PackageNotFoundError:
            out[n] = None
    return out


def module_paths(names: list[str]) -> dict[str, str | None]:
    """Where each imported module was loaded from: shows which site directory a side ran on."""
    import sys

    return {n: getattr(sys.modules.get(n), "__file__", None) for n in names}


def sync(device: str) -> None:
    import torch

    if str(device).startswith("cuda"):
        torch.cuda.synchronize()


def timed(device: str, steps: int, fn: Callable[[], None]) -> float:
    """Seconds for `steps` calls of fn, synchronized at both ends."""
    sync(device)
    t0 = time.perf_counter()
    for _ in range(steps):
        fn()
    sync(device)
    return time.perf_counter() - t0


def rate(num_envs: int, steps: int, seconds: float) -> dict[str, float]:
    return {"env_steps": num_envs * steps, "seconds": seconds, "env_steps_per_s": num_envs * steps / seconds}


def machine(device: str) -> dict[str, Any]:
    import torch

    info: dict[str, Any] = {"python": platform.python_version(), "host": platform.node()}
    if str(device).startswith("cuda"):
        info["gpu"] = torch.cuda.get_device_name(0)
        free, total = torch.cuda.mem_get_info()
        info["gpu_memory_used_mib"] = round((total - free) / 2**20)
    return info


def emit(row: dict[str, Any], out: Path | None) -> None:
    """Print the row as one JSON line (the orchestrator reads the last line starting with '{')."""
    row.setdefault("date", datetime.now(UTC).isoformat(timespec="seconds"))
    text = json.dumps(row)
    print(text, flush=True)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text + "\n")
