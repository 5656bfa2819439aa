"""Plain MuJoCo rendering (mjr_render) in a headless OpenGL context: EGL or OSMesa.

`mujoco.Renderer` picks its GL back end from MUJOCO_GL when `mujoco` is first imported, which
other modules usually do before ours; so we make the context ourselves from `mujoco.egl` or
`mujoco.osmesa` and drive MjrContext directly. Only one PyOpenGL platform can live in a process:
once EGL is loaded OSMesa is not available and vice versa (PYOPENGL_PLATFORM decides).

Measured on the CPU dev machine (Mesa llvmpipe): EGL works with the system libEGL (no install);
OSMesa needs `apt-get install -y libosmesa6`. Both render 320x240 in ~25-45 ms a frame.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import mujoco
import numpy as np

GL_BACKENDS = ("egl", "osmesa")


class RenderBackendError(RuntimeError):
    """No headless GL context could be made; the message says what was tried and how to fix it."""


def _context_class(gl: str):
    if gl == "egl":
        from mujoco.egl import GLContext
    elif gl == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        raise ValueError(f"gl: expected one of {GL_BACKENDS}, got {gl!r}")
    return GLContext


def candidate_backends(gl: str | None = None) -> list[str]:
    """GL back ends to try in order: the one asked for, else what the environment fixes, else both."""
    if gl is not None:
        return [gl]
    fixed = (os.environ.get("PYOPENGL_PLATFORM") or os.environ.get("MUJOCO_GL") or "").lower()
    return [fixed] if fixed in GL_BACKENDS else list(GL_BACKENDS)


def make_gl_context(width: int, height: int, gl: str | None = None):
    """A current headless GL context and the name of its back end."""
    errors = []
    for name in candidate_backends(gl):
        try:
            ctx = _context_class(name)(width, height)
            ctx.make_current()
            return ctx, name
        except Exception as e:  # ImportError, missing libEGL / libOSMesa, no display device
            errors.append(f"{name}: {type(e).__name__}: {e}")
    raise RenderBackendError(
        "no headless OpenGL context (tried " + "; ".join(errors) + "). EGL needs libegl1 (Mesa or the "
        "NVIDIA driver); OSMesa needs `apt-get install -y libosmesa6` and no other PyOpenGL platform loaded "
        "(set MUJOCO_GL=osmesa before mujoco is imported)."
    )


def make_camera(mjm: mujoco.MjModel, camera) -> mujoco.MjvCamera:
    """MjvCamera from None (free camera framing the model), a camera name or id, a dict of free-camera
    settings (lookat, distance, azimuth, elevation; or trackbody=<name> to follow a body), or an
    MjvCamera (returned as is)."""
    if isinstance(camera, mujoco.MjvCamera):
        return camera
    cam = mujoco.MjvCamera()
    if camera is None or isinstance(camera, dict):
        settings = dict(camera or {})
        mujoco.mjv_defaultFreeCamera(mjm, cam)
        cam.distance = 1.2 * mjm.stat.extent
        cam.azimuth, cam.elevation = 135.0, -25.0
        track = settings.pop("trackbody", None)
        if track is not None:
            bid = track if isinstance(track, int) else mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, track)
            if bid < 0:
                raise ValueError(f"camera trackbody {track!r}: no such body in the model")
            cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            cam.trackbodyid = bid
        for key, val in settings.items():
            if key not in ("lookat", "distance", "azimuth", "elevation"):
                raise ValueError(
                    f"camera dict key {key!r}: expected lookat, distance, azimuth, elevation, trackbody"
                )
            if key == "lookat":
                cam.lookat[:] = val
            else:
                setattr(cam, key, float(val))
        return cam
    cid = (
        camera
        if isinstance(camera, (int, np.integer))
        else mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    )
    if not 0 <= cid < mjm.ncam:
        raise ValueError(f"camera {camera!r}: not a camera of the model (ncam={mjm.ncam})")
    cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
    cam.fixedcamid = int(cid)
    return cam


class GLRenderer:
    """Offscreen renderer for one model; reuse it for all frames, then `close()` (or use `with`)."""

    def __init__(self, mjm: mujoco.MjModel, width: int = 320, height: int = 240, gl: str | None = None):
        self.mjm, self.width, self.height = mjm, int(width), int(height)
        self._ctx, self.backend = make_gl_context(self.width, self.height, gl)
        vis = mjm.vis.global_
        saved = (vis.offwidth, vis.offheight)
        # MjrContext sizes its offscreen buffer from the model; enlarge it just for the creation
        vis.offwidth, vis.offheight = max(saved[0], self.width), max(saved[1], self.height)
        try:
            self._con = mujoco.MjrContext(mjm, mujoco.mjtFontScale.mjFONTSCALE_150)
        finally:
            vis.offwidth, vis.offheight = saved
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._scene = mujoco.MjvScene(mjm, maxgeom=10000)
        self._opt = mujoco.MjvOption()
        self._pert = mujoco.MjvPerturb()
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)

    def render(
        self,
        mjd: mujoco.MjData,
        camera: mujoco.MjvCamera,
        decorate: Callable[[mujoco.MjvScene], None] | None = None,
    ) -> np.ndarray:
        """RGB image (H, W, 3) uint8 of `mjd` (its kinematics must be current).

        `decorate(scene)` may append extra visual geoms (markers) after the model's own."""
        self._ctx.make_current()
        mujoco.mjv_updateScene(
            self.mjm, mjd, self._opt, self._pert, camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )
        if decorate is not None:
            decorate(self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._con)
        rgb = np.empty((self.height, self.width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(rgb, None, self._rect, self._con)
        return np.flipud(rgb).copy()

    def close(self) -> None:
        if self._con is not None:
            self._ctx.make_current()
            self._con.free()
            self._con = None
        if self._ctx is not None:
            self._ctx.free()
            self._ctx = None

    def __enter__(self) -> GLRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
