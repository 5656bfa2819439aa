"""The training loop around `OnPolicyRunner.learn`: chunks that end a wall-time budget with a checkpoint,
policy snapshots, the tree saved beside the run."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from helom.train.config import TrainConfig


def snapshot_exporter(runner, directory: Path):
    """Callable that exports the current policy to directory/it_<N>/ with the training wall time so far."""
    t0 = time.monotonic()

    def export() -> None:
        out = directory / f"it_{runner.iteration}"
        runner.export(out, onnx=False)
        info = {
            "iteration": runner.iteration,
            "env_steps": runner.total_env_steps,
            "wall_s": time.monotonic() - t0,
        }
        (out / "snapshot.json").write_text(json.dumps(info))

    return export


def snapshot_dirs(root: Path) -> list[Path]:
    """The it_<N>/ folders under `root` that `snapshot_exporter` completed (policy.pt and snapshot.json),
    in iteration order; FileNotFoundError naming `root` when there are none."""
    root = Path(root)
    dirs = [d for d in root.glob("it_*") if (d / "policy.pt").is_file() and (d / "snapshot.json").is_file()]
    if not dirs:
        raise FileNotFoundError(f"{root}: no it_<N>/ folders with policy.pt and snapshot.json")
    return sorted(dirs, key=lambda d: int(d.name.split("_", 1)[1]))


def learn(runner, iterations: int, max_minutes: float | None, chunk: int, ctx=None, on_chunk=None) -> None:
    """Run `iterations` PPO iterations, in chunks so that a wall-time budget ends with a checkpoint.

    chunk: iterations between budget checks (runner.save_interval: the runner saves at each chunk's end).
    ctx: the DistributedContext of a multi-rank run; rank 0's clock decides the stop for all ranks.
    on_chunk: called after every chunk (e.g. to export a policy snapshot)."""
    if max_minutes is None and on_chunk is None:
        runner.learn(iterations)
        return
    t0, done = time.monotonic(), 0
    while done < iterations:
        n = min(chunk, iterations - done)
        t_chunk = time.monotonic()
        records = runner.learn(n)
        if on_chunk is not None:
            on_chunk()
        first, done = done == 0, done + n
        if max_minutes is None:
            continue
        per_chunk = _next_chunk_minutes(time.monotonic() - t_chunk, records, n, chunk, first)
        spent = (time.monotonic() - t0) / 60
        stop = spent + per_chunk > max_minutes
        if ctx is not None:
            stop = ctx.agree(stop)
        if stop:
            print(f"stopping after {done} iterations: {spent:.1f} of {max_minutes} minutes used")
            break


def _next_chunk_minutes(seconds: float, records, n: int, chunk: int, first: bool) -> float:
    """Minutes the next chunk of `chunk` iterations will take, from the one just run (`seconds` of wall
    time for `n` iterations, their metric records). The run's first iteration carries Warp's kernel
    compilation and the CUDA-graph capture (minutes on a bare machine, e.g. 2.4 of a 16384-env planner's
    first 3.4); counted as a steady iteration it would end a short budget after one chunk, so the first
    chunk's estimate scales its other iterations (with the chunk's save and export time) instead."""
    if first and n > 1 and records:
        r = records[0]
        t_first = (r.get("Perf/collection_time") or 0.0) + (r.get("Perf/learn_time") or 0.0)
        seconds = max(seconds - t_first, 0.0) * n / (n - 1)
    return seconds * chunk / max(n, 1) / 60


def train(runner, cfg: TrainConfig, log_dir: Path | None, ctx=None) -> None:
    """`learn` as the resolved tree `cfg` says (iterations, budget, snapshots into log_dir/snapshots;
    snapshots are not taken in a distributed run)."""
    on_chunk = None
    if cfg.snapshots and log_dir is not None and ctx is None:
        on_chunk = snapshot_exporter(runner, Path(log_dir) / "snapshots")
    learn(runner, cfg.iterations, cfg.max_minutes, cfg.runner.save_interval, ctx, on_chunk)


def save_train_config(cfg: TrainConfig, log_dir: Path) -> Path:
    """Write the resolved tree as log_dir/train_config.json (the checkpoints' JSON holds runner and env)."""
    path = Path(log_dir) / "train_config.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(cfg.to_dict(), indent=2, default=str) + "\n")
    return path
