"""What the tracking evaluation commands (draws) and what it reports (rows, axes), Table II ranges.

A `Draw` is a command distribution given to a set of worlds (or plain-MuJoCo episodes): each of its
columns is drawn uniformly in its range, held `hold` seconds and redrawn; every other command column
stays at its default (zero velocity, front feet at their home positions), exactly. A `Row` pools the
samples of one or more draws and the errors e = command - measured of one or more columns.

Rows:
- the paper's seven (Table II as printed, `PAPER_ROWS`): linear velocity with v_x and v_y drawn
  together and both errors pooled (what the paper's "linear velocity" reads as), yaw rate alone, and
  the left front foot's x, y, z;
- per axis (`PER_AXIS_ROWS`, issue 12): v_x alone, v_y alone, yaw alone (the other two velocity
  commands zero), over each Table II range, each sign separately (e.g. v_y in [0.0, 0.4] and in
  [-0.4, 0.0]) and both signs. A both-signs row pools its two sign draws, which hold equally many
  worlds: a 50/50 mixture of U(0, r) and U(-r, 0) is U(-r, r), so no worlds are spent on it twice.
  The paper's yaw rows are the per-axis yaw both-signs rows (the same draws).

The foot rows command the left front foot: x as an absolute base-frame position (its default x is
0.504 m, so the range is default + [-0.03, 0.22]), y and z as offsets from its default (the paper
gives no default for y; an absolute y in [-0.3, 0.3] would put the left foot across the right one).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RECORDED = ("vx", "vy", "wz", "p_lf_x", "p_lf_y", "p_lf_z")
"""The command columns whose commanded and measured values are recorded (the first six of the
HeLoM command layout: the right front foot is never commanded away from its default here)."""
MODES = ("offset", "absolute")


@dataclass(frozen=True)
class Draw:
    """A command distribution: `cols` drawn independently, each uniformly in `bounds`."""

    key: str
    """Stable name (JSON, world assignment)."""
    cols: tuple[int, ...]
    """Command columns (indices into `RECORDED`) that are drawn; all others stay at their default."""
    bounds: tuple[float, float]
    """Range of each drawn column: an offset from the default, or an absolute value (`mode`)."""
    mode: str = "offset"
    """"offset" (bounds relative to the default command) or "absolute"."""

    def offsets(self, default: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) offsets from `default` ((ncmd,) command) that the command sampler takes."""
        default = np.asarray(default, dtype=np.float64)
        low, high = np.zeros(default.shape, np.float32), np.zeros(default.shape, np.float32)
        for c in self.cols:
            shift = 0.0 if self.mode == "offset" else default[c]
            low[c], high[c] = self.bounds[0] - shift, self.bounds[1] - shift
        return low, high


@dataclass(frozen=True)
class Row:
    """One reported row: the samples of `draws`, errors of `cols` pooled."""

    key: str
    """Stable name (JSON readers match rows across runs by it)."""
    group: str
    """"paper" (Table II as printed) or "per_axis"."""
    metric: str
    """Metric label as printed (Table II's first column)."""
    range: str
    """Range label as printed."""
    draws: tuple[str, ...]
    """Keys of the draws whose samples the row pools."""
    cols: tuple[int, ...]
    """Command columns whose errors the row pools."""
    bounds: tuple[float, float]
    """Commanded range (offset or absolute, as `mode`): the error-vs-command bins span it."""
    mode: str
    """"offset" or "absolute": how the commanded value is shown (bins, `bounds`)."""
    paper: float
    """The paper's HeLoM mean |e| for this range (per-axis rows: the pooled row's, our target)."""
    axis: str | None = None
    """"vx", "vy", "wz", "foot_x", "foot_y", "foot_z"; None for the pooled linear-velocity rows."""
    sign: str = "both"
    """"pos", "neg" or "both": the sign of the commanded value."""


@dataclass(frozen=True)
class Axis:
    """One axis alone: the samples of its single-axis draws, binned over its widest range."""

    key: str
    """"vx", "vy", "wz", "foot_x", "foot_y", "foot_z"."""
    label: str
    """Panel title."""
    col: int
    """Command column (index into `RECORDED`)."""
    bounds: tuple[float, float]
    """Commanded range the bins span (offset or absolute, as `mode`)."""
    mode: str
    """"offset" or "absolute"."""
    unit: str
    """"m/s", "rad/s" or "m"."""
    draws: tuple[str, ...]
    """The single-axis draws of this axis (both signs, every range)."""


