"""Table I: success rate and average completion time of HeLoM and its four ablations.

Each method with a checkpoint runs through `helom.eval.push.evaluate_episodes` (same episodes for
every method: same seed and world layout, no curriculum, the 25 s limit, success d < 0.05 m and
yaw error < 5 deg). A method without a checkpoint gets "not trained" in its cells and the JSON says
which file was missing; no number is ever filled in for it. Named variants beyond the paper
(`helom.eval.push.VARIANTS`) follow the paper's rows, on the same episodes, when their checkpoint is
there (no paper value; absent ones are left out of the table and listed in the JSON).
"""

from __future__ import annotations

import json
from pathlib import Path

from helom.eval.push import TABLE_I, VARIANTS, evaluate_episodes
from helom.figures.checkpoints import RANDOM, controller_for, find_planner, planner_path
from helom.figures.common import Context, rel, write_json, write_text
from helom.figures.tables import latex_table, markdown_table

NAME = "table1"
NOT_TRAINED = "not trained"


def _fmt(x: float | None, nd: int) -> str:
    return "-" if x is None else f"{x:.{nd}f}"


def _checkpoint_for(ctx: Context, key: str):
    """(path or None, reason when None)."""
    if key == "helom" and ctx.planner is not None:
        if ctx.planner == RANDOM:
            return None, "--planner random is an untrained policy; Table I reports trained checkpoints only"
        return ctx.planner, None
    found = find_planner(ctx.checkpoints, key)
    if found is None:
        return None, f"no checkpoint at {rel(planner_path(ctx.checkpoints, key))}"
    return found, None


def _trained_iterations(policy: Path) -> int | None:
    """PPO iterations of an exported planner, from its sidecar (None when it does not say)."""
    try:
        return json.loads(Path(policy).with_suffix(".json").read_text())["policy"].get("iteration")
    except (OSError, ValueError, KeyError, TypeError):
        return None


