"""Table II: command tracking over the paper's ranges, hybrid (HeLoM) vs PD only vs AcNet only, per axis.

The paper measures three controllers on the real robot. Here the "real robot" is the measured-robot
stand-in (helom/sim/standin.py, docs/STANDIN.md: Daisy with series-elastic actuators, command latency
and motor friction), run with `STANDIN` (torque-speed curve off: with it on the PD-trained controller
falls within 0.5 s). Every controller that exists as a checkpoint is evaluated on it:

- HeLoM (hybrid): `ctx.controller_hybrid` (default assets/checkpoints/controller_hybrid/policy.pt),
  trained with the actuator network on the walking legs and PD on the front legs;
- PD only: `ctx.controller` (default the controller of record, assets/checkpoints/ctrl_axes_p),
  trained with PD;
- AcNet only: `ctx.controller_acnet_all` (default assets/checkpoints/controller_acnet_all/policy.pt),
  trained with the actuator network on all 18 joints.

A missing checkpoint gives "not available: <reason>" cells. The PD-only controller is also evaluated in
the nominal simulator (plain Daisy model, PD actuators) as the sim-side reference, and through
helom.deploy in plain MuJoCo (the robot computer's path, nominal model; `tracking_mujoco_episodes`
episodes per draw, 0 leaves the column out), so the table shows both the sim-to-"real" gap and what
the exported policy does outside the training simulator. Domain randomization off everywhere; every
column runs in a fresh env with the same seed (the same command draws).

Rows, commands and errors are helom.eval's (helom/eval/rows.py): the paper's seven rows, then the
per-axis rows (v_x, v_y, yaw alone, each sign and both), all measured in one batched pass per column; a
stand-in column is what `scripts/eval_tracking.py --no-domain-rand --standin '{"torque_speed": false}'`
measures.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from helom.eval.rows import PAPER_ROWS, PER_AXIS_ROWS, Row
from helom.figures.common import Context, progress, rel, write_json, write_text
from helom.figures.tables import latex_table, markdown_table

NAME = "table2"

PAPER = (  # (HeLoM, PD only, AcNet only) mu|e| [min e, max e], hardware; rows as helom.eval PAPER_ROWS
    ("0.035 [-0.084, 0.106]", "0.044 [-0.144, 0.128]", "0.040 [-0.171, 0.174]"),
    ("0.044 [-0.138, 0.157]", "0.067 [-0.176, 0.185]", "-"),
    ("0.105 [-0.220, 0.256]", "0.146 [-0.330, 0.311]", "0.204 [-0.383, 0.357]"),
    ("0.128 [-0.282, 0.302]", "0.164 [-0.357, 0.429]", "-"),
    ("0.022 [-0.081, 0.016]", "0.039 [-0.018, 0.103]", "0.048 [-0.101, 0.090]"),
    ("0.010 [-0.024, 0.025]", "0.020 [-0.021, 0.024]", "0.043 [-0.088, 0.190]"),
    ("0.008 [-0.011, 0.012]", "0.010 [-0.018, 0.026]", "0.070 [-0.122, 0.051]"),
)
STANDIN = {"torque_speed": False}
"""StandInConfig fields of the stand-in Table II runs on (the rest at their defaults)."""
TRAIN = "VARIANTS={variant} bash scripts/device/controllers.sh"
"""How stage 2's controllers are trained (the PD controller of record continued with
`--actuator-net assets/actuator_nets/standin/actuator_net.npz --acnet-joints walking | all`), named in a
missing column's reason."""
NOT_AVAILABLE_CELL = "not available: no checkpoint"
"""A missing controller's table cell (the full reason goes in the notes and the JSON)."""


@dataclass(frozen=True)
class Controller:
    key: str
    label: str
    ctx_attr: str
    """The Context field holding its policy.pt (and its provenance key)."""
    missing: str
    """Why it may be missing (the checkpoint path is added)."""


CONTROLLERS = (
    Controller(
        "helom",
        "HeLoM (hybrid)",
        "controller_hybrid",
        "no hybrid controller (actuator network on the walking legs, PD on the front legs) trained yet; "
        f"train it on the GPU with `{TRAIN.format(variant='controller_hybrid')}` and land it",
    ),
    Controller("pd_only", "PD only", "controller", "no PD-trained controller"),
    Controller(
        "acnet_only",
        "AcNet only",
        "controller_acnet_all",
        "no AcNet-only controller (actuator network on all 18 joints) trained yet; "
        f"train it on the GPU with `{TRAIN.format(variant='controller_acnet_all')}` and land it",
    ),
)
COLUMNS = (  # (JSON key, controller key, where it runs)
    ("helom_standin", "helom", "standin"),
    ("pd_only_mujoco", "pd_only", "mujoco"),
    ("pd_only_sim", "pd_only", "sim"),
    ("pd_only_standin", "pd_only", "standin"),
    ("acnet_only_standin", "acnet_only", "standin"),
)
WHERE = {"standin": "stand-in", "sim": "nominal sim", "mujoco": "plain MuJoCo"}
EVALUATED_ON = {
    "standin": "measured-robot stand-in",
    "sim": "nominal simulator (PD), not the measured robot",
    "mujoco": "plain MuJoCo through helom.deploy (nominal model, PD), not the measured robot",
}
PAPER_KEYS = tuple(r.key for r in PAPER_ROWS)
NOT_MEASURED = "not measured: tracking_mujoco_episodes is 0"
"""The plain-MuJoCo column's cells when its size is 0."""


