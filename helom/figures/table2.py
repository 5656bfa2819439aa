"""Table II: command tracking over the paper's ranges, hybrid (HeLoM) vs PD only vs AcNet only.

The paper measures three controllers on the real robot. What this checkout can measure is the
PD-trained controller (assets/checkpoints/controller, stage 1 of the paper's training) in the nominal
simulator: plain Daisy model, PD actuators, no domain randomization, no actuator network. Its numbers
go in the "PD only" column, labelled as simulation. The hybrid (ACNet locomotion + PD manipulation)
and ACNet-only controllers do not exist yet, and there is no measured-robot stand-in to evaluate on,
so those columns say "not available" with the reason. Rows, commands and errors are
`scripts/eval_tracking.py`'s (`ROWS`, `evaluate_row`).
"""

from __future__ import annotations

import numpy as np

from helom.figures.common import Context, progress, scripts_module, write_json, write_text
from helom.figures.tables import latex_table, markdown_table

NAME = "table2"

PAPER = (  # (HeLoM, PD only, AcNet only) mu|e| [min e, max e], hardware; rows as eval_tracking.ROWS
    ("0.035 [-0.084, 0.106]", "0.044 [-0.144, 0.128]", "0.040 [-0.171, 0.174]"),
    ("0.044 [-0.138, 0.157]", "0.067 [-0.176, 0.185]", "-"),
    ("0.105 [-0.220, 0.256]", "0.146 [-0.330, 0.311]", "0.204 [-0.383, 0.357]"),
    ("0.128 [-0.282, 0.302]", "0.164 [-0.357, 0.429]", "-"),
    ("0.022 [-0.081, 0.016]", "0.039 [-0.018, 0.103]", "0.048 [-0.101, 0.090]"),
    ("0.010 [-0.024, 0.025]", "0.020 [-0.021, 0.024]", "0.043 [-0.088, 0.190]"),
    ("0.008 [-0.011, 0.012]", "0.010 [-0.018, 0.026]", "0.070 [-0.122, 0.051]"),
)
UNAVAILABLE = {
    "helom": "not available: no actuator-net-refined (hybrid) controller trained yet (needs the GPU); "
    "the measured-robot stand-in exists (helom/sim/standin.py) but is not used for this table yet",
    "acnet_only": "not available: no ACNet-only controller trained yet (needs the GPU)",
}


def make(ctx: Context) -> dict:
    from helom.envs.controller import ControllerEnv, ControllerEnvConfig
    from helom.envs.policy_driver import PolicyDriver

    eval_tracking = scripts_module("eval_tracking")

    if len(PAPER) != len(eval_tracking.ROWS):
        raise RuntimeError("helom/figures/table2.py PAPER: rows differ from scripts/eval_tracking.py ROWS")
    s = ctx.sizes
    n = s.tracking_envs
    env = ControllerEnv(
        ControllerEnvConfig(
            num_envs=n, device=ctx.device, seed=ctx.seed, domain_rand=False, stagger_episodes=False
        )
    )
    driver = PolicyDriver(ctx.controller, n, env.obs_dims["policy"], env.device)
    rows = []
    for (metric, label, col, rng, mode, _), paper in progress(
        zip(eval_tracking.ROWS, PAPER, strict=True), len(PAPER), "Table II rows", ctx.progress
    ):
        e = eval_tracking.evaluate_row(
            env, driver, col, rng, mode, s.tracking_seconds, s.tracking_hold, s.tracking_settle
        )
        if e.size == 0:
            raise RuntimeError(f"Table II row {metric} {label}: no samples (every env ended early?)")
        rows.append(
            {
                "metric": metric,
                "range": label,
                "pd_only_sim": {
                    "mean_abs": float(np.abs(e).mean()),
                    "min": float(e.min()),
                    "max": float(e.max()),
                    "samples": int(e.size),
                },
                "helom": UNAVAILABLE["helom"],
                "acnet_only": UNAVAILABLE["acnet_only"],
                "paper": {"helom": paper[0], "pd_only": paper[1], "acnet_only": paper[2]},
            }
        )
        r = rows[-1]["pd_only_sim"]
        print(
            f"  {metric:18s} {label:22s} PD only (sim) {r['mean_abs']:.3f} [{r['min']:.3f}, {r['max']:.3f}]"
        )

    header = [
        "Metric",
        "Range",
        "HeLoM (hybrid), ours",
        "paper",
        "PD only, ours (nominal sim)",
        "paper",
        "AcNet only, ours",
        "paper",
    ]
    body = []
    for r in rows:
        pd = r["pd_only_sim"]
        body.append(
            [
                r["metric"],
                r["range"],
                "not available",
                r["paper"]["helom"],
                f"{pd['mean_abs']:.3f} [{pd['min']:.3f}, {pd['max']:.3f}]",
                r["paper"]["pd_only"],
                "not available",
                r["paper"]["acnet_only"],
            ]
        )
    sizes = (
        f"{n} envs, {s.tracking_seconds:g} s per row, command redrawn every {s.tracking_hold:g} s, "
        f"errors after a {s.tracking_settle:g} s settle"
    )
    notes = [
        "Cells: mean |e| [min e, max e] of e = command - measured (m/s, rad/s, m). The paper's columns are "
        "measured on the real robot; ours in simulation.",
        "PD only, ours: the committed PD-trained controller (assets/checkpoints/controller, a short GPU run) "
        "in the NOMINAL simulator (mujoco_warp Daisy model with PD actuators, no domain randomization, "
        f"no actuator network), NOT the measured robot. {'Quick run: ' if ctx.quick else ''}{sizes}, "
        f"seed {ctx.seed}.",
        f"HeLoM (hybrid): {UNAVAILABLE['helom']}.",
        f"AcNet only: {UNAVAILABLE['acnet_only']}.",
    ]
    out = ctx.out
    title = "Table II: tracking across command ranges"
    md = write_text(out / "table2.md", markdown_table(title, header, body, notes))
    caption = "Tracking comparison across command ranges (ours beside the paper's)"
    tex = write_text(out / "table2.tex", latex_table(caption, "tab:tracking_comparison", header, body, notes))
    side = ctx.provenance(
        {"controller": ctx.controller},
        figure=NAME,
        files=[md.name, tex.name],
        evaluated_on="nominal simulator (no domain randomization, PD actuators), not the measured robot",
        num_envs=n,
        seconds_per_row=s.tracking_seconds,
        hold_s=s.tracking_hold,
        settle_s=s.tracking_settle,
        rows=rows,
    )
    write_json(out / "table2.json", side)
    return {"files": [md.name, tex.name, "table2.json"], "note": "PD-only column measured in the nominal sim"}