def make(ctx: Context) -> dict:
    episodes = ctx.sizes.table1_episodes
    seconds = ctx.sizes.table1_seconds
    rows: dict[str, dict] = {}
    checkpoints: dict = {}
    controllers: dict[Path, object] = {}  # each planner runs with the controller it was trained on

    def measure(key: str, path: Path, row: dict) -> None:
        from helom.envs.planner_train import load_frozen_policy

        checkpoints[f"planner_{key}"] = path
        planner = load_frozen_policy(path, ctx.device, "planner")
        ctl = controller_for(ctx, planner)
        checkpoints[f"controller_{key}"] = ctl
        if ctl not in controllers:
            controllers[ctl] = load_frozen_policy(ctl, ctx.device, "controller")
        res = evaluate_episodes(
            planner,
            controllers[ctl],
            episodes,
            device=ctx.device,
            seed=ctx.seed,
            episode_seconds=seconds,
            label=row["method"],
        )
        rows[key] = {
            **row,
            "status": "measured",
            "iterations": _trained_iterations(path),
            **res,  # incl. friction_combine: each planner runs under its training physics
        }

    for key, (method, paper_sr, paper_t) in TABLE_I.items():
        path, reason = _checkpoint_for(ctx, key)
        row = {"method": method, "paper_success_rate": paper_sr, "paper_avg_time_s": paper_t}
        if path is None:
            rows[key] = {**row, "status": NOT_TRAINED, "reason": reason}
            print(f"  {method:40s} {NOT_TRAINED} ({reason})", flush=True)
            continue
        measure(key, path, row)
    absent = {}
    for key, method in VARIANTS.items():
        if ctx.planner is not None:  # --planner replaces HeLoM's row: the table is then about that planner
            absent[key] = "--planner given"
        elif (path := find_planner(ctx.checkpoints, key)) is None:
            absent[key] = rel(planner_path(ctx.checkpoints, key))
        else:
            measure(key, path, {"method": method, "paper_success_rate": None, "paper_avg_time_s": None})

    if ctx.quick:
        size_note = f"Quick run: {episodes} episodes per method (the paper: 1000)."
    elif episodes != 1000:
        size_note = f"Reduced run: {episodes} episodes per method (the paper: 1000)."
    else:
        size_note = "1000 episodes per method, as the paper."
    notes = [
        size_note,
        f"Simulation (mujoco_warp, device {ctx.device}), evaluation seed {ctx.seed}, every method on the "
        f"same episodes; success: object within 0.05 m and 5 deg of the target before {seconds:g} s; "
        "average time over the successful episodes. Ours beside the paper's value (paper: Isaac Gym). "
        "Distance: median over the episodes of the object's distance to its target at the start and at "
        "the end of the episode (ours only; not in the paper).",
        f'"{NOT_TRAINED}": no checkpoint of that method exists in this checkout (reason in table1.json).',
    ]
    variants = [VARIANTS[k] for k in VARIANTS if k in rows]
    if variants:
        notes.append(
            f"{', '.join(variants)}: a named variant beyond the paper (a change of method beside HeLoM's "
            "reference run; what changed and why: its checkpoint folder's README.md); no paper value."
        )
    by_controller: dict[str, list[str]] = {}
    for key, r in rows.items():
        if f"controller_{key}" in checkpoints:
            by_controller.setdefault(rel(checkpoints[f"controller_{key}"]), []).append(r["method"])
    if by_controller:  # each planner's actions are commands for the controller it was trained on
        notes.append(
            "Frozen controller: "
            + "; ".join(f"{', '.join(methods)}: {path}" for path, methods in by_controller.items())
            + "."
        )
    if any(r.get("iterations") is not None for r in rows.values()):  # a short run says so in its own row
        note = "PPO iterations: what each method's exported checkpoint was trained for (its policy.json)"
        ref = rows.get("helom", {}).get("iterations")
        if ref is not None:
            note += f"; the ablations are trained to HeLoM's {ref}: one with fewer is a run in progress, "
            note += "not that method's result"
        notes.append(note + ".")
    # Beyond the paper: where the objects end up (median over episodes), so a method that rarely
    # succeeds still shows how far it pushed.
    header = [
        "Method",
        "Success rate (%)",
        "paper",
        "Average time (s)",
        "paper",
        "Distance to target (m), start -> end",
        "PPO iterations",
    ]
    body = []
    for r in rows.values():
        if r["status"] == NOT_TRAINED:
            sr = t = dist = NOT_TRAINED
        else:
            sr, t = _fmt(r["success_rate"], 1), _fmt(r["avg_time_s"], 2)
            ge = r["goal_error"]
            dist = f"{ge['start_distance_m_median']:.2f} -> {ge['final_distance_m_median']:.2f}"
        its = "-" if r.get("iterations") is None else str(r["iterations"])
        body.append(
            [r["method"], sr, _fmt(r["paper_success_rate"], 1), t, _fmt(r["paper_avg_time_s"], 2), dist, its]
        )

    out = ctx.out
    md = write_text(
        out / "table1.md", markdown_table("Table I: push success rate and time", header, body, notes)
    )
    caption = "Success rate and average completion time (ours beside the paper's)"
    tex = write_text(out / "table1.tex", latex_table(caption, "tab:success_rate", header, body, notes))
    side = ctx.provenance(
        checkpoints,
        figure=NAME,
        files=[md.name, tex.name],
        episodes_per_method=episodes,
        episode_seconds=seconds,
        rows=rows,
        variants_absent=absent,
    )
    write_json(out / "table1.json", side)
    measured = [k for k, r in rows.items() if r["status"] == "measured"]
    return {
        "files": [md.name, tex.name, "table1.json"],
        "note": f"measured: {measured or 'none'}; not trained: "
        f"{[k for k in rows if k not in measured] or 'none'}",
    }
