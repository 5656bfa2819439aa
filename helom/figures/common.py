"""What every figure part shares: its context (options, paths, provenance), sidecars, atomic writes."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from helom import ASSETS, REPO_ROOT, repo_relative

CONTROLLER_HYBRID = ASSETS / "checkpoints" / "controller_hybrid" / "export" / "policy.pt"
"""Default HeLoM (hybrid) controller: actuator network on the walking legs, PD on the front legs
(`VARIANTS=controller_hybrid bash scripts/device/controllers.sh`, landed by scripts/device/land_run.py)."""
CONTROLLER_ACNET_ALL = ASSETS / "checkpoints" / "controller_acnet_all" / "export" / "policy.pt"
"""Default AcNet-only controller: actuator network on all 18 joints (`VARIANTS=controller_acnet_all`)."""


class Skip(Exception):
    """A part cannot be made with what this checkout has (no checkpoint, no GL, no data): not an error."""


@dataclass
class Sizes:
    """Run sizes of every part; `quick` picks the small set (see `sizes_for`)."""

    table1_episodes: int
    table1_seconds: float
    tracking_envs: int
    tracking_seconds: float
    tracking_hold: float
    tracking_settle: float
    tracking_mujoco_episodes: int
    """Table II's plain-MuJoCo column (helom.eval.deployed): episodes per draw; 0 leaves it out."""
    push_seconds: float
    walk_seconds: float
    sim2real_iters: int
    width: int
    height: int


def sizes_for(quick: bool, device: str) -> Sizes:
    """Defaults: the paper's sizes (Table I: 1000 episodes) or a quick set for a 2-core CPU."""
    gpu = device != "cpu"
    if quick:
        return Sizes(
            table1_episodes=64 if gpu else 16,
            table1_seconds=25.0,
            tracking_envs=68 if gpu else 17,  # multiples of the 17 draws (helom/eval/rows.py)
            tracking_seconds=3.0,
            tracking_hold=1.5,
            tracking_settle=0.5,
            tracking_mujoco_episodes=1,
            push_seconds=15.0,
            walk_seconds=6.0,
            sim2real_iters=150,
            width=320,
            height=240,
        )
    return Sizes(
        table1_episodes=1000,
        table1_seconds=25.0,
        tracking_envs=1024 if gpu else 34,
        tracking_seconds=20.0,
        tracking_hold=5.0,
        tracking_settle=1.0,
        tracking_mujoco_episodes=4,
        push_seconds=25.0,
        walk_seconds=10.0,
        sim2real_iters=150,
        width=400,
        height=300,
    )


@dataclass
class Context:
    """One make_figures run: where outputs go, which checkpoints, seeds and sizes; provenance."""

    out: Path
    device: str
    quick: bool
    seed: int
    sizes: Sizes
    controller: Path
    """--controller, else helom.figures.checkpoints.CONTROLLER (the controller of record): Table II's PD-only
    column, the controller walk, and the push parts' controller for a planner whose sidecar names none
    (see controller_given)."""
    checkpoints: Path
    """Root holding planner/ (HeLoM) and planner_no_<ablation>/ folders (each with export/policy.pt or
    policy.pt: helom.figures.checkpoints.planner_path)."""
    planner: str | None
    """--planner: a policy path, 'random' (an untrained network) or None (the committed checkpoint)."""
    bam_log: Path | None
    argv: list[str]
    controller_hybrid: Path = CONTROLLER_HYBRID
    """Table II's HeLoM (hybrid) controller policy.pt; a missing file is a "not available" column."""
    controller_acnet_all: Path = CONTROLLER_ACNET_ALL
    """Table II's AcNet-only controller policy.pt; a missing file is a "not available" column."""
    progress: bool = True
    controller_given: bool = False
    """--controller was passed: every part runs it. Otherwise each planner (Table I, Figs. 3-5) runs with
    the controller it was trained on (helom.envs.planner.trained_controller)."""
    started: float = field(default_factory=time.time)

    @property
    def command(self) -> str:
        return " ".join(["python", "scripts/make_figures.py", *self.argv])

    def provenance(self, checkpoints: dict[str, Path | None], **extra: Any) -> dict:
        """Sidecar header: command, seed, device, sizes, checkpoints with sha256, git commit."""
        ck = {}
        for name, p in checkpoints.items():
            ck[name] = None if p is None else file_record(p)
        return {
            "command": self.command,
            "seed": self.seed,
            "device": self.device,
            "quick": self.quick,
            "checkpoints": ck,
            "git_commit": git_commit(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            **extra,
        }


rel = repo_relative  # the figures' name for it


def sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def file_record(path: str | Path) -> dict:
    """{"path", "sha256"} of a file, plus its JSON sidecar's when there is one (policy.pt -> policy.json)."""
    path = Path(path)
    if not path.is_file():
        return {"path": rel(path), "sha256": None, "note": "not a file (e.g. an untrained policy)"}
    rec = {"path": rel(path), "sha256": sha256(path)}
    side = path.with_suffix(".json")
    if path.suffix != ".json" and side.is_file():
        rec["sidecar"] = {"path": rel(side), "sha256": sha256(side)}
    return rec


def git_commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "-C", str(REPO_ROOT), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def _tmp(path: Path) -> Path:
    return path.with_name(f".tmp-{os.getpid()}-{path.name}")


def write_text(path: Path, text: str) -> Path:
    """Write atomically (a reader never sees half a file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _tmp(path)
    tmp.write_text(text)
    tmp.replace(path)
    return path


def write_json(path: Path, data: dict) -> Path:
    return write_text(path, json.dumps(data, indent=2, default=_json_default) + "\n")


def _json_default(x: Any) -> Any:
    import numpy as np

    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, Path):
        return rel(x)
    raise TypeError(f"not JSON serializable: {type(x).__name__}")


def save_figure(fig, path: Path, dpi: int = 90) -> Path:
    """matplotlib figure -> PNG, atomically; closes the figure."""
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _tmp(path)
    fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    tmp.replace(path)
    return path


def progress(it: Iterable, total: int | None, desc: str, enabled: bool) -> Iterator:
    """tqdm progress bar on stderr (plain iteration when disabled or tqdm is missing)."""
    if not enabled:
        yield from it
        return
    from helom.eval.push_rollout import console_progress

    yield from console_progress(it, total, desc)


def pyplot():
    """matplotlib.pyplot on the Agg back end (headless)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
