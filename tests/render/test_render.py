"""Headless renders of a box on a plane: GL (EGL/OSMesa) when available, and the Warp renderer."""

import mujoco
import numpy as np
import pytest

from helom.render import RenderBackendError, render_rollout, save_png, save_video, tile_frames
from helom.render.gl import GLRenderer

XML = """<mujoco><worldbody>
<light pos="0 0 3" dir="0 0 -1" directional="true"/>
<camera name="cam" pos="0 -2 1" xyaxes="1 0 0 0 0.45 0.9"/>
<geom type="plane" size="2 2 .1" rgba=".3 .5 .3 1"/>
<body name="box" pos="0 0 .15"><freejoint/><geom type="box" size=".15 .15 .15" rgba=".9 .2 .1 1"/></body>
</worldbody></mujoco>"""


def _traj():
    m = mujoco.MjModel.from_xml_string(XML)
    q = np.tile(m.qpos0, (3, 1))
    q[:, 0] = [-0.4, 0.0, 0.4]
    return m, q


def _check(frames):
    assert frames.shape == (3, 60, 80, 3) and frames.dtype == np.uint8
    for f in frames:
        assert f.std() > 5 and len(np.unique(f.reshape(-1, 3), axis=0)) > 3  # not blank
        assert (f[..., 0] > 150).sum() > 20  # the red box is in view
    assert np.abs(frames[0].astype(int) - frames[1]).mean() > 1  # it moved
    assert np.abs(frames[1].astype(int) - frames[2]).mean() > 1


def _gl_available() -> bool:
    try:
        GLRenderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8).close()
        return True
    except RenderBackendError:
        return False


@pytest.mark.skipif(not _gl_available(), reason="no EGL/OSMesa context on this machine")
def test_gl_backend():
    m, q = _traj()
    _check(render_rollout(m, q, camera="cam", width=80, height=60, backend="gl"))
    # the free camera (no model camera needed) also sees the box
    free = render_rollout(
        m, q, camera={"lookat": [0, 0, 0.15], "distance": 2.5}, width=80, height=60, backend="gl"
    )
    _check(free)
    # per-world sizes (as from object_batch_arrays) change what is drawn, not the caller's model
    big = m.geom_size.copy()
    big[1] = [0.25, 0.25, 0.25]
    wide = render_rollout(m, q[1:2], camera="cam", width=80, height=60, backend="gl", geom_size=big)
    assert (wide[0, ..., 0] > 150).sum() > 1.5 * (free[1, ..., 0] > 150).sum()
    assert m.geom_size[1, 0] == 0.15


def test_warp_backend_on_cpu():
    m, q = _traj()
    _check(render_rollout(m, q, camera="cam", width=80, height=60, backend="warp"))
    with pytest.raises(ValueError, match="no <camera>"):
        render_rollout(mujoco.MjModel.from_xml_string("<mujoco/>"), np.zeros((1, 0)), backend="warp")


def test_save_png_video_and_tile(tmp_path):
    from PIL import Image

    rng = np.random.default_rng(0)
    frames = rng.integers(0, 255, size=(4, 21, 30, 3), dtype=np.uint8)
    p = save_png(tmp_path / "a.png", frames[0])
    np.testing.assert_array_equal(np.asarray(Image.open(p)), frames[0])
    gif = save_video(tmp_path / "a.gif", frames, fps=10)
    assert Image.open(gif).n_frames == 4
    mp4 = save_video(tmp_path / "a.mp4", frames, fps=10)
    assert mp4.suffix == ".mp4"  # imageio-ffmpeg is a pinned dependency: no GIF fallback here
    import imageio.v2 as imageio

    reader = imageio.get_reader(mp4, format="FFMPEG")
    assert reader.count_frames() == 4 and reader.get_meta_data()["fps"] == 10.0
    assert reader.get_data(0).shape == (22, 30, 3)  # the odd height padded by one edge row for yuv420p
    reader.close()
    grid = tile_frames(frames, ncol=2, pad=2)
    assert grid.shape == (2 * 21 + 2, 2 * 30 + 2, 3)
    with pytest.raises(ValueError, match="uint8"):
        save_png(tmp_path / "b.png", frames[0].astype(float))
