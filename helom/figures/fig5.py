"""Fig. 5-like: the disturbance test. The object is shifted sideways and turned once mid-push
(`helom.eval.push.DISTURB`, `PlannerEnv.disturb_midway`); (A) the path up to the disturbance
and the jump, (B) the replanned path after it, the distance / yaw error over time with the
disturbance marked, and snapshots right before, right after and later."""

from __future__ import annotations

import numpy as np

from helom.eval.push import DISTURB
from helom.figures.checkpoints import planner_file, push_policies
from helom.figures.common import Context, pyplot, save_figure, write_json
from helom.figures.plots import draw_errors, draw_snapshots, draw_topview, outcome_text, outline
from helom.figures.push import FIG5_SCENARIO, make_env, run_push

NAME = "fig5_disturbance"


def make(ctx: Context) -> dict:
    from helom.envs.planner import trained_friction_combine
    from helom.figures.marks import render_snapshots

    planner, label, controller = push_policies(ctx)
    env = make_env(controller, 1, ctx.device, ctx.seed, friction_combine=trained_friction_combine(planner))
    steps = int(round(ctx.sizes.push_seconds / env.dt))
    # the disturbance must fall inside the figure's budget: at the latest a third into it
    disturb = {**DISTURB, "latest_step": min(DISTURB["latest_step"], max(steps // 3, 1))}
    rec = run_push(
        env,
        planner,
        [FIG5_SCENARIO],
        ctx.sizes.push_seconds,
        disturb=disturb,
        disturb_seed=ctx.seed,
        progress_bar=ctx.progress,
        desc=NAME,
    )[0]
    mjm = env.inner.sim.mjm
    last = rec.qpos.shape[0] - 1
    k = rec.disturb_step
    if k > 0:
        snaps = [k - 1, k, min(k + (last - k) // 2, last), last]
        names = ["(A) just before", "(A) just after", "(B) replanning", "(B) end"]
    else:
        snaps, names = [0, last // 2, last], ["start", "middle", "end"]
    frames, render_note = render_snapshots(mjm, rec, snaps, ctx.sizes.width, ctx.sizes.height)

    plt = pyplot()
    ncol = max(len(frames), 1)
    fig = plt.figure(figsize=(2.6 * max(ncol, 4), 10.0))
    gs = fig.add_gridspec(3, ncol, height_ratios=[3.0, 1.3, 1.6 if frames else 0.01])
    ax = fig.add_subplot(gs[0, :])
    if k > 0:
        draw_topview(ax, rec, mjm, upto=k - 1)
        pre, post = rec.object_xy[k - 1], rec.object_xy[k]
        ax.annotate("", post, pre, arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 1.8})
        o = outline(rec, pre, rec.object_yaw[k - 1])
        ax.plot(o[:, 0], o[:, 1], color="tab:red", lw=1, ls=":")
        ax.plot(*rec.object_xy[k:].T, color="tab:pink", lw=1.8, label="object after the disturbance (B)")
        ax.plot(*rec.base_xy[k:].T, color="tab:cyan", lw=1.3, label="robot after the disturbance (B)")
        o = outline(rec, post, rec.object_yaw[k])
        ax.plot(o[:, 0], o[:, 1], color="tab:red", lw=1.2, label="disturbed object (A)")
        for j in (last,):
            o = outline(rec, rec.object_xy[j], rec.object_yaw[j])
            ax.plot(o[:, 0], o[:, 1], color="tab:pink", lw=1)
        shift = float(np.linalg.norm(post - pre))
        turn = float(np.degrees(abs(np.angle(np.exp(1j * (rec.object_yaw[k] - rec.object_yaw[k - 1]))))))
        what = f"disturbance at {rec.time[k]:.1f} s: {shift:.2f} m, {turn:.0f} deg"
    else:
        draw_topview(ax, rec, mjm)
        shift = turn = None
        what = "no disturbance happened within the recorded episode"
    ax.legend(fontsize=7, loc="best")
    ax.set_title(
        f"Fig. 5-like (simulation): {FIG5_SCENARIO.describe()}; {what}\n{label}; {outcome_text(rec)}",
        fontsize=9,
    )
    draw_errors(fig.add_subplot(gs[1, :]), rec)
    titles = [f"{names[j]}, t = {rec.time[s]:.1f} s" for j, s in enumerate(snaps)]
    draw_snapshots(fig, [gs[2, j] for j in range(len(frames))], frames, titles)
    fig.tight_layout()
    png = save_figure(fig, ctx.out / f"{NAME}.png", dpi=80)
    side = ctx.provenance(
        {"controller": ctx.controller, "planner": planner_file(planner)},
        figure=NAME,
        files=[png.name],
        planner_label=label,
        scenario=FIG5_SCENARIO.__dict__,
        disturbance=disturb,
        disturbance_applied={"shift_m": shift, "turn_deg": turn} if k > 0 else None,
        seconds_budget=ctx.sizes.push_seconds,
        snapshots_s=[float(rec.time[s]) for s in snaps],
        render_note=render_note,
        result=rec.summary(),
    )
    write_json(ctx.out / f"{NAME}.json", side)
    return {"files": [png.name, f"{NAME}.json"], "note": f"{label}; {what}; {outcome_text(rec)}"}
