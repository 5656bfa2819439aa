"""MJCF of HEBI's Daisy hexapod, built from HEBI's public descriptions.

Sources (copied in data/hebi_daisy): Daisy.hrdf (leg mounts, chassis), daisyLeg-*.hrdf
(chain X8-9 -> X5 heavy bracket -> X8-16 -> X5 link 0.325 (twist pi) -> X8-9 -> X5 link 0.325
(twist 0) -> foot), actuator/bracket/link xacros (masses, actuator COM and inertia) and NOTES.md
(torque/speed/joint limits, stance).  `build_daisy_xml()` is the single source of
`assets/daisy/daisy.xml`; a test checks the committed file is what it generates.

Mass placement: an actuator's housing moves with its *input* side, so each housing's mass sits in
the parent body of its joint (base housings in the chassis, the shoulder housing in the hip body,
the elbow housing in the femur). Inertias are lumped per body with the parallel-axis theorem so
every body has exactly one `<inertial>` and the model keeps few geoms (faster on the GPU).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# --- HEBI facts (NOTES.md, Daisy.hrdf, actuator/link/bracket xacros) -------------------------------
LEG_MOUNTS = (  # (leg number, yaw rad, radius m); odd legs are left
    (1, math.pi / 6, 0.2375),
    (2, -math.pi / 6, 0.2375),
    (3, math.pi / 2, 0.1875),
    (4, -math.pi / 2, 0.1875),
    (5, 5 * math.pi / 6, 0.2375),
    (6, -5 * math.pi / 6, 0.2375),
)
CHASSIS_MASS = 5.00
CHASSIS_COM = (0.050, 0.0, 0.075)
X8_OUTPUT_Z = 0.045  # actuator output frame along its local z
X8_COM = (-0.0145, -0.0031, 0.0242)  # actuator.xacro, X8 housing COM in its input frame
X8_INERTIA = (0.000246, 0.000380, 0.000463, 0.0000444, 0.0000266, 0.00000422)  # xx yy zz xy xz yz
MASS = {"X8-9": 0.480, "X8-16": 0.500, "bracket": 0.215, "link": 0.402, "foot": 0.060}
LINK_EXTENSION = 0.325
BRACKET_OUT = (0.0, 0.0225, 0.055)  # y sign: -left / +right
TORQUE_LIMIT = {"X8-9": 20.0, "X8-16": 38.0}
SPEED_LIMIT = {"X8-9": 3.142, "X8-16": 1.571}
JOINTS = (("J1_base", "X8-9"), ("J2_shoulder", "X8-16"), ("J3_elbow", "X8-9"))
# HEBI's safety limits; shoulder/elbow mirrored between left and right legs.
LIMITS_LEFT = ((-math.pi / 2, math.pi / 2), (-math.pi / 2, math.pi / 4), (-math.pi, 0.0))
LIMITS_RIGHT = ((-math.pi / 2, math.pi / 2), (-math.pi / 4, math.pi / 2), (0.0, math.pi))
# Stance of HEBI's walking demo: feet 0.21 m below the mount plane, 0.55 m from the body centre.
STANCE_RADIUS = 0.55
STANCE_DEPTH = 0.21
FOOT_RADIUS = 0.025
KP, KD = 100.0, 2.0  # the paper's nominal PD gains


@dataclass(frozen=True)
class Part:
    """A rigid part lumped into a body: mass, COM and inertia (about its COM) in body coordinates."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray  # 3x3


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _x8_part(model: str, rot: np.ndarray, origin: np.ndarray) -> Part:
    """An X8 housing whose input frame is at `origin` with orientation `rot` (xacro COM/inertia)."""
    xx, yy, zz, xy, xz, yz = X8_INERTIA
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    return Part(MASS[model], origin + rot @ np.array(X8_COM), rot @ inertia @ rot.T)


def _rod_part(mass: float, start: np.ndarray, end: np.ndarray, radius: float = 0.02) -> Part:
    """A slender tube between two points (the X5 link tube)."""
    axis = end - start
    length = float(np.linalg.norm(axis))
    u = axis / length
    i_par = 0.5 * mass * radius**2
    i_perp = mass * (3 * radius**2 + length**2) / 12
    inertia = i_perp * np.eye(3) + (i_par - i_perp) * np.outer(u, u)
    return Part(mass, 0.5 * (start + end), inertia)


def _box_part(mass: float, com, half) -> Part:
    hx, hy, hz = half
    inertia = np.diag([(hy**2 + hz**2), (hx**2 + hz**2), (hx**2 + hy**2)]) * mass / 3
    return Part(mass, np.asarray(com, float), inertia)


def lump(parts: list[Part]) -> Part:
    """Combine parts into one body inertial (parallel-axis theorem)."""
    mass = sum(p.mass for p in parts)
    com = sum(p.mass * p.com for p in parts) / mass
    inertia = np.zeros((3, 3))
    for p in parts:
        r = p.com - com
        inertia += p.inertia + p.mass * (r @ r * np.eye(3) - np.outer(r, r))
    return Part(mass, com, inertia)


