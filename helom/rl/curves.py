"""What a person watches during and after training: the progress bar and the training-curve PNG."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

from .checkpoint_io import atomic_write


def progress(iterable: range, enabled: bool, desc: str) -> Any:
    """tqdm bar when tqdm is installed (the GPU machine may lack it), else the plain iterable."""
    if enabled:
        try:
            from tqdm import tqdm

            return tqdm(iterable, desc=desc, dynamic_ncols=True)
        except ImportError:
            pass
    return _PlainProgress(iterable)


class _PlainProgress:
    def __init__(self, iterable: range) -> None:
        self._it = iterable

    def __iter__(self):
        return iter(self._it)

    def write(self, line: str) -> None:
        print(line, flush=True)

    def close(self) -> None:
        pass


def curve_panels(keys: list[str]) -> list[tuple[str, list[str]]]:
    """(title, metric keys) of each non-empty panel of the training-curve PNG, from the logged `keys`."""
    panels = [
        ("reward", [k for k in keys if k.startswith("Train/mean_reward")]),
        ("episode", ["Train/mean_episode_return", "Train/mean_episode_length"]),
        ("episode terms", [k for k in keys if k.startswith("Episode/")]),
        ("losses", [k for k in ("Loss/surrogate", "Loss/value", "Loss/L_smooth") if k in keys]),
        ("estimator", [k for k in keys if k.startswith("Loss/estimator_")]),
        ("policy", ["Policy/learning_rate", "Policy/mean_noise_std"]),
        # the Planner's extras["log"] (helom/envs/planner/stats.py): how the task itself goes
        ("episode outcomes", [k for k in keys if k.startswith("Log/") and k.endswith("_rate")]),
        ("curriculum level", [k for k in keys if k.startswith("Log/curriculum_level")]),
        (
            "object at episode end",
            [k for k in ("Log/final_distance_m", "Log/final_yaw_error_rad") if k in keys],
        ),
        ("success time (s)", [k for k in ("Log/success_time_s",) if k in keys]),
    ]
    return [(t, ks) for t, ks in panels if ks]


def plot_training_curves(metrics: list[dict[str, Any]], title: str, path: str | Path) -> Path | None:
    """Write a PNG of the runner's per-iteration `metrics` (reward per critic group, episode, losses,
    estimator, learning rate; for the Planner also outcome rates, curriculum levels, the object's final
    distance and yaw error and the success time); None when there are none or matplotlib is missing."""
    if not metrics:
        return None
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as e:
        warnings.warn(f"training-curve PNG skipped ({e})", stacklevel=2)
        return None

    path = Path(path)
    keys = sorted({k for m in metrics for k in m})
    its = [m["iteration"] for m in metrics]

    def series(key: str) -> list[float]:
        return [float("nan") if m.get(key) is None else m[key] for m in metrics]

    panels = curve_panels(keys)
    ncol = 3
    nrow = math.ceil(len(panels) / ncol)
    fig = Figure(figsize=(5 * ncol, 3.5 * nrow))
    FigureCanvasAgg(fig)
    for i, (panel, ks) in enumerate(panels):  # not `title`: that is the figure's
        ax = fig.add_subplot(nrow, ncol, i + 1)
        for k in ks:
            ax.plot(its, series(k), label=k.split("/", 1)[-1])
        if panel == "policy":
            ax.set_yscale("log")
        ax.set_title(panel)
        ax.set_xlabel("iteration")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda p: fig.savefig(p, dpi=100, format="png"))
    return path