VEL_AXES = (  # (axis, column, label, unit, Table II ranges, paper HeLoM mean|e| per range)
    ("vx", 0, "v_x", "m/s", (0.2, 0.4), (0.035, 0.044)),
    ("vy", 1, "v_y", "m/s", (0.2, 0.4), (0.035, 0.044)),
    ("wz", 2, "yaw rate", "rad/s", (0.5, 0.75), (0.105, 0.128)),
)
FOOT = (  # (axis, column, label, bounds, mode, paper HeLoM mean|e|)
    ("foot_x", 3, "x [0.475, 0.725] m", (0.475, 0.725), "absolute", 0.022),
    ("foot_y", 4, "y [-0.300, 0.300] m", (-0.3, 0.3), "offset", 0.010),
    ("foot_z", 5, "z [-0.075, 0.075] m", (-0.075, 0.075), "offset", 0.008),
)
POOLED = ((0.2, 0.035), (0.4, 0.044))
"""The paper's linear-velocity rows: (range half-width, HeLoM mean |e|)."""


def _sign_key(axis: str, r: float, sign: str) -> str:
    return f"{axis}_{r:g}_{sign}"


def _vel_label(lo: float, hi: float, unit: str) -> str:
    digits = 1 if unit == "m/s" else 2
    return f"[{lo:.{digits}f}, {hi:.{digits}f}] {unit}"


def _build() -> tuple[tuple[Draw, ...], tuple[Row, ...], tuple[Row, ...], tuple[Axis, ...]]:
    draws = [Draw(f"pooled_{r:g}", (0, 1), (-r, r)) for r, _ in POOLED]
    paper = [
        Row(f"lin_{r:g}", "paper", "Linear velocity", f"[{-r:.1f}, {r:.1f}] m/s", (f"pooled_{r:g}",),
            (0, 1), (-r, r), "offset", p)
        for r, p in POOLED
    ]  # fmt: skip
    per_axis, axes = [], []
    for axis, col, label, unit, ranges, papers in VEL_AXES:
        metric = "Angular velocity (yaw only)" if axis == "wz" else f"Linear velocity ({label} only)"
        for r, p in zip(ranges, papers, strict=True):
            pos, neg = _sign_key(axis, r, "pos"), _sign_key(axis, r, "neg")
            draws += [Draw(pos, (col,), (0.0, r)), Draw(neg, (col,), (-r, 0.0))]
            for sign, keys, (lo, hi) in (("both", (pos, neg), (-r, r)), ("pos", (pos,), (0.0, r)),
                                         ("neg", (neg,), (-r, 0.0))):  # fmt: skip
                key = f"{axis}_{r:g}" if sign == "both" else _sign_key(axis, r, sign)
                per_axis.append(
                    Row(key, "per_axis", metric, _vel_label(lo, hi, unit), keys, (col,), (lo, hi),
                        "offset", p, axis, sign)
                )  # fmt: skip
        mine = tuple(k for r in ranges for k in (_sign_key(axis, r, "pos"), _sign_key(axis, r, "neg")))
        axes.append(Axis(axis, f"{label} alone", col, (-ranges[-1], ranges[-1]), "offset", unit, mine))
    # The paper's yaw rows: yaw alone, both signs (the per-axis wz both-signs rows under their name).
    for r, p in zip(VEL_AXES[2][4], VEL_AXES[2][5], strict=True):
        paper.append(
            Row(f"yaw_{r:g}", "paper", "Angular velocity", _vel_label(-r, r, "rad/s"),
                (_sign_key("wz", r, "pos"), _sign_key("wz", r, "neg")), (2,), (-r, r), "offset", p, "wz")
        )  # fmt: skip
    for axis, col, label, bounds, mode, p in FOOT:
        draws.append(Draw(axis, (col,), bounds, mode))
        paper.append(Row(axis, "paper", "Foot tracking", label, (axis,), (col,), bounds, mode, p, axis))
        axes.append(Axis(axis, f"foot {label}", col, bounds, mode, "m", (axis,)))
    return tuple(draws), tuple(paper), tuple(per_axis), tuple(axes)


DRAWS, PAPER_ROWS, PER_AXIS_ROWS, AXES = _build()
"""Every draw (17), the paper's rows (7, Table II order), the per-axis rows (18), the axes (6)."""
DRAW_INDEX = {d.key: i for i, d in enumerate(DRAWS)}
