"""Converters from the real logs in data/real to the measured-log format (docs/LOG_FORMAT.md).

The source files are only read. Each BAM file becomes one recording of the joint `pendulum` of the
nominal bench written for its configuration (benches.bam_bench); the HEBI CSV becomes one
recording of the joint `output` of benches.hebi_bench.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from helom.sim2real.benches import BENCH_DIR, HEBI_JOINT, PENDULUM_JOINT, bam_bench, hebi_bench
from helom.sim2real.recording import RecordingError, save_recording

BAM_HEADER = ("mass", "length", "kp", "vin", "motor", "trajectory")
BAM_ENTRY = ("timestamp", "goal_position", "position", "speed", "torque_enable")


def convert_bam(src: Path, out_dir: Path, bench_dir: Path = BENCH_DIR) -> Path:
    """One BAM pendulum JSON -> out_dir/<motor>_<trajectory>_kp<kp>_<stem>.npz."""
    src = Path(src)
    try:
        doc = json.loads(src.read_text())
    except (OSError, ValueError) as e:
        raise RecordingError(src, "<file>", f"not a readable BAM JSON ({e})") from None
    for k in BAM_HEADER + ("entries",):
        if k not in doc:
            raise RecordingError(src, k, "missing from the BAM header")
    entries = doc["entries"]
    if not entries:
        raise RecordingError(src, "entries", "empty")
    for k in BAM_ENTRY:
        if k not in entries[0]:
            raise RecordingError(src, f"entries[].{k}", "missing")
    col = lambda k: np.array([e[k] for e in entries], dtype=np.float64)  # noqa: E731
    t = col("timestamp")
    keep = np.concatenate([[True], np.diff(t) > 0])  # drop repeated timestamps, if any
    t = t - t[0]
    model = bam_bench(
        doc["motor"], float(doc["mass"]), float(doc["length"]), float(doc["kp"]), float(doc["vin"]), bench_dir
    )
    name = f"{doc['motor']}_{doc['trajectory']}_kp{doc['kp']:g}_{src.stem}.npz"
    dt = float(np.median(np.diff(t[keep])))
    return save_recording(
        Path(out_dir) / name,
        t[keep],
        col("goal_position")[keep, None],
        col("position")[keep, None],
        [PENDULUM_JOINT],
        model.resolve(),
        dt,
        extra_meta={
            "source": str(src),
            "motor": doc["motor"],
            "trajectory": doc["trajectory"],
            "kp_firmware": doc["kp"],
            "vin": doc["vin"],
            "mass": doc["mass"],
            "length": doc["length"],
        },
        qd=col("speed")[keep, None],
        servo_on=np.array([bool(e["torque_enable"]) for e in entries], dtype=np.float64)[keep, None],
    )


HEBI_COLUMNS = (
    "t",
    "position",
    "position_command",
    "velocity",
    "velocity_command",
    "effort",
    "effort_command",
)


def convert_hebi(src: Path, out_dir: Path, bench_dir: Path = BENCH_DIR) -> Path:
    """The HEBI X-series CSV -> out_dir/hebi_x5_<stem>.npz (position, velocity, effort logged)."""
    src = Path(src)
    try:
        d = np.genfromtxt(src, delimiter=",", names=True)
    except (OSError, ValueError) as e:
        raise RecordingError(src, "<file>", f"not a readable CSV ({e})") from None
    for k in HEBI_COLUMNS:
        if d.dtype.names is None or k not in d.dtype.names:
            raise RecordingError(src, k, "column missing")
    t = d["t"] - d["t"][0]
    dt = float(np.median(np.diff(t)))
    c = lambda k: d[k][:, None].astype(np.float64)  # noqa: E731
    return save_recording(
        Path(out_dir) / f"hebi_x5_{src.stem}.npz",
        t,
        c("position_command"),
        c("position"),
        [HEBI_JOINT],
        hebi_bench(bench_dir).resolve(),
        dt,
        extra_meta={"source": str(src), "t0_unix": float(d["t"][0])},
        qd=c("velocity"),
        qd_cmd=c("velocity_command"),
        tau=c("effort"),
        tau_ff=c("effort_command"),
    )


def convert_all(real_dir: Path, out_dir: Path, bench_dir: Path = BENCH_DIR) -> list[Path]:
    real_dir = Path(real_dir)
    out = [convert_bam(p, out_dir, bench_dir) for p in sorted((real_dir / "bam_xl330").glob("*.json"))]
    out += [convert_bam(p, out_dir, bench_dir) for p in sorted((real_dir / "bam_sts3250").glob("*.json"))]
    out += [convert_hebi(p, out_dir, bench_dir) for p in sorted((real_dir / "hebi_x_series").glob("*.csv"))]
    return out
