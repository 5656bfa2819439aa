"""A few fixed-seed CPU training iterations of both stages through scripts/train.py, as plain data.

`python tests/train/training_record.py OUT.json` writes them. tests/train/data/training_before.json was
written this way by the code before the one-config-tree refactor (issue 17 item 3: commit e457c5e, the
flags read by scripts/train.py's build_controller and helom/envs/planner_train.py's build_planner), and
tests/train/test_training_kept.py checks that today's code trains the same. Only the command line is
used (it did not change), so the same function ran on both.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import sys
import tempfile
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[2]
CONTROLLER_POLICY = "assets/checkpoints/controller/policy.pt"  # relative: the record holds no machine paths
NO_STAGGER = ["--env", "stagger_episodes=false"]

RUNS = {
    "controller": ["--num-envs", "8", "--iterations", "2"],
    "planner": [
        "--stage", "planner", "--controller", CONTROLLER_POLICY, "--num-envs", "8", "--iterations", "2",
        *NO_STAGGER,
    ],
    "planner_ablations": [
        "--stage", "planner", "--controller", CONTROLLER_POLICY, "--num-envs", "2", "--iterations", "1",
        "--steps-per-env", "4", "--seed", "3",
        "--no-curriculum", "--no-turn-reward", "--no-phase-weights", "--no-smoothness", *NO_STAGGER,
    ],
}  # fmt: skip
"""Run name -> scripts/train.py arguments (besides --device cpu --no-progress --log-dir). The planner
runs turn off the staggered first episodes (PlannerEnvConfig.stagger_episodes, added after the
record): with it off today's code must train exactly as the recorded one."""

TIMINGS = ("Perf/collection_time", "Perf/learn_time", "Perf/steps_per_s")
"""Metrics that are wall times, not training results."""


def _train_module():
    spec = importlib.util.spec_from_file_location("helom_train_cli", ROOT / "scripts" / "train.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def record(name: str) -> dict:
    """Train run `name` in a temporary folder; its metrics, a checksum of the final networks, the
    resolved config that the run saved beside its last checkpoint (and its train_config.json, if any)."""
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        log_dir = Path(tmp) / name
        with contextlib.chdir(ROOT):  # the controller's path is relative to the repository
            _train_module().main(["--device", "cpu", "--no-progress", "--log-dir", str(log_dir), *RUNS[name]])
        last = max(log_dir.glob("model_*.pt"), key=lambda p: int(p.stem.split("_")[1]))
        ckpt = torch.load(last, map_location="cpu", weights_only=True)
        config = json.loads(last.with_suffix(".json").read_text())
        tree = log_dir / "train_config.json"  # written since the one-config-tree refactor
        tree = json.loads(tree.read_text()) if tree.is_file() else None
    config.pop("torch_version", None)
    metrics = [{k: v for k, v in m.items() if k not in TIMINGS} for m in ckpt["metrics"]]
    params = ckpt["alg"]["actor_critic"]
    return {
        "metrics": metrics,
        "param_abs_sum": {k: float(v.double().abs().sum()) for k, v in params.items()},
        "config": config,
        **({"train_config": tree} if tree is not None else {}),
    }


if __name__ == "__main__":
    out = {name: record(name) for name in (sys.argv[2:] or RUNS)}
    Path(sys.argv[1]).write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(sys.argv[1])