def _fmt(v) -> str:
    return " ".join(f"{float(x):.6g}" for x in np.ravel(v))


def _quat_wxyz(rot: np.ndarray) -> np.ndarray:
    w = math.sqrt(max(0.0, 1 + np.trace(rot))) / 2
    if w > 1e-6:
        return np.array(
            [
                w,
                (rot[2, 1] - rot[1, 2]) / (4 * w),
                (rot[0, 2] - rot[2, 0]) / (4 * w),
                (rot[1, 0] - rot[0, 1]) / (4 * w),
            ]
        )
    # 180-degree rotations about x (the only kind used here besides identity/z)
    axis = np.sqrt(np.clip((np.diag(rot) + 1) / 2, 0, 1))
    return np.array([0.0, *axis])


def _inertial(p: Part) -> str:
    i = p.inertia
    full = (i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2])
    return f'<inertial pos="{_fmt(p.com)}" mass="{p.mass:.6g}" fullinertia="{_fmt(full)}"/>'


def leg_is_left(leg: int) -> bool:
    return leg % 2 == 1


def _leg_xml(leg: int, yaw: float, radius: float) -> tuple[str, list[Part]]:
    """Bodies of one leg (child of the chassis) and the parts it adds to the chassis."""
    left = leg_is_left(leg)
    side = -1.0 if left else 1.0
    name = f"L{leg}"
    r_mount = _rz(yaw)
    mount = r_mount @ np.array([radius, 0.0, 0.0])
    chassis_parts = [_x8_part("X8-9", r_mount, mount)]  # base housing X8-9 is fixed to the chassis
    lim = LIMITS_LEFT if left else LIMITS_RIGHT

    # Hip body: frame of J1's output (z up, x radial).
    r_br = _rx(side * math.pi / 2)  # bracket output roll: -90 deg left, +90 deg right
    br_out = np.array([0.0, side * BRACKET_OUT[1], BRACKET_OUT[2]])
    hip = lump(
        [_box_part(MASS["bracket"], 0.5 * br_out, (0.03, 0.03, 0.03)), _x8_part("X8-16", r_br, br_out)]
    )
    # Femur body: frame of J2's output.
    femur_pos = br_out + r_br @ np.array([0, 0, X8_OUTPUT_Z])
    r_link = _rx(math.pi)  # X5 link with twist pi
    femur_end = np.array([LINK_EXTENSION, 0.0, 0.0])
    femur = lump([_rod_part(MASS["link"], np.zeros(3), femur_end), _x8_part("X8-9", r_link, femur_end)])
    tibia_pos = femur_end + r_link @ np.array([0, 0, X8_OUTPUT_Z])
    foot = np.array([LINK_EXTENSION, 0.0, 0.04])  # X5 link twist 0: (ext, 0, 0.04)
    tibia = lump([_rod_part(MASS["link"], np.zeros(3), foot), Part(MASS["foot"], foot, np.eye(3) * 1e-6)])

    def joint(idx: int) -> str:
        jname, act = JOINTS[idx]
        lo, hi = lim[idx]
        return f'<joint name="{name}_{jname}" class="{act}" range="{lo:.6g} {hi:.6g}"/>'

    xml = f"""
      <body name="{name}_hip" pos="{_fmt(mount + [0, 0, X8_OUTPUT_Z])}" quat="{_fmt(_quat_wxyz(r_mount))}">
        {_inertial(hip)}
        {joint(0)}
        <geom class="visual" type="box" size="0.03 0.03 0.03" pos="{_fmt(0.5 * br_out)}"/>
        <body name="{name}_femur" pos="{_fmt(femur_pos)}" quat="{_fmt(_quat_wxyz(r_br))}">
          {_inertial(femur)}
          {joint(1)}
          <geom name="{name}_femur" class="link" fromto="0.03 0 0 {LINK_EXTENSION - 0.03:.6g} 0 0"/>
          <body name="{name}_tibia" pos="{_fmt(tibia_pos)}" quat="{_fmt(_quat_wxyz(r_link))}">
            {_inertial(tibia)}
            {joint(2)}
            <geom name="{name}_tibia" class="link" fromto="0.03 0 0.01 {foot[0] - 0.03:.6g} 0 {foot[2]:.6g}"/>
            <geom name="{name}_foot" class="foot" pos="{_fmt(foot)}"/>
            <site name="{name}_foot" pos="{_fmt(foot)}" size="{FOOT_RADIUS + 0.005:.6g}"/>
          </body>
        </body>
      </body>"""
    return xml, chassis_parts


