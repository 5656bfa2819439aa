"""Fig. 3-like: one complete push. Top: robot and object trajectories with intermediate states (a-h)
and the front feet's object contacts; middle: object-goal distance and yaw error over time; bottom:
rendered snapshots, front feet as white dots (no contact) or coloured dots with an arrow along the
foot's motion (in contact). Simulation (the paper's figure is a real-world trial)."""

from __future__ import annotations

from helom.figures.checkpoints import planner_file, push_policies
from helom.figures.common import Context, pyplot, save_figure, write_json
from helom.figures.plots import draw_errors, draw_snapshots, draw_topview, outcome_text, state_indices
from helom.figures.push import FIG3_SCENARIO, make_env, run_push

NAME = "fig3_push"
LETTERS = "abcdefgh"
SNAPSHOTS = (0, 2, 4, 5, 7)
"""Which of the 8 intermediate states get a rendered snapshot."""


def make(ctx: Context) -> dict:

    from helom.envs.planner import trained_friction_combine

    planner, label, controller = push_policies(ctx)
    env = make_env(controller, 1, ctx.device, ctx.seed, friction_combine=trained_friction_combine(planner))
    rec = run_push(
        env, planner, [FIG3_SCENARIO], ctx.sizes.push_seconds, progress_bar=ctx.progress, desc=NAME
    )[0]
    mjm = env.inner.sim.mjm
    states = state_indices(rec, len(LETTERS))
    snaps = [states[i] for i in SNAPSHOTS]
    from helom.figures.marks import render_snapshots

    frames, render_note = render_snapshots(mjm, rec, snaps, ctx.sizes.width, ctx.sizes.height)

    plt = pyplot()
    ncol = max(len(frames), 1)
    fig = plt.figure(figsize=(2.4 * max(ncol, 4), 10.5))
    gs = fig.add_gridspec(3, ncol, height_ratios=[3.0, 1.3, 1.5 if frames else 0.01])
    ax = fig.add_subplot(gs[0, :])
    draw_topview(ax, rec, mjm, states, LETTERS)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(
        f"Fig. 3-like (simulation): {FIG3_SCENARIO.title}, {FIG3_SCENARIO.describe()}\n"
        f"{label}; {outcome_text(rec)}",
        fontsize=9,
    )
    draw_errors(fig.add_subplot(gs[1, :]), rec, states, LETTERS)
    titles = [f"({LETTERS[SNAPSHOTS[j]]}) t = {rec.time[k]:.1f} s" for j, k in enumerate(snaps)]
    draw_snapshots(fig, [gs[2, j] for j in range(len(frames))], frames, titles)
    fig.tight_layout()
    png = save_figure(fig, ctx.out / f"{NAME}.png", dpi=80)
    side = ctx.provenance(
        {"controller": ctx.controller, "planner": planner_file(planner)},
        figure=NAME,
        files=[png.name],
        planner_label=label,
        scenario=FIG3_SCENARIO.__dict__,
        seconds_budget=ctx.sizes.push_seconds,
        states_s=[float(rec.time[k]) for k in states],
        snapshots_s=[float(rec.time[k]) for k in snaps],
        render_note=render_note,
        result=rec.summary(),
    )
    write_json(ctx.out / f"{NAME}.json", side)
    return {"files": [png.name, f"{NAME}.json"], "note": f"{label}; {outcome_text(rec)}"}
