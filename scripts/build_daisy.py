"""Regenerate assets/daisy/daisy.xml from helom/model/daisy.py (HEBI's Daisy descriptions).

Steps: inverse kinematics to HEBI's walking-demo stance, then 3 s of plain-MuJoCo simulation on flat
ground under the nominal PD gains, so that the `home` keyframe is the state the robot rests in.
"""

import tempfile
from pathlib import Path

import mujoco
import numpy as np

from helom import DAISY_XML
from helom.model.daisy import build_daisy_xml
from helom.model.scene import SceneConfig, build_scene
from helom.model.stance import HOME_BASE_HEIGHT, solve_home


def settle(xml: str, seconds: float = 3.0) -> tuple[np.ndarray, float]:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "daisy.xml"
        path.write_text(xml)
        m = build_scene(SceneConfig(robot_xml=path, with_object=False))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    for _ in range(int(seconds / m.opt.timestep)):
        mujoco.mj_step(m, d)
    if np.abs(d.qvel).max() > 1e-2:
        raise RuntimeError(f"robot did not come to rest: max |qvel| {np.abs(d.qvel).max():.3g}")
    return d.qpos[7:].copy(), float(d.qpos[2])


def generate() -> str:
    """The MJCF text, with the `home` keyframe at rest under PD at the stance targets."""
    ctrl = solve_home(mujoco.MjModel.from_xml_string(build_daisy_xml()))
    qpos, height = settle(build_daisy_xml(ctrl, None, HOME_BASE_HEIGHT))
    return build_daisy_xml(ctrl, qpos, height)


def main() -> None:
    DAISY_XML.parent.mkdir(parents=True, exist_ok=True)
    DAISY_XML.write_text(generate())
    print(f"wrote {DAISY_XML}")


if __name__ == "__main__":
    main()
