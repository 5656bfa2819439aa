"""Headless renders of rollouts: plain MuJoCo through EGL/OSMesa, or mujoco_warp's Warp renderer.

See README.md in this folder for which back end is used where and how to install it.
"""

from helom.render.gl import GLRenderer, RenderBackendError, make_camera
from helom.render.media import have_mp4, save_png, save_video, tile_frames
from helom.render.rollout import BACKENDS, render_rollout

__all__ = [
    "BACKENDS",
    "GLRenderer",
    "RenderBackendError",
    "have_mp4",
    "make_camera",
    "render_rollout",
    "save_png",
    "save_video",
    "tile_frames",
]
