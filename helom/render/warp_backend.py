"""mujoco_warp's batched ray-traced renderer (written in Warp; no OpenGL; CPU or CUDA device).

Frames of a rollout are rendered as worlds of one batch: `chunk` qpos rows go into the worlds, one
kinematics pass places every geom, the scene BVH is refitted and all worlds render in one launch.
It needs a camera in the model (MJCF `<camera>`); a `<light>` gives shading (without one only the
headlight-style ambient term lights the scene). On the CPU device the first call compiles the
kernels (cached in ~/.cache/warp); helom/render/README.md gives the measured compile and frame times.
"""

from __future__ import annotations

import mujoco
import numpy as np


def camera_index(mjm: mujoco.MjModel, camera) -> int:
    """Model camera id for None (camera 0), a name or an id; the Warp renderer has no free camera."""
    if mjm.ncam == 0:
        raise ValueError("backend 'warp': the model has no <camera>; add one to the MJCF (and a <light>)")
    if camera is None:
        return 0
    if isinstance(camera, (int, np.integer)):
        cid = int(camera)
    elif isinstance(camera, str):
        cid = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    else:
        raise ValueError(
            f"backend 'warp': camera must be a model camera name or id, got {type(camera).__name__}"
        )
    if not 0 <= cid < mjm.ncam:
        raise ValueError(f"backend 'warp': camera {camera!r} is not a camera of the model (ncam={mjm.ncam})")
    return cid


class WarpRenderer:
    """Renders batches of configurations of one model from one model camera."""

    def __init__(
        self, mjm: mujoco.MjModel, width: int, height: int, camera=None, chunk: int = 8, device=None
    ):
        import mujoco_warp as mjw
        import warp as wp

        self.mjm, self.width, self.height, self.chunk = mjm, int(width), int(height), int(chunk)
        self.cam = camera_index(mjm, camera)
        self._wp, self._mjw = wp, mjw
        with wp.ScopedDevice(device):
            self.m = mjw.put_model(mjm)
            self.d = mjw.put_data(mjm, mujoco.MjData(mjm), nworld=self.chunk)
            self.rc = mjw.create_render_context(
                mjm,
                nworld=self.chunk,
                cam_res=(self.width, self.height),
                render_rgb=True,
                render_depth=False,
                cam_active=[self.cam],
                use_shadows=False,
            )
            self._rgb = wp.zeros((self.chunk, self.height, self.width), dtype=wp.vec3)
        self.device = self._rgb.device

    def render_qpos(self, qpos: np.ndarray) -> np.ndarray:
        """Frames (n, H, W, 3) uint8 for qpos rows (n, nq)."""
        wp, mjw = self._wp, self._mjw
        qpos = np.asarray(qpos, dtype=np.float32).reshape(-1, self.mjm.nq)
        out = np.empty((qpos.shape[0], self.height, self.width, 3), dtype=np.uint8)
        with wp.ScopedDevice(self.device):
            for s in range(0, qpos.shape[0], self.chunk):
                part = qpos[s : s + self.chunk]
                block = np.repeat(part[-1:], self.chunk, axis=0)  # pad the last chunk with its final frame
                block[: len(part)] = part
                self.d.qpos.assign(block)
                mjw.kinematics(self.m, self.d)
                mjw.camlight(self.m, self.d)
                mjw.refit_bvh(self.m, self.d, self.rc)
                mjw.render(self.m, self.d, self.rc)
                mjw.get_rgb(self.rc, 0, self._rgb)
                rgb = self._rgb.numpy()[: len(part)]
                out[s : s + len(part)] = np.clip(rgb * 255.0 + 0.5, 0, 255).astype(np.uint8)
        return out
