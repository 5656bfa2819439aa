"""The Go1 scene of assets/go1 for this project's side of the peer benchmark: model and indices.

`load_go1()` compiles assets/go1/go1_velocity_flat.xml (mjlab's scene, exported by export_go1.py) with
its xz-compressed meshes handed to MuJoCo in memory, and names the keyframe `home` (what
helom.sim.BatchedSim resets to). `Go1Indices` resolves everything the task kernels index from that
model by name, as mjlab does: joints in mjlab's order, the actuator driving each, the IMU and contact
sensor addresses, the foot sites and geoms, and the quantities mjlab derives from the model (action
scale, default pose, soft joint limits).
"""

from __future__ import annotations

import lzma
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from benchmarks.peer.task_config import FEET, JOINTS, Go1TaskConfig

ASSETS = Path(__file__).resolve().parents[2] / "assets" / "go1"
SCENE = "go1_velocity_flat.xml"
PREFIX = "robot/"  # mjlab attaches the robot under this name prefix


def load_go1(assets: Path = ASSETS) -> mujoco.MjModel:
    """Compile the exported Go1 scene; meshes come from `meshes/*.stl.xz` (decompressed in memory)."""
    xml_path = assets / SCENE
    if not xml_path.is_file():
        raise FileNotFoundError(f"benchmarks/peer/go1_model.py: {xml_path} is missing (run export_go1.py)")
    meshes = {
        p.name[: -len(".xz")]: lzma.decompress(p.read_bytes()) for p in (assets / "meshes").glob("*.xz")
    }
    spec = mujoco.MjSpec.from_string(xml_path.read_text(), assets=meshes)
    if len(spec.keys) != 1:
        raise ValueError(f"{xml_path}: expected one keyframe (mjlab's init_state), found {len(spec.keys)}")
    spec.keys[0].name = "home"
    return spec.compile()


def _id(m: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(m, obj, name)
    if i < 0:
        raise KeyError(f"benchmarks/peer/go1_model.py: no {obj.name[6:].lower()} {name!r} in the Go1 scene")
    return i


@dataclass(frozen=True)
class Go1Indices:
    """Model indices and model-derived constants of the task (all arrays in JOINTS or FEET order)."""

    base_bodyid: int
    """The trunk (the free joint's body)."""
    base_qposadr: int
    """qpos address of the free joint (position, then w x y z quaternion)."""
    base_dofadr: int
    """qvel address of the free joint (world linear velocity, then body angular velocity)."""
    joint_qposadr: np.ndarray
    """qpos address of each joint."""
    joint_dofadr: np.ndarray
    """qvel address of each joint."""
    actuator_id: np.ndarray
    """Actuator driving each joint (mjlab orders actuators hips and thighs first, then calves)."""
    default_joint_pos: np.ndarray
    """Keyframe joint angles (mjlab's default pose)."""
    action_scale: np.ndarray
    """factor * effort limit / kp per joint (mjlab's GO1_ACTION_SCALE)."""
    soft_limits: np.ndarray
    """(12, 2) soft joint limits: the range shrunk about its middle by the soft-limit factor."""
    is_calf: np.ndarray
    """1 for calf joints, 0 for hip and thigh (the pose reward's std groups)."""
    imu_ang_vel_adr: int
    """sensordata address of the IMU gyro (3)."""
    imu_lin_vel_adr: int
    """sensordata address of the IMU velocimeter (3)."""
    foot_found_adr: np.ndarray
    """sensordata address of each foot's contact 'found' count (1)."""
    foot_force_adr: np.ndarray
    """sensordata address of each foot's net contact force (3, contact frame, as mjlab reads it)."""
    foot_siteid: np.ndarray
    """Foot site per foot (at the foot sphere's centre)."""
    foot_geomid: np.ndarray
    """Foot collision geom per foot (the startup friction randomization)."""
    foot_bodyid: np.ndarray
    """Calf body carrying each foot (for the site velocity)."""


def go1_indices(m: mujoco.MjModel, task: Go1TaskConfig) -> Go1Indices:
    """Resolve the task's indices by name (raises KeyError naming what is missing)."""
    obj = mujoco.mjtObj
    base = _id(m, obj.mjOBJ_BODY, PREFIX + "trunk")
    root = int(m.body_jntadr[base])
    joints = [_id(m, obj.mjOBJ_JOINT, PREFIX + j) for j in JOINTS]
    act = []
    for j, name in zip(joints, JOINTS, strict=True):
        driving = np.nonzero(
            (m.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT) & (m.actuator_trnid[:, 0] == j)
        )[0]
        if len(driving) != 1:
            raise KeyError(
                f"benchmarks/peer/go1_model.py: joint {name!r} has {len(driving)} actuators, expected 1"
            )
        act.append(int(driving[0]))
    act = np.array(act)
    lo, hi = m.jnt_range[joints, 0], m.jnt_range[joints, 1]
    mid, half = (lo + hi) / 2, (hi - lo) / 2 * task.soft_joint_pos_limit_factor

    def sensor_adr(name: str) -> int:
        return int(m.sensor_adr[_id(m, obj.mjOBJ_SENSOR, name)])

    contact = "feet_ground_contact_{}_foot_collision_{}"
    sites = np.array([_id(m, obj.mjOBJ_SITE, PREFIX + f) for f in FEET])
    qposadr = m.jnt_qposadr[joints]
    return Go1Indices(
        base_bodyid=base,
        base_qposadr=int(m.jnt_qposadr[root]),
        base_dofadr=int(m.jnt_dofadr[root]),
        joint_qposadr=qposadr.astype(np.int32),
        joint_dofadr=m.jnt_dofadr[joints].astype(np.int32),
        actuator_id=act.astype(np.int32),
        default_joint_pos=m.key_qpos[0, qposadr].astype(np.float32),
        action_scale=(
            task.action_scale_factor * m.actuator_forcerange[act, 1] / m.actuator_gainprm[act, 0]
        ).astype(np.float32),
        soft_limits=np.stack([mid - half, mid + half], 1).astype(np.float32),
        is_calf=np.array([j.endswith("calf_joint") for j in JOINTS], np.int32),
        imu_ang_vel_adr=sensor_adr(PREFIX + "imu_ang_vel"),
        imu_lin_vel_adr=sensor_adr(PREFIX + "imu_lin_vel"),
        foot_found_adr=np.array([sensor_adr(contact.format(f, "found")) for f in FEET], np.int32),
        foot_force_adr=np.array([sensor_adr(contact.format(f, "force")) for f in FEET], np.int32),
        foot_siteid=sites.astype(np.int32),
        foot_geomid=np.array([_id(m, obj.mjOBJ_GEOM, f"{PREFIX}{f}_foot_collision") for f in FEET], np.int32),
        foot_bodyid=m.site_bodyid[sites].astype(np.int32),
    )
