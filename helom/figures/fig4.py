"""Fig. 4-like: a grid of representative scenarios (`push.fig4_scenarios`), each rendered headless
at its final state with the target footprint, the object's (orange) and robot's (blue) paths and the
front-foot markers; the object and target of every tile are listed under it. The primitive objects
share one batched env (one world each), the irregular object gets its own."""

from __future__ import annotations

from pathlib import Path

from helom.eval.push import NoIrregularObjects, irregular_folders
from helom.figures.checkpoints import planner_file, push_policies
from helom.figures.common import Context, Skip, pyplot, rel, save_figure, write_json
from helom.figures.plots import outcome_text
from helom.figures.push import IRREGULAR_SHAPE, fig4_scenarios, make_env, run_push

NAME = "fig4_scenarios"


def _irregular_folder() -> tuple[Path | None, str | None]:
    try:
        return irregular_folders()[0], None
    except NoIrregularObjects as e:
        return None, str(e)


def make(ctx: Context) -> dict:
    from helom.figures.marks import render_states
    from helom.render import RenderBackendError
    from helom.render.gl import make_gl_context

    try:  # fail before the rollouts when no frame could be drawn
        gl, _ = make_gl_context(8, 8)
        gl.free()
    except RenderBackendError as e:
        raise Skip(f"no headless GL context for the renders: {e}") from None
    from helom.envs.planner import trained_friction_combine

    planner, label, controller = push_policies(ctx)
    folder, irregular_note = _irregular_folder()
    scenarios = fig4_scenarios(folder)
    groups = [
        [s for s in scenarios if s.shape != IRREGULAR_SHAPE],
        [s for s in scenarios if s.shape == IRREGULAR_SHAPE],
    ]
    tiles = []
    for group in groups:
        if not group:
            continue
        env = make_env(
            controller,
            len(group),
            ctx.device,
            ctx.seed,
            irregular=group[0].irregular,
            friction_combine=trained_friction_combine(planner),
        )
        recs = run_push(
            env,
            planner,
            group,
            ctx.sizes.push_seconds,
            progress_bar=ctx.progress,
            desc=f"{NAME} ({len(group)} worlds)",
        )
        mjm = env.inner.sim.mjm
        for rec in recs:
            last = rec.qpos.shape[0] - 1
            img = render_states(mjm, rec, [last], ctx.sizes.width, ctx.sizes.height)[0]
            tiles.append((rec, img))

    plt = pyplot()
    ncol = 4
    nrow = (len(tiles) + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.3 * ncol, 3.05 * nrow), squeeze=False)
    for ax in axes.ravel():
        ax.set_axis_off()
    for j, (rec, img) in enumerate(tiles):
        ax = axes.ravel()[j]
        ax.imshow(img)
        ax.set_title(f"({chr(97 + j)}) {rec.scenario.title}\n{outcome_text(rec)}", fontsize=7.5)
        ax.text(
            0.5, -0.04, rec.scenario.describe(), transform=ax.transAxes, ha="center", va="top", fontsize=6
        )
    fig.suptitle(f"Fig. 4-like (simulation): representative scenarios, final states; {label}", fontsize=9)
    fig.tight_layout()
    png = save_figure(fig, ctx.out / f"{NAME}.png", dpi=80)
    side = ctx.provenance(
        {"controller": ctx.controller, "planner": planner_file(planner)},
        figure=NAME,
        files=[png.name],
        planner_label=label,
        seconds_budget=ctx.sizes.push_seconds,
        irregular_note=irregular_note,
        scenarios=[_scenario_record(rec) for rec, _ in tiles],
    )
    write_json(ctx.out / f"{NAME}.json", side)
    ok = sum(rec.success_step >= 0 for rec, _ in tiles)
    return {"files": [png.name, f"{NAME}.json"], "note": f"{label}; {ok}/{len(tiles)} reached the target"}


def _scenario_record(rec) -> dict:
    """A scenario's JSON record: its fields (the irregular object's folder relative to the checkout, so
    the committed JSON names no machine's path) and its result."""
    d = {**rec.scenario.__dict__, "result": rec.summary()}
    if d.get("irregular"):
        d["irregular"] = rel(d["irregular"])
    return d
