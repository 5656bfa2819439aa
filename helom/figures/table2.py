"""Table II: command tracking over the paper's ranges, hybrid (HeLoM) vs PD only vs AcNet only.

The paper measures three controllers on the real robot. Here the "real robot" is the measured-robot
stand-in (helom/sim/standin.py, docs/STANDIN.md: Daisy with series-elastic actuators, command latency
and motor friction), run with `STANDIN` (torque-speed curve off: with it on the PD-trained controller
falls within 0.5 s). Every controller that exists as a checkpoint is evaluated on it:

- HeLoM (hybrid): `ctx.controller_hybrid` (default assets/checkpoints/controller_hybrid/policy.pt),
  trained with the actuator network on the walking legs and PD on the front legs;
- PD only: `ctx.controller` (default assets/checkpoints/controller/policy.pt), trained with PD;
- AcNet only: `ctx.controller_acnet_all` (default assets/checkpoints/controller_acnet_all/policy.pt),
  trained with the actuator network on all 18 joints.

A missing checkpoint gives "not available: <reason>" cells. The PD-only controller is also evaluated in
the nominal simulator (plain Daisy model, PD actuators) as the sim-side reference, so the table shows
the sim-to-"real" gap. Domain randomization off everywhere; every column runs in a fresh env with the
same seed (the same command draws). Rows, commands and errors are `scripts/eval_tracking.py`'s
(`ROWS`, `evaluate_row`); a stand-in column is what `scripts/eval_tracking.py --standin
'{"torque_speed": false}'` measures, except for that script's domain randomization and episode length
(the figure keeps its env as before: randomization off, 20 s episodes).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from helom.figures.common import Context, progress, rel, scripts_module, write_json, write_text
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
STANDIN = {"torque_speed": False}
"""StandInConfig fields of the stand-in Table II runs on (the rest at their defaults)."""
ACNET = "assets/actuator_nets/standin/actuator_net.npz"
TRAIN = "python scripts/train.py --device cuda --actuator-net " + ACNET + " --acnet-joints {joints} ..."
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
        f"train it on the GPU with `{TRAIN.format(joints='walking')}` and export its policy.pt there",
    ),
    Controller("pd_only", "PD only", "controller", "no PD-trained controller"),
    Controller(
        "acnet_only",
        "AcNet only",
        "controller_acnet_all",
        "no AcNet-only controller (actuator network on all 18 joints) trained yet; "
        f"train it on the GPU with `{TRAIN.format(joints='all')}` and export its policy.pt there",
    ),
)
COLUMNS = (  # (JSON key, controller key, evaluated on the stand-in)
    ("helom_standin", "helom", True),
    ("pd_only_sim", "pd_only", False),
    ("pd_only_standin", "pd_only", True),
    ("acnet_only_standin", "acnet_only", True),
)


class _CountFalls:
    """The env as `evaluate_row` sees it, counting terminations that are not time-outs (falls)."""

    def __init__(self, env):
        self._env = env
        self.falls = torch.zeros((), dtype=torch.int64, device=env.device)

    def __getattr__(self, name):
        return getattr(self._env, name)

    def step(self, actions):
        obs, rew, done, extras = self._env.step(actions)
        self.falls += (done & ~extras["time_outs"]).sum()
        return obs, rew, done, extras


def _cell(r: dict | str) -> str:
    if isinstance(r, dict):
        return f"{r['mean_abs']:.3f} [{r['min']:.3f}, {r['max']:.3f}]"
    return NOT_AVAILABLE_CELL


def make(ctx: Context) -> dict:
    from helom.envs.controller import ControllerEnv, ControllerEnvConfig
    from helom.envs.policy_driver import PolicyDriver
    from helom.sim.actuator_options import ActuatorModel
    from helom.sim.standin import StandInConfig

    eval_tracking = scripts_module("eval_tracking")

    if len(PAPER) != len(eval_tracking.ROWS):
        raise RuntimeError("helom/figures/table2.py PAPER: rows differ from scripts/eval_tracking.py ROWS")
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

    results: dict[str, list] = {}  # column key -> per-row result dict, or the "not available" reason
    falls: dict[str, list[int]] = {}
    for col, key, on_standin in COLUMNS:
        label = controllers[key]["label"]
        where = "stand-in" if on_standin else "nominal sim"
        if found[key] is None:
            results[col] = [controllers[key]["reason"]] * len(PAPER)
            print(f"  {label} ({where}): {controllers[key]['reason']}")
            continue
        env = ControllerEnv(
            ControllerEnvConfig(
                num_envs=n, device=ctx.device, seed=ctx.seed, domain_rand=False, stagger_episodes=False
            )
        )
        if on_standin:
            ActuatorModel(standin=standin).attach(env.sim)
        driver = PolicyDriver(found[key], n, env.obs_dims["policy"], env.device)
        counted = _CountFalls(env)
        results[col], falls[col] = [], []
        for metric, rng_label, cols, rng, mode, _ in progress(
            eval_tracking.ROWS, len(PAPER), f"Table II {col}", ctx.progress
        ):
            before = int(counted.falls)
            e = eval_tracking.evaluate_row(
                counted, driver, cols, rng, mode, s.tracking_seconds, s.tracking_hold, s.tracking_settle
            )
            if e.size == 0:
                raise RuntimeError(
                    f"Table II {col}, {metric} {rng_label}: no samples (every env ended early?)"
                )
            r = {
                "mean_abs": float(np.abs(e).mean()),
                "min": float(e.min()),
                "max": float(e.max()),
                "samples": int(e.size),
                "falls": int(counted.falls) - before,
            }
            results[col].append(r)
            falls[col].append(r["falls"])
            print(f"  {label} ({where}) {metric:18s} {rng_label:22s} {_cell(r)}  falls {r['falls']}")
        del env, driver, counted

    rows = []
    for i, ((metric, rng_label, *_), paper) in enumerate(zip(eval_tracking.ROWS, PAPER, strict=True)):
        rows.append(
            {
                "metric": metric,
                "range": rng_label,
                **{col: results[col][i] for col, *_ in COLUMNS},
                "paper": {"helom": paper[0], "pd_only": paper[1], "acnet_only": paper[2]},
            }
        )

    header = [
        "Metric",
        "Range",
        "HeLoM (hybrid), ours (stand-in)",
        "paper",
        "PD only, ours (nominal sim)",
        "PD only, ours (stand-in)",
        "paper",
        "AcNet only, ours (stand-in)",
        "paper",
    ]
    body = []
    for r in rows:
        body.append(
            [
                r["metric"],
                r["range"],
                _cell(r["helom_standin"]),
                r["paper"]["helom"],
                _cell(r["pd_only_sim"]),
                _cell(r["pd_only_standin"]),
                r["paper"]["pd_only"],
                _cell(r["acnet_only_standin"]),
                r["paper"]["acnet_only"],
            ]
        )
    sizes = (
        f"{n} envs, {s.tracking_seconds:g} s per row, command redrawn every {s.tracking_hold:g} s, "
        f"an env's errors counted once it has held its command {s.tracking_settle:g} s"
    )
    standin_args = ", ".join(f"{k}={v!r}" for k, v in STANDIN.items())
    curve = (
        "the torque-speed curve on"
        if standin.torque_speed
        else "the torque-speed curve off (peak-torque clip only): with it on, the PD-trained controller "
        "falls within 0.5 s (docs/STANDIN.md)"
    )
    notes = [
        "Cells: mean |e| [min e, max e] of e = command - measured (m/s, rad/s, m). The paper's columns are "
        "measured on the real robot. Ours (stand-in) are measured on the measured-robot stand-in "
        "(helom/sim/standin.py, docs/STANDIN.md), our real robot: the Daisy model with series-elastic "
        f"actuators (spring, reflected rotor inertia), {standin.latency_s:g} s command latency and motor "
        f"Coulomb friction, run with StandInConfig({standin_args}), i.e. {curve}. A controller trained "
        "with the actuator network runs on the stand-in like the others (the network only stood in for "
        "the actuators during training).",
        "PD only, ours (nominal sim): the same PD-trained controller in the NOMINAL simulator (mujoco_warp "
        "Daisy model with ideal PD actuators, no actuator network), NOT the measured robot: the sim-side "
        "reference of the gap.",
        f"Every column: domain randomization off, a fresh env with seed {ctx.seed} (the same command "
        f"draws); {'quick run: ' if ctx.quick else ''}{sizes}. Errors count only while an env is up; a "
        "fallen env restarts and counts again after the same settle.",
    ]
    for c in CONTROLLERS:
        rec = controllers[c.key]
        notes.append(f"{c.label}: {rec['path']}." if rec["found"] else f"{c.label}: {rec['reason']}.")
    if falls:
        notes.append(
            f"Falls (terminations other than time-outs, {n} envs) per row, top to bottom: "
            + "; ".join(f"{col} {falls[col]}" for col, *_ in COLUMNS if col in falls)
            + "."
        )
    out = ctx.out
    title = "Table II: tracking across command ranges (measured-robot stand-in)"
    md = write_text(out / "table2.md", markdown_table(title, header, body, notes))
    caption = (
        "Tracking comparison across command ranges (ours on the measured-robot stand-in, beside the paper's)"
    )
    tex = write_text(out / "table2.tex", latex_table(caption, "tab:tracking_comparison", header, body, notes))
    side = ctx.provenance(
        {c.ctx_attr: found[c.key] for c in CONTROLLERS if found[c.key] is not None},
        figure=NAME,
        files=[md.name, tex.name],
        evaluated_on={
            col: "measured-robot stand-in" if on_standin else "nominal simulator (PD), not the measured robot"
            for col, _, on_standin in COLUMNS
        },
        domain_randomization=False,
        standin=standin.to_dict(),
        controllers=controllers,
        num_envs=n,
        seconds_per_row=s.tracking_seconds,
        hold_s=s.tracking_hold,
        settle_s=s.tracking_settle,
        rows=rows,
    )
    write_json(out / "table2.json", side)
    measured = [col for col, *_ in COLUMNS if col in falls]
    return {"files": [md.name, tex.name, "table2.json"], "note": f"measured: {', '.join(measured)}"}
