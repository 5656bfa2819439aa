"""The committed controller walking in plain MuJoCo (`helom.deploy.runner.run_episode`, no Warp):
a filmstrip and a short video of the rollout, and the commanded vs measured base velocities.

Command schedule over the episode (base frame): stand, walk forward, walk forward while turning,
walk sideways, front feet at their neutral targets throughout.
"""

from __future__ import annotations

import numpy as np

from helom.figures.common import Context, pyplot, save_figure, write_json

NAME = "controller_walk"
PHASES = (  # (start as a fraction of the episode, vx m/s, vy m/s, wz rad/s)
    (0.00, 0.0, 0.0, 0.0),
    (0.10, 0.3, 0.0, 0.0),
    (0.45, 0.2, 0.0, 0.5),
    (0.75, 0.0, 0.15, 0.0),
)
FILMSTRIP_FRAMES = 6
VIDEO_FPS = 25.0


def command_fn(sidecar, seconds: float):
    base = np.asarray(sidecar.command_default, dtype=np.float64)
    lay = sidecar.command_layout
    cols = [lay.index(c) for c in ("vx", "vy", "wz")]

    def fn(t: float) -> np.ndarray:
        phase = [p for p in PHASES if t >= p[0] * seconds][-1]
        cmd = base.copy()
        cmd[cols] = phase[1:]
        return cmd

    return fn, cols


def make(ctx: Context) -> dict:
    from helom.deploy.runner import run_episode
    from helom.deploy.sidecar import read_sidecar
    from helom.model.scene import SceneConfig, build_scene
    from helom.render import RenderBackendError, save_video

    seconds = ctx.sizes.walk_seconds
    sidecar = read_sidecar(ctx.controller.with_suffix(".json"))
    mjm = build_scene(SceneConfig(with_object=False))
    fn, cols = command_fn(sidecar, seconds)
    log = run_episode(mjm, ctx.controller, sidecar, fn, seconds)

    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 5.6), sharex=True)
    t = log.time[1:]
    measured = (log.base_lin_vel[1:, 0], log.base_lin_vel[1:, 1], log.base_ang_vel[1:, 2])
    names = ("v_x (m/s)", "v_y (m/s)", "w_z (rad/s)")
    errors = {}
    settle = t >= 1.0  # skip the first second (standing up from the home pose, first step)
    for ax, col, meas, name in zip(axes, cols, measured, names, strict=True):
        cmd = log.commands[:, col]
        ax.plot(t, cmd, "k--", lw=1.2, label="command")
        ax.plot(t, meas, color="tab:blue", lw=1.0, label="measured")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        errors[name.split()[0]] = float(np.mean(np.abs(cmd[settle] - meas[settle]))) if settle.any() else None
    axes[0].legend(fontsize=7, ncol=2)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(
        "Committed controller in plain MuJoCo (helom.deploy): command vs measured base velocity"
        + (" - FELL" if log.fell else ""),
        fontsize=9,
    )
    fig.tight_layout()
    files = [save_figure(fig, ctx.out / f"{NAME}_velocity.png", dpi=85).name]

    render_note = None
    idx = np.linspace(0, len(log.qpos) - 1, FILMSTRIP_FRAMES).round().astype(int)
    try:
        strip, frames = _renders(mjm, log, idx, sidecar.control_rate_hz, ctx.sizes.width, ctx.sizes.height)
    except RenderBackendError as e:
        render_note = f"filmstrip and video left out: {e}"
    else:
        fig, axes = plt.subplots(1, len(idx), figsize=(2.2 * len(idx), 2.4))
        for ax, k, img in zip(axes, idx, strip, strict=True):
            ax.imshow(img)
            ax.set_axis_off()
            c = log.commands[min(k, len(log.commands) - 1)][cols]
            ax.set_title(f"t = {log.time[k]:.1f} s\ncmd ({c[0]:.2f}, {c[1]:.2f}, {c[2]:.2f})", fontsize=7)
        fig.suptitle(
            "Committed controller in plain MuJoCo; cmd = (v_x, v_y, w_z), blue: base path", fontsize=8
        )
        fig.tight_layout()
        files.append(save_figure(fig, ctx.out / f"{NAME}_filmstrip.png", dpi=90).name)
        stride = max(int(round(sidecar.control_rate_hz / VIDEO_FPS)), 1)
        files.append(save_video(ctx.out / f"{NAME}.mp4", frames, fps=sidecar.control_rate_hz / stride).name)
    side = ctx.provenance(
        {"controller": ctx.controller},
        figure=NAME,
        files=files,
        seconds=seconds,
        simulator="plain MuJoCo (helom.deploy.runner.run_episode), nominal Daisy model, flat ground",
        phases=[
            dict(zip(("start_s", "vx", "vy", "wz"), (p[0] * seconds, *p[1:]), strict=True)) for p in PHASES
        ],
        filmstrip_times_s=[
            float(log.time[k])
            for k in np.linspace(0, len(log.qpos) - 1, FILMSTRIP_FRAMES).round().astype(int)
        ],
        result={
            "fell": bool(log.fell),
            "forward_distance_m": log.forward_distance(),
            "mean_abs_error_after_1s": errors,
        },
        render_note=render_note,
    )
    write_json(ctx.out / f"{NAME}.json", side)
    e = ", ".join(f"{k} {v:.3f}" for k, v in errors.items() if v is not None)
    return {"files": [*files, f"{NAME}.json"], "note": f"mean |command - measured| after 1 s: {e}"}


def _renders(mjm, log, idx, rate_hz: float, width: int, height: int):
    """Filmstrip frames at `idx` and video frames at ~VIDEO_FPS, from one fixed side camera over the
    whole path (a tracking camera over a plain floor would hide the motion), the path so far drawn."""
    from helom.figures.marks import ROBOT_PATH_RGBA, MarkRenderer, camera, path_marks
    from helom.figures.push import quat_yaw

    xy = log.base_pos[:, :2]
    lo, hi = xy.min(0), xy.max(0)
    centre = 0.5 * (lo + hi)
    spread = float(np.max(hi - lo))
    yaw0 = float(np.degrees(quat_yaw(log.base_quat[0])))
    cam = camera((centre[0], centre[1], 0.15), 1.4 + 1.0 * spread, yaw0 + 90.0, -30.0)
    stride = max(int(round(rate_hz / VIDEO_FPS)), 1)
    with MarkRenderer(mjm, width, height) as r:
        strip = [r.render(log.qpos[k], cam, path_marks(xy, ROBOT_PATH_RGBA, k)) for k in idx]
        frames = np.stack(
            [
                r.render(log.qpos[k], cam, path_marks(xy, ROBOT_PATH_RGBA, k))
                for k in range(0, len(log.qpos), stride)
            ]
        )
    return strip, frames
