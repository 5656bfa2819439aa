"""Headless renders of recorded pushes with markers drawn into the 3D scene (EGL / OSMesa).

Markers are extra scene geoms (no physics): the target footprint, the object's and the robot's paths
as dots, and the front feet: a white dot without object contact, a coloured dot plus an arrow along
the foot's motion while it touches the object (the paper's Fig. 3 convention). The GL context comes
from `helom.render.gl.make_gl_context`; the scene is updated and drawn here so the markers can be
added between `mjv_updateScene` and `mjr_render`.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from helom.figures.push import CYLINDER_SHAPE, PushRecord
from helom.render.gl import GLRenderer

FOOT_SITES = ("L1_foot", "L2_foot")
FOOT_RGBA = ((0.90, 0.15, 0.15, 1.0), (0.55, 0.20, 0.85, 1.0))
"""Left front (L1) red, right front (L2) purple."""
TARGET_RGBA = (0.10, 0.75, 0.25, 0.45)
OBJECT_PATH_RGBA = (1.0, 0.55, 0.05, 0.9)
ROBOT_PATH_RGBA = (0.10, 0.35, 0.90, 0.9)


@dataclass
class Mark:
    kind: str
    """'box', 'cylinder', 'sphere' or 'arrow'."""
    pos: tuple
    size: tuple = (0.02, 0.02, 0.02)
    yaw: float = 0.0
    rgba: tuple = (1.0, 1.0, 1.0, 1.0)
    to: tuple | None = None
    """Arrow end point."""


_GEOM = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "arrow": mujoco.mjtGeom.mjGEOM_ARROW,
}


def _yaw_mat(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0])


class MarkRenderer(GLRenderer):
    """Offscreen renderer of one model with per-frame markers; `close()` it (or use `with`)."""

    def __init__(self, mjm: mujoco.MjModel, width: int = 320, height: int = 240):
        super().__init__(mjm, width, height)
        self.data = mujoco.MjData(mjm)

    def render(self, qpos: np.ndarray, camera: mujoco.MjvCamera, marks: list[Mark]) -> np.ndarray:
        d = self.data
        d.qpos[:] = qpos
        mujoco.mj_forward(self.mjm, d)
        return super().render(d, camera, decorate=lambda scn: _add_marks(scn, marks))


def _add_marks(scn: mujoco.MjvScene, marks: list[Mark]) -> None:
    for m in marks:
        if scn.ngeom >= scn.maxgeom:
            break
        g = scn.geoms[scn.ngeom]
        if m.kind == "arrow":
            mujoco.mjv_initGeom(
                g, _GEOM["arrow"], np.zeros(3), np.zeros(3), np.eye(3).ravel(), np.array(m.rgba)
            )
            mujoco.mjv_connector(g, _GEOM["arrow"], m.size[0], np.array(m.pos), np.array(m.to))
        else:
            mujoco.mjv_initGeom(
                g, _GEOM[m.kind], np.array(m.size), np.array(m.pos), _yaw_mat(m.yaw), np.array(m.rgba)
            )
        scn.ngeom += 1


def model_for(mjm: mujoco.MjModel, rec: PushRecord) -> mujoco.MjModel:
    """A copy of `mjm` with the recorded world's geom sizes (its box or cylinder)."""
    if rec.geom_size is None:
        return mjm
    m = mjm.__copy__()
    m.geom_size[:] = rec.geom_size
    return m


def foot_positions(mjm: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """(T, 2, 3) world positions of the front feet for every row of qpos (T, nq)."""
    ids = [mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_SITE, s) for s in FOOT_SITES]
    d = mujoco.MjData(mjm)
    out = np.empty((qpos.shape[0], 2, 3))
    for k, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(mjm, d)
        out[k] = d.site_xpos[ids]
    return out


