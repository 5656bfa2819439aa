"""`render_rollout`: frames of a qpos trajectory from either back end (see README.md beside this)."""

from __future__ import annotations

import mujoco
import numpy as np

from helom.render.gl import GLRenderer, RenderBackendError, make_camera

BACKENDS = ("auto", "gl", "egl", "osmesa", "warp")


def _model_copy(mjm: mujoco.MjModel, geom_size: np.ndarray | None) -> mujoco.MjModel:
    if geom_size is None:
        return mjm
    geom_size = np.asarray(geom_size, dtype=np.float64)
    if geom_size.shape != (mjm.ngeom, 3):
        raise ValueError(f"geom_size: expected ({mjm.ngeom}, 3) (one world's sizes), got {geom_size.shape}")
    m = mjm.__copy__()
    m.geom_size[:] = geom_size
    return m


def render_rollout(
    mjm: mujoco.MjModel,
    qpos_traj: np.ndarray,
    camera=None,
    width: int = 320,
    height: int = 240,
    backend: str = "auto",
    geom_size: np.ndarray | None = None,
    device=None,
) -> np.ndarray:
    """Render every row of `qpos_traj` (T, nq); returns frames (T, H, W, 3) uint8.

    backend: "gl" (plain MuJoCo through EGL, else OSMesa), "egl", "osmesa", "warp" (mujoco_warp's
    renderer on `device`), or "auto" (GL if a context can be made, else Warp).
    camera: None (GL: a free camera framing the model; Warp: model camera 0), a model camera name or
    id, or for GL also a dict of free-camera settings / an MjvCamera (see `gl.make_camera`).
    geom_size: (ngeom, 3) sizes for this rollout's world (e.g. one row of `object_batch_arrays`).
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    qpos = np.asarray(qpos_traj, dtype=np.float64)
    if qpos.ndim == 1:
        qpos = qpos[None]
    if qpos.ndim != 2 or qpos.shape[1] != mjm.nq:
        raise ValueError(f"qpos_traj: expected (T, nq={mjm.nq}), got {np.shape(qpos_traj)}")
    model = _model_copy(mjm, geom_size)

    if backend in ("auto", "gl", "egl", "osmesa"):
        gl = None if backend in ("auto", "gl") else backend
        try:
            renderer = GLRenderer(model, width, height, gl=gl)
        except RenderBackendError:
            if backend != "auto":
                raise
        else:
            with renderer:
                cam = make_camera(model, camera)
                d = mujoco.MjData(model)
                frames = np.empty((qpos.shape[0], int(height), int(width), 3), dtype=np.uint8)
                for k, q in enumerate(qpos):
                    d.qpos[:] = q
                    mujoco.mj_forward(model, d)  # cameras/lights tracking the COM need com_pos too
                    frames[k] = renderer.render(d, cam)
                return frames

    from helom.render.warp_backend import WarpRenderer

    return WarpRenderer(
        model, width, height, camera=camera, chunk=min(8, qpos.shape[0]), device=device
    ).render_qpos(qpos)