def _paper_cells(row: Row) -> tuple[str, str, str]:
    """The paper's (HeLoM, PD only, AcNet only) cells of a row; a per-axis row gets its pooled row's
    mean |e| in parentheses (the paper reports no per-axis rows: that value is the per-axis target)."""
    if row.group == "paper":
        return PAPER[PAPER_KEYS.index(row.key)]
    half = max(abs(b) for b in row.bounds)
    pooled = PAPER[PAPER_KEYS.index(f"{'yaw' if row.axis == 'wz' else 'lin'}_{half:g}")]
    return tuple(c if c == "-" else f"({c.split()[0]})" for c in pooled)


def _compact(r: dict) -> dict:
    return {k: r[k] for k in ("mean_abs", "mean", "min", "max", "samples", "falls", "meets_paper")}


def _cell(r: dict | str) -> str:
    from helom.eval.report import cell

    if isinstance(r, dict):
        return cell(r)
    return NOT_AVAILABLE_CELL if r.startswith("not available") else "not measured"


def make(ctx: Context) -> dict:
    from helom.eval.deployed import evaluate_mujoco
    from helom.eval.rows import DRAWS
    from helom.eval.stats import all_rows
    from helom.eval.tracking import assign_worlds, evaluate_sim
    from helom.sim.actuator_options import ActuatorModel
    from helom.sim.standin import StandInConfig

    if len(PAPER) != len(PAPER_ROWS):
        raise RuntimeError("helom/figures/table2.py PAPER: rows differ from helom/eval/rows.py PAPER_ROWS")
    s = ctx.sizes
    n = s.tracking_envs
    standin = StandInConfig(**STANDIN)
    found: dict[str, Path | None] = {}
    controllers = {}
    for c in CONTROLLERS:
        path = Path(getattr(ctx, c.ctx_attr))
        ok = path.is_file()
        found[c.key] = path if ok else None
        controllers[c.key] = {
            "label": c.label,
            "path": rel(path),
            "found": ok,
            **({} if ok else {"reason": f"not available: no checkpoint at {rel(path)} ({c.missing})"}),
        }

    timing = {"seconds": s.tracking_seconds, "hold": s.tracking_hold, "settle": s.tracking_settle}
    timing["seed"] = ctx.seed
    results: dict[str, list | str] = {}  # column key -> every row's result dict, or why it has none
    falls: dict[str, int] = {}
    for col, key, where in COLUMNS:
        label = controllers[key]["label"]
        if found[key] is None:
            results[col] = controllers[key]["reason"]
            print(f"  {label} ({WHERE[where]}): {results[col]}")
            continue
        if where == "mujoco" and s.tracking_mujoco_episodes < 1:
            results[col] = NOT_MEASURED
            continue

        def bar(it, total, desc, col=col):
            return progress(it, total, f"Table II {col}: {desc}", ctx.progress)

        if where == "mujoco":
            res = evaluate_mujoco(found[key], episodes=s.tracking_mujoco_episodes, progress=bar, **timing)
        else:
            actuators = ActuatorModel(standin=standin) if where == "standin" else None
            res = evaluate_sim(
                found[key], device=ctx.device, num_envs=n, domain_rand=False, actuators=actuators,
                progress=bar, **timing,
            )  # fmt: skip
        results[col], falls[col] = all_rows(res), res["falls"]
        for r in results[col]:
            line = f"  {label} ({WHERE[where]}) {r['metric']:28s} {r['range']:22s} {_cell(r)}"
            print(f"{line}  falls {r['falls']}")

    def table_rows(rows: tuple[Row, ...], offset: int) -> list[dict]:
        out = []
        for i, row in enumerate(rows):
            paper = _paper_cells(row)
            rec = {"key": row.key, "metric": row.metric, "range": row.range}
            if row.group == "per_axis":
                rec |= {"axis": row.axis, "sign": row.sign}
            for col, *_ in COLUMNS:
                res = results[col]
                rec[col] = _compact(res[offset + i]) if isinstance(res, list) else res
            rec["paper"] = {"helom": paper[0], "pd_only": paper[1], "acnet_only": paper[2]}
            out.append(rec)
        return out

    rows = table_rows(PAPER_ROWS, 0)
    per_axis = table_rows(PER_AXIS_ROWS, len(PAPER_ROWS))

    header = [
        "Metric",
        "Range",
        "HeLoM (hybrid), ours (stand-in)",
        "paper",
        "PD only, ours (plain MuJoCo)",
        "PD only, ours (nominal sim)",
        "PD only, ours (stand-in)",
        "paper",
        "AcNet only, ours (stand-in)",
        "paper",
    ]
    body = []
    for r in rows + per_axis:
        body.append(
            [
                r["metric"],
                r["range"],
                _cell(r["helom_standin"]),
                r["paper"]["helom"],
                _cell(r["pd_only_mujoco"]),
                _cell(r["pd_only_sim"]),
                _cell(r["pd_only_standin"]),
                r["paper"]["pd_only"],
                _cell(r["acnet_only_standin"]),
                r["paper"]["acnet_only"],
            ]
        )
    passes = len(assign_worlds(len(DRAWS), n))
    sizes = (
        f"{n} envs split among the {len(DRAWS)} command draws ({passes} pass{'es' if passes > 1 else ''} "
        f"of {s.tracking_seconds:g} s), command redrawn every {s.tracking_hold:g} s, an env's errors "
        f"counted once it has held its command {s.tracking_settle:g} s; plain MuJoCo: "
        f"{s.tracking_mujoco_episodes} episode(s) of {s.tracking_seconds:g} s per draw"
    )
    standin_args = ", ".join(f"{k}={v!r}" for k, v in STANDIN.items())
    curve = (
        "the torque-speed curve on"
        if standin.torque_speed
        else "the torque-speed curve off (peak-torque clip only): with it on, the PD-trained controller "
        "falls within 0.5 s (docs/STANDIN.md)"
    )
    notes = [
        "Cells: mean |e| [min e, max e] of e = command - measured (m/s, rad/s, m; base frame). The paper's "
        "columns are measured on the real robot. Ours (stand-in) are measured on the measured-robot "
        "stand-in (helom/sim/standin.py, docs/STANDIN.md), our real robot: the Daisy model with "
        f"series-elastic actuators (spring, reflected rotor inertia), {standin.latency_s:g} s command "
        f"latency and motor Coulomb friction, run with StandInConfig({standin_args}), i.e. {curve}. A "
        "controller trained with the actuator network runs on the stand-in like the others (the network "
        "only stood in for the actuators during training).",
        "PD only, ours (nominal sim): the same PD-trained controller in the NOMINAL simulator (mujoco_warp "
        "Daisy model with ideal PD actuators, no actuator network), NOT the measured robot: the sim-side "
        "reference of the gap. PD only, ours (plain MuJoCo): the exported policy through helom.deploy "
        "(TorchScript + sidecar, numpy observations, mujoco.mj_step; the robot computer's path) on the "
        "nominal model, from the home keyframe; a fall ends that episode.",
        "Per-axis rows (issue 12): one velocity command drawn, the other two exactly zero; each sign "
        "alone and both signs (the two sign draws pooled). The paper reports only its pooled rows (linear "
        "velocity: v_x and v_y drawn together, both errors pooled): a parenthesized paper cell is its "
        "pooled row's mean |e|, the per-axis target.",
        f"Every column: domain randomization off, a fresh env with seed {ctx.seed} (the same command "
        f"draws); {'quick run: ' if ctx.quick else ''}{sizes}. Errors count only while an env is up; a "
        "fallen env restarts and counts again after the same settle.",
    ]
    for c in CONTROLLERS:
        rec = controllers[c.key]
        notes.append(f"{c.label}: {rec['path']}." if rec["found"] else f"{c.label}: {rec['reason']}.")
    if falls:
        notes.append(
            "Falls (terminations other than time-outs) over all draws: "
            + "; ".join(f"{col} {falls[col]}" for col, *_ in COLUMNS if col in falls)
            + "; per paper row, top to bottom: "
            + "; ".join(f"{col} {[r[col]['falls'] for r in rows]}" for col, *_ in COLUMNS if col in falls)
            + "."
        )
    out = ctx.out
    title = "Table II: tracking across command ranges (measured-robot stand-in), per axis"
    md = write_text(out / "table2.md", markdown_table(title, header, body, notes))
    caption = (
        "Tracking comparison across command ranges (ours on the measured-robot stand-in, beside the paper's)"
    )
    tex = write_text(out / "table2.tex", latex_table(caption, "tab:tracking_comparison", header, body, notes))
    side = ctx.provenance(
        {c.ctx_attr: found[c.key] for c in CONTROLLERS if found[c.key] is not None},
        figure=NAME,
        files=[md.name, tex.name],
        evaluated_on={col: EVALUATED_ON[where] for col, _, where in COLUMNS},
        domain_randomization=False,
        standin=standin.to_dict(),
        controllers=controllers,
        num_envs=n,
        seconds_per_row=s.tracking_seconds,
        hold_s=s.tracking_hold,
        settle_s=s.tracking_settle,
        mujoco_episodes_per_draw=s.tracking_mujoco_episodes,
        falls=falls,
        rows=rows,
        per_axis_rows=per_axis,
    )
    write_json(out / "table2.json", side)
    measured = [col for col, *_ in COLUMNS if col in falls]
    return {"files": [md.name, tex.name, "table2.json"], "note": f"measured: {', '.join(measured)}"}
