"""From recorded samples to the reported rows: errors, error-vs-command bins, falls (numpy, host side).

Both back ends (`helom.eval.tracking`, `helom.eval.deployed`) hand over one `DrawSamples` per draw;
`summarize` turns them into the JSON rows and axes every reader uses.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from helom.eval.rows import AXES, PAPER_ROWS, PER_AXIS_ROWS, RECORDED, Axis, Row

Progress = Callable[[Iterable, int, str], Iterable]
"""(iterable, total, description) -> iterable, e.g. a progress bar."""

AXIS_BINS = 8
"""Bins of the per-axis error-vs-command curves (an even count: a bin edge at zero command)."""
ROW_BINS = 6
"""Bins of each row's `by_command` curve."""


@dataclass
class DrawSamples:
    """The samples of one draw: each row one control step of one world whose command had been held
    `settle` seconds and that did not terminate on that step."""

    command: np.ndarray
    """(M, len(RECORDED)) commanded values (absolute: offsets are taken against `default`)."""
    measured: np.ndarray
    """(M, len(RECORDED)) measured values: base-frame velocity and yaw rate, base-frame left front foot."""
    default: np.ndarray
    """(len(RECORDED),) the default command (zero velocities, the foot's home position)."""
    units: int
    """Worlds (sim) or episodes (plain MuJoCo) that ran this draw."""
    falls: int
    """Terminations that were not time-outs (sim: every one is reset and counted again later)."""

    @staticmethod
    def empty(default: np.ndarray, units: int = 0, falls: int = 0) -> DrawSamples:
        z = np.zeros((0, len(RECORDED)), np.float32)
        return DrawSamples(z, z.copy(), np.asarray(default, np.float32), units, falls)


def check_timing(seconds: float, hold: float, settle: float, dt: float) -> None:
    """ValueError unless seconds and hold span at least one control step and 0 <= settle < hold."""
    if round(seconds / dt) < 1 or round(hold / dt) < 1:
        raise ValueError(
            f"seconds ({seconds}) and hold ({hold}) must each be at least one control step ({dt} s)"
        )
    if not 0.0 <= settle < hold:
        raise ValueError(f"settle ({settle}) must be >= 0 and less than hold ({hold})")


def concat(parts: Sequence[DrawSamples]) -> DrawSamples:
    return DrawSamples(
        np.concatenate([p.command for p in parts]),
        np.concatenate([p.measured for p in parts]),
        parts[0].default,
        sum(p.units for p in parts),
        sum(p.falls for p in parts),
    )


def error_bins(
    command: np.ndarray, error: np.ndarray, rng: tuple[float, float], nbins: int = ROW_BINS
) -> list[dict]:
    """Error statistics in `nbins` equal bins of the commanded value over `rng` (empty bins left out;
    the range's upper end falls into the last bin)."""
    edges = np.linspace(rng[0], rng[1], nbins + 1)
    idx = np.clip(np.digitize(command, edges) - 1, 0, nbins - 1)
    out = []
    for b in range(nbins):
        e = error[idx == b]
        if e.size:
            out.append(
                {
                    "command_lo": float(edges[b]),
                    "command_hi": float(edges[b + 1]),
                    "samples": int(e.size),
                    "mean": float(e.mean()),
                    "mean_abs": float(np.abs(e).mean()),
                    "p10": float(np.percentile(e, 10)),
                    "p90": float(np.percentile(e, 90)),
                }
            )
    return out


def _shown(s: DrawSamples, col: int, mode: str) -> np.ndarray:
    """The commanded value of column `col` as a row shows it: an offset from the default or absolute."""
    c = s.command[:, col].astype(np.float64)
    return c - float(s.default[col]) if mode == "offset" else c


def row_result(row: Row, s: DrawSamples) -> dict:
    """One JSON row: mean |e| [min e, max e], samples, falls, bins (and the other velocities' errors
    for a per-axis velocity row, whose commands there are zero)."""
    err = np.concatenate([(s.command[:, c] - s.measured[:, c]).astype(np.float64) for c in row.cols])
    cmd = np.concatenate([_shown(s, c, row.mode) for c in row.cols])
    n = int(err.size)
    out = {
        "key": row.key,
        "group": row.group,
        "metric": row.metric,
        "range": row.range,
        "axis": row.axis,
        "sign": row.sign,
        "mode": row.mode,
        "command_range": list(row.bounds),
        "error_columns": [RECORDED[c] for c in row.cols],
        "mean_abs": float(np.abs(err).mean()) if n else None,
        "mean": float(err.mean()) if n else None,
        "min": float(err.min()) if n else None,
        "max": float(err.max()) if n else None,
        "samples": n,
        "falls": int(s.falls),
        "units": int(s.units),
        "paper_mean_abs": row.paper,
        "meets_paper": bool(n and np.abs(err).mean() <= row.paper),
        "by_command": error_bins(cmd, err, row.bounds),
    }
    if row.group == "per_axis" and row.cols[0] < 3:
        out["off_axis_mean_abs"] = {
            RECORDED[c]: float(np.abs(s.command[:, c] - s.measured[:, c]).mean()) if n else None
            for c in range(3)
            if c not in row.cols
        }
    return out


def axis_result(axis: Axis, s: DrawSamples) -> dict:
    err = (s.command[:, axis.col] - s.measured[:, axis.col]).astype(np.float64)
    return {
        "label": axis.label,
        "unit": axis.unit,
        "mode": axis.mode,
        "command_range": list(axis.bounds),
        "draws": list(axis.draws),
        "samples": int(err.size),
        "by_command": error_bins(_shown(s, axis.col, axis.mode), err, axis.bounds, AXIS_BINS),
    }


def summarize(samples: Mapping[str, DrawSamples]) -> dict:
    """{"rows": the paper's rows, "per_axis_rows", "axes": per-axis bins, "draws", "falls"} from the
    samples of every draw (keyed by draw key)."""

    def pooled(keys: Sequence[str]) -> DrawSamples:
        return concat([samples[k] for k in keys])

    return {
        "rows": [row_result(r, pooled(r.draws)) for r in PAPER_ROWS],
        "per_axis_rows": [row_result(r, pooled(r.draws)) for r in PER_AXIS_ROWS],
        "axes": {a.key: axis_result(a, pooled(a.draws)) for a in AXES},
        "draws": {
            k: {"units": s.units, "falls": s.falls, "samples": int(s.command.shape[0])}
            for k, s in samples.items()
        },
        "falls": int(sum(s.falls for s in samples.values())),
    }


def all_rows(result: Mapping) -> list[dict]:
    """The paper's rows then the per-axis rows of a result (older results: the paper's rows only)."""
    return [*result["rows"], *result.get("per_axis_rows", [])]
