"""Scene = Daisy + ground plane + (optionally) one pushable object per world, composed with MjSpec.

The object body carries a box geom and a cylinder geom. mujoco_warp cannot change a geom's type
per world, but it can change `geom_size` per world, so each world picks its object type by giving
the unused geom a tiny size at the body centre, where it can never touch anything (see
`helom.sim.objects`). Collision filtering (contype/conaffinity bits):
  ground 1/2, robot 2/1, object 1/3  ->  robot-ground, object-ground, robot-object collide;
  robot-robot does not (the front-foot command constraint keeps the feet apart, and self contacts
  would cost GPU time on every step for contacts that the gait never makes).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco

from helom import DAISY_XML

GROUND_CONTYPE, GROUND_CONAFFINITY = 1, 2
OBJECT_CONTYPE, OBJECT_CONAFFINITY = 1, 3
OBJECT_PARK_POS = (3.0, 0.0)  # where the object waits when a task does not use it (m)


class ModelError(ValueError):
    """A model file is missing or malformed; the message names the file and the problem."""


@dataclass
class SceneConfig:
    robot_xml: Path = DAISY_XML
    """MJCF of the robot (must have a free-joint base body named `base` and a `home` keyframe)."""
    with_object: bool = True
    """Add the pushable object body (box + cylinder geoms, sized per world)."""
    ground_friction: float = 1.0
    """Nominal sliding friction of the ground (randomized per world by the tasks)."""
    object_size: tuple[float, float, float] = (0.2, 0.2, 0.25)
    """Nominal box half-sizes (m); the cylinder gets radius size[1], half-height size[2]."""
    object_mass: float = 10.0
    """Nominal object mass (kg)."""


def load_spec(path: Path) -> mujoco.MjSpec:
    """Parse an MJCF into an MjSpec, turning MuJoCo's errors into one that names the file."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: MJCF file not found")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        spec.compile()
    except Exception as e:  # mujoco raises ValueError with the parser's message
        raise ModelError(f"{path}: not a valid MJCF model: {e}") from e
    return spec


def build_scene(cfg: SceneConfig | None = None) -> mujoco.MjModel:
    """Compile the scene for `cfg`: robot, ground, light, camera and the optional object."""
    cfg = cfg or SceneConfig()
    spec = load_spec(cfg.robot_xml)
    if spec.body("base") is None:
        raise ModelError(f"{cfg.robot_xml}: needs a body named 'base' with a free joint")
    if not any(k.name == "home" for k in spec.keys):
        raise ModelError(f"{cfg.robot_xml}: needs a keyframe named 'home'")
    wb = spec.worldbody
    floor = wb.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])
    floor.contype, floor.conaffinity = GROUND_CONTYPE, GROUND_CONAFFINITY
    floor.friction = [cfg.ground_friction, 0.005, 0.0001]
    floor.rgba = [0.55, 0.6, 0.65, 1]
    wb.add_light(
        name="sun", pos=[0, 0, 4], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, castshadow=0
    )
    wb.add_camera(name="overview", pos=[-1.6, -2.0, 1.6], xyaxes=[0.78, -0.62, 0, 0.3, 0.38, 0.87])
    if cfg.with_object:
        sx, sy, sz = cfg.object_size
        obj = wb.add_body(name="object", pos=[OBJECT_PARK_POS[0], OBJECT_PARK_POS[1], sz])
        obj.add_freejoint(name="object_root")
        obj.explicitinertial = True
        obj.mass = cfg.object_mass
        m = cfg.object_mass
        obj.inertia = [m * (sy**2 + sz**2) / 3, m * (sx**2 + sz**2) / 3, m * (sx**2 + sy**2) / 3]
        for name, gtype, size in (
            ("object_box", mujoco.mjtGeom.mjGEOM_BOX, [sx, sy, sz]),
            ("object_cylinder", mujoco.mjtGeom.mjGEOM_CYLINDER, [sy, sz, 0]),
        ):
            g = obj.add_geom(name=name, type=gtype, size=size, mass=0)
            g.contype, g.conaffinity = OBJECT_CONTYPE, OBJECT_CONAFFINITY
            g.friction = [0.5, 0.005, 0.0001]
            g.rgba = [0.85, 0.6, 0.2, 1]
        obj.add_site(name="object_center", size=[0.01, 0.01, 0.01])
    try:
        return spec.compile()
    except Exception as e:
        raise ModelError(f"{cfg.robot_xml}: scene does not compile: {e}") from e
