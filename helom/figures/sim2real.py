"""The sim-to-real gap workflow's before/after plot on one real BAM recording.

The BAM JSON (data/real in this repository, read only) is converted with `helom.sim2real.convert.convert_bam`
(its bench MJCF goes to a temporary folder, never to the tracked assets/benches), then
`run_workflow` replays it, names effects and replays the held-out last 30 % with the nominal and
the updated model. Its plots `heldout_traces.png` (measured vs nominal vs updated: the
before/after) and `residual_by_regime.png` are copied here with the report's numbers. One 6 s
recording gives too few validation segments at the automatic segment length (two natural
periods), so segments are 0.5 s.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from helom import REPO_ROOT
from helom.figures.common import Context, Skip, file_record, write_json

NAME = "sim2real_gap"
DEFAULT_BAM = REPO_ROOT / "data" / "real" / "bam_xl330" / "2026-01-15_10h28m32.json"
"""An XL330 sin_time_square log at kp 100: the trajectory that drives the servo into its limits."""
SEGMENT_S = 0.5
PLOTS = {"heldout_traces.png": f"{NAME}.png", "residual_by_regime.png": f"{NAME}_regimes.png"}


def make(ctx: Context) -> dict:
    src = Path(ctx.bam_log) if ctx.bam_log is not None else DEFAULT_BAM
    if not src.is_file():
        raise Skip(f"no BAM recording at {src} (pass --bam-log PATH)")
    try:
        from helom.sim2real.convert import convert_bam
        from helom.sim2real.workflow import Options, run_workflow
    except ImportError as e:
        raise Skip(f"the sim-to-real workflow is not importable here: {e}") from None
    lines: list[str] = []
    with tempfile.TemporaryDirectory(prefix="helom_fig_s2r_") as tmp:
        tmp = Path(tmp)
        # benches go to the temporary folder so a figure run never edits the repository's assets
        rec = convert_bam(src, tmp / "recordings", bench_dir=tmp / "benches")
        opts = Options(segment=SEGMENT_S, iters=ctx.sizes.sim2real_iters, plots=True)
        report = run_workflow(
            [rec], tmp / "workflow", None, opts, log=lambda s: (lines.append(s), print("  " + s))
        )
        missing = [p for p in PLOTS if not (tmp / "workflow" / p).is_file()]
        if "heldout_traces.png" in missing:
            raise Skip("the workflow wrote no heldout_traces.png (its before/after plot)")
        files = []
        for src_name, dst_name in PLOTS.items():
            if src_name not in missing:
                shutil.copyfile(tmp / "workflow" / src_name, ctx.out / f".tmp-{dst_name}")
                (ctx.out / f".tmp-{dst_name}").replace(ctx.out / dst_name)
                files.append(dst_name)
    an = report.get("actuator_net") or {}
    result = {
        "recording": rec.name,
        "gap_before_rad": report["gap_before"],
        "gap_after_rad": report["gap_after"],
        "gap_unit": report.get("gap_unit"),
        "effects": report["effects"],
        "noise_floor_rad": report.get("noise_floor"),
        "gap_significant": report.get("gap_significant"),
        "validation": report.get("validation"),
        "actuator_net_gap_after_rad": an.get("gap_after_actuator_net"),
        "fallback_actuator_net": report.get("fallback") is not None,
        "workflow_seconds": report.get("seconds"),
    }
    side = ctx.provenance(
        {},
        figure=NAME,
        files=files,
        source=file_record(src),
        workflow_options={
            "segment": SEGMENT_S,
            "iters": ctx.sizes.sim2real_iters,
            "holdout_frac": opts.holdout_frac,
        },
        plots={"before_after": f"{NAME}.png", "by_regime": PLOTS["residual_by_regime.png"]},
        log=lines,
        result=result,
    )
    write_json(ctx.out / f"{NAME}.json", side)
    eff = [e["name"] for e in report["effects"]] or "none"
    return {
        "files": [*files, f"{NAME}.json"],
        "note": f"held-out gap {report['gap_before']:.4g} -> {report['gap_after']:.4g} rad; effects {eff}",
    }