def target_mark(rec: PushRecord) -> Mark:
    half = 0.5 * rec.object_size
    x, y, yaw = rec.target
    if rec.scenario.shape == CYLINDER_SHAPE:
        return Mark("cylinder", (x, y, 0.004), (half[1], 0.004, 0.0), 0.0, TARGET_RGBA)
    return Mark("box", (x, y, 0.004), (half[0], half[1], 0.004), float(yaw), TARGET_RGBA)


def path_marks(xy: np.ndarray, rgba: tuple, upto: int, n: int = 40, z: float = 0.01) -> list[Mark]:
    idx = np.unique(np.linspace(0, max(upto, 0), min(n, upto + 1)).astype(int))
    return [Mark("sphere", (xy[k, 0], xy[k, 1], z), (0.015, 0.015, 0.015), 0.0, rgba) for k in idx]


def foot_marks(feet: np.ndarray, contact: np.ndarray, k: int) -> list[Mark]:
    """Front-foot markers at state k: white dot (no contact) or coloured dot + motion arrow."""
    out = []
    for i in range(2):
        p = feet[k, i]
        if contact[k, i] > 0.5:
            out.append(Mark("sphere", tuple(p), (0.035,) * 3, 0.0, FOOT_RGBA[i]))
            a, b = max(k - 3, 0), min(k + 3, feet.shape[0] - 1)
            v = feet[b, i] - feet[a, i]
            v[2] = 0.0
            if np.linalg.norm(v) > 1e-3:
                to = p + 0.25 * v / np.linalg.norm(v)
                out.append(Mark("arrow", tuple(p), (0.02,), 0.0, FOOT_RGBA[i], tuple(to)))
        else:
            out.append(Mark("sphere", tuple(p), (0.03,) * 3, 0.0, (1.0, 1.0, 1.0, 1.0)))
    return out


def camera(lookat, distance: float, azimuth: float, elevation: float) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = lookat
    cam.distance, cam.azimuth, cam.elevation = float(distance), float(azimuth), float(elevation)
    return cam


def framing_camera(rec: PushRecord, upto: int | None = None, elevation: float = -50.0) -> mujoco.MjvCamera:
    """A free camera over the robot's and object's paths and the target, from behind the robot."""
    upto = rec.qpos.shape[0] - 1 if upto is None else upto
    pts = np.concatenate([rec.base_xy[: upto + 1], rec.object_xy[: upto + 1], rec.target[None, :2]])
    lo, hi = pts.min(0), pts.max(0)
    centre = 0.5 * (lo + hi)
    spread = float(np.max(hi - lo))
    az = float(np.degrees(rec.base_yaw[0])) + 35.0
    return camera((centre[0], centre[1], 0.15), 1.2 + 1.0 * spread, az, elevation)


def render_states(
    mjm: mujoco.MjModel,
    rec: PushRecord,
    indices: list[int],
    width: int,
    height: int,
    *,
    cam: mujoco.MjvCamera | None = None,
    paths: bool = True,
) -> list[np.ndarray]:
    """Frames of `rec` at state `indices` with target, paths (up to each state) and foot markers."""
    model = model_for(mjm, rec)
    feet = foot_positions(model, rec.qpos)
    out = []
    with MarkRenderer(model, width, height) as r:
        for k in indices:
            marks = [target_mark(rec)]
            if paths:
                marks += path_marks(rec.object_xy, OBJECT_PATH_RGBA, k)
                marks += path_marks(rec.base_xy, ROBOT_PATH_RGBA, k)
            marks += foot_marks(feet, rec.contact, k)
            out.append(r.render(rec.qpos[k], cam or framing_camera(rec), marks))
    return out


def render_snapshots(
    mjm: mujoco.MjModel, rec: PushRecord, indices: list[int], width: int, height: int
) -> tuple[list[np.ndarray], str | None]:
    """`render_states`, or no frames and a note saying why when no headless GL backend is available
    (a figure then keeps its plots and leaves the snapshot row out)."""
    from helom.render import RenderBackendError

    try:
        return render_states(mjm, rec, indices, width, height), None
    except RenderBackendError as e:
        return [], f"snapshots left out: {e}"
