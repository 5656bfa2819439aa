"""2D drawing shared by the push figures: top-view trajectories with intermediate states, and the
object-goal distance / yaw error over time."""

from __future__ import annotations

import numpy as np

from helom.figures.marks import FOOT_RGBA, foot_positions, model_for
from helom.figures.push import CYLINDER_SHAPE, PushRecord

ROBOT_RADIUS = 0.26  # m, Daisy's chassis (leg mounts at 0.19-0.24 m) drawn as a disc
SUCCESS_DIST, SUCCESS_YAW_DEG = 0.05, 5.0


def outline(rec: PushRecord, xy: np.ndarray, yaw: float) -> np.ndarray:
    """Closed footprint polyline (N, 2) of the object at `xy`, `yaw`."""
    half = 0.5 * rec.object_size
    if rec.scenario.shape == CYLINDER_SHAPE:
        a = np.linspace(0, 2 * np.pi, 33)
        return xy + half[1] * np.stack([np.cos(a), np.sin(a)], -1)
    c = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1], [1, 1]]) * half[:2]
    rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    return xy + c @ rot.T


def draw_topview(
    ax, rec: PushRecord, mjm, states: list[int] | None = None, labels: str = "abcdefgh", upto=None
):
    """Paths of base and object, the target, intermediate states with letters, foot contacts."""
    upto = rec.qpos.shape[0] - 1 if upto is None else upto
    sl = slice(0, upto + 1)
    t_out = outline(rec, rec.target[:2], rec.target[2])
    ax.fill(t_out[:, 0], t_out[:, 1], color="tab:green", alpha=0.18, lw=0)
    ax.plot(t_out[:, 0], t_out[:, 1], "--", color="tab:green", lw=1.4, label="target")
    ax.plot(*rec.base_xy[sl].T, color="tab:blue", lw=1.5, label="robot base")
    ax.plot(*rec.object_xy[sl].T, color="tab:orange", lw=1.5, label="object")
    feet = foot_positions(model_for(mjm, rec), rec.qpos[sl])
    for i, name in enumerate(("left front foot contact", "right front foot contact")):
        on = rec.contact[sl, i] > 0.5
        if on.any():
            ax.scatter(feet[on, i, 0], feet[on, i, 1], s=5, color=FOOT_RGBA[i][:3], label=name, zorder=3)
    for j, k in enumerate(states or []):
        alpha = 0.35 + 0.65 * (j + 1) / len(states)
        o = outline(rec, rec.object_xy[k], rec.object_yaw[k])
        ax.plot(o[:, 0], o[:, 1], color="tab:orange", alpha=alpha, lw=1)
        bx, by = rec.base_xy[k]
        ax.add_patch(_circle(bx, by, alpha))
        h = rec.base_yaw[k]
        ax.arrow(bx, by, 0.3 * np.cos(h), 0.3 * np.sin(h), width=0.012, color="tab:blue", alpha=alpha)
        ax.annotate(f"({labels[j]})", rec.object_xy[k], textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)


def _circle(x, y, alpha):
    from matplotlib.patches import Circle

    return Circle((x, y), ROBOT_RADIUS, fill=False, ec="tab:blue", alpha=alpha, lw=1)


def draw_snapshots(fig, specs, images, titles: list[str]) -> None:
    """Rendered snapshots in the given subplot specs (one per image), each with its title."""
    for j, (img, title) in enumerate(zip(images, titles, strict=True)):
        a = fig.add_subplot(specs[j])
        a.imshow(img)
        a.set_axis_off()
        a.set_title(title, fontsize=8)


def draw_errors(ax, rec: PushRecord, states: list[int] | None = None, labels: str = "abcdefgh"):
    """Object-goal distance (left axis) and yaw error (right axis) over time, success thresholds."""
    t = rec.time
    ax.plot(t, rec.distance, color="tab:orange", label="distance to goal")
    ax.axhline(SUCCESS_DIST, color="tab:orange", ls=":", lw=1)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("distance (m)", color="tab:orange")
    ax2 = ax.twinx()
    ax2.plot(t, np.degrees(rec.yaw_error), color="tab:purple", label="yaw error")
    ax2.axhline(SUCCESS_YAW_DEG, color="tab:purple", ls=":", lw=1)
    ax2.set_ylabel("yaw error (deg)", color="tab:purple")
    for j, k in enumerate(states or []):
        ax.axvline(t[k], color="0.6", lw=0.6)
        ax.text(t[k], ax.get_ylim()[1], labels[j], fontsize=7, ha="center", va="bottom")
    if rec.success_step >= 0:
        ax.axvline(t[rec.success_step], color="tab:green", lw=1.2)
    if rec.disturb_step >= 0:
        ax.axvline(t[rec.disturb_step], color="tab:red", lw=1.2, ls="--")
    ax.grid(alpha=0.3)
    return ax2


def outcome_text(rec: PushRecord) -> str:
    s = rec.summary()
    if s["success"]:
        return f"success at {s['success_time_s']:.1f} s"
    d, yaw, t = s["final_distance_m"], s["final_yaw_error_deg"], s["recorded_s"]
    what = f"not reached within {t:.1f} s" if rec.end == "budget" else f"{rec.end} at {t:.1f} s"
    return f"{what}: d {d:.2f} m, yaw {yaw:.0f} deg"


def state_indices(rec: PushRecord, n: int = 8) -> list[int]:
    return [int(k) for k in np.linspace(0, rec.qpos.shape[0] - 1, n).round()]