def build_daisy_xml(
    home_ctrl: np.ndarray | None = None, home_qpos: np.ndarray | None = None, base_height: float | None = None
) -> str:
    """Return the Daisy MJCF text.

    `home_ctrl` (18) are the stance joint targets; `home_qpos` (18) and `base_height` the state the
    robot settles to under PD at those targets (the joints sag a little under gravity with kp=100),
    so that a reset to `home` starts at rest.
    """
    legs, chassis_parts = [], [_box_part(CHASSIS_MASS, CHASSIS_COM, (0.20, 0.13, 0.035))]
    for leg, yaw, radius in LEG_MOUNTS:
        xml, parts = _leg_xml(leg, yaw, radius)
        legs.append(xml)
        chassis_parts += parts
    chassis = lump(chassis_parts)
    joint_names = [f"L{leg}_{j}" for leg, _, _ in LEG_MOUNTS for j, _ in JOINTS]
    joint_types = [act for _ in LEG_MOUNTS for _, act in JOINTS]
    actuators = "\n    ".join(
        f'<position name="{j}" joint="{j}" class="{a}"/>'
        for j, a in zip(joint_names, joint_types, strict=True)
    )
    sensors = "\n    ".join(
        f'<touch name="L{leg}_foot_touch" site="L{leg}_foot"/>' for leg, _, _ in LEG_MOUNTS
    )
    speed = _fmt([SPEED_LIMIT[a] for a in joint_types])
    torque = _fmt([TORQUE_LIMIT[a] for a in joint_types])
    key = ""
    if home_ctrl is not None:
        q = home_ctrl if home_qpos is None else home_qpos
        h = base_height if base_height is not None else STANCE_DEPTH + FOOT_RADIUS
        key = f"""
  <keyframe>
    <key name="home" qpos="0 0 {h:.6g} 1 0 0 0 {_fmt(q)}" ctrl="{_fmt(home_ctrl)}"/>
  </keyframe>"""
    return f"""<!-- HEBI Daisy hexapod. GENERATED by `python scripts/build_daisy.py` from helom/model/daisy.py: edit there. -->
<mujoco model="daisy">
  <compiler angle="radian" autolimits="true"/>
  <!-- impratio 10: stiffer friction, so the splayed stance does not creep on soft contacts -->
  <option timestep="0.005" integrator="implicitfast" cone="pyramidal" impratio="10" iterations="10" ls_iterations="20"/>
  <custom>
    <!-- X-series peak torque (Nm) and max speed (rad/s) per joint, in actuator order -->
    <numeric name="joint_torque_limit" data="{torque}"/>
    <numeric name="joint_speed_limit" data="{speed}"/>
    <numeric name="kp_nominal" data="{KP:g}"/>
    <numeric name="kd_nominal" data="{KD:g}"/>
  </custom>
  <default>
    <!-- robot geoms: contype 2 / conaffinity 1 -> no robot-robot contacts (see README: model) -->
    <geom contype="2" conaffinity="1" condim="3" friction="0.8 0.005 0.0001" rgba="0.75 0.1 0.1 1"/>
    <joint type="hinge" axis="0 0 1" armature="0.01" damping="0.1" frictionloss="0"/>
    <position kp="{KP:g}" kv="{KD:g}" forcelimited="true" ctrllimited="true" inheritrange="1"/>
    <default class="X8-9">
      <joint actuatorfrcrange="-{TORQUE_LIMIT["X8-9"]:g} {TORQUE_LIMIT["X8-9"]:g}"/>
      <position forcerange="-{TORQUE_LIMIT["X8-9"]:g} {TORQUE_LIMIT["X8-9"]:g}"/>
    </default>
    <default class="X8-16">
      <joint actuatorfrcrange="-{TORQUE_LIMIT["X8-16"]:g} {TORQUE_LIMIT["X8-16"]:g}"/>
      <position forcerange="-{TORQUE_LIMIT["X8-16"]:g} {TORQUE_LIMIT["X8-16"]:g}"/>
    </default>
    <default class="link">
      <geom type="capsule" size="0.02" mass="0" rgba="0.2 0.2 0.2 1"/>
    </default>
    <default class="foot">
      <geom type="sphere" size="{FOOT_RADIUS:g}" mass="0" friction="1.0 0.005 0.0001" rgba="0.1 0.1 0.1 1"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" mass="0" group="1" rgba="0.6 0.1 0.1 1"/>
    </default>
    <site group="3" rgba="0 1 0 0.3"/>
  </default>
  <worldbody>
    <body name="base" pos="0 0 {STANCE_DEPTH + FOOT_RADIUS + 0.02:.6g}">
      <freejoint name="root"/>
      {_inertial(chassis)}
      <geom name="chassis" type="box" size="0.20 0.13 0.035" pos="0 0 0.075" mass="0" rgba="0.85 0.85 0.85 1"/>
      <site name="imu" pos="0 0 0.075"/>
      {"".join(legs)}
    </body>
  </worldbody>
  <actuator>
    {actuators}
  </actuator>
  <sensor>
    {sensors}
  </sensor>{key}
</mujoco>
"""


JOINT_NAMES = tuple(f"L{leg}_{j}" for leg, _, _ in LEG_MOUNTS for j, _ in JOINTS)
