"""The deploy contract's fixed semantics (docs/DEPLOY.md), as the sidecar writes them out.

helom.deploy implements one meaning per observation term, command entry and action mapping. The
sidecar states that meaning next to the numbers (units, frame, formula), so a robot team can build
the inputs from the file alone; a sidecar that states another meaning is rejected rather than run
with the wrong one. The start state (`StartState`) is the robot's pose when the policy takes over.
No Warp, no torch: this runs on the robot's computer.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

BASE_FRAME = (
    "base: the frame of body `base_body` (the body of the free joint `base_joint`): x forward, y left, "
    "z up when standing; on the robot, the IMU frame aligned with it"
)
"""What "base" means in every `frame` field."""

TERM_INFO: dict[str, dict[str, str]] = {
    "base_ang_vel": {
        "unit": "rad/s",
        "frame": "base",
        "definition": "angular velocity of the base body relative to the world, in the base frame "
        "(MuJoCo free-joint qvel[3:6]; a gyroscope)",
    },
    "projected_gravity": {
        "unit": "1",
        "frame": "base",
        "definition": "R^T (0, 0, -1): the unit gravity direction in the base frame, R the base "
        "orientation (world from base) from the normalized (w, x, y, z) quaternion",
    },
    "joint_pos": {
        "unit": "rad",
        "frame": "joint",
        "definition": "q - default_joint_pos, per joint in joint_names order",
    },
    "joint_vel": {"unit": "rad/s", "frame": "joint", "definition": "qd, per joint in joint_names order"},
    "last_action": {
        "unit": "1",
        "frame": "joint",
        "definition": "the previous step's action after clipping, clip(a_{t-1}, -action_clip, "
        "action_clip); zeros at the start",
    },
    "command": {"unit": "see command_terms", "frame": "base", "definition": "u_cmd in command_layout order"},
}
"""Per observation term: unit and frame of the raw quantity (before `scale`) and how it is computed."""

COMMAND_INFO: dict[str, dict[str, str]] = {
    "vx": {"unit": "m/s", "frame": "base", "definition": "forward linear velocity of the base body"},
    "vy": {"unit": "m/s", "frame": "base", "definition": "leftward linear velocity of the base body"},
    "wz": {"unit": "rad/s", "frame": "base", "definition": "yaw rate: base angular velocity about base z"},
}
for _foot, _site in (("lf", 0), ("rf", 1)):
    for _axis in "xyz":
        COMMAND_INFO[f"p_{_foot}_{_axis}"] = {
            "unit": "m",
            "frame": "base",
            "definition": f"target {_axis} of site commanded_feet[{_site}] relative to the base body origin, "
            "in the base frame",
        }
"""Per known command entry (HeLoM u_cmd): unit, frame and meaning."""

ACTION_TO_TARGET = "q_target = default_joint_pos + action_scale * clip(a, -action_clip, action_clip)"
"""How the policy output a (num_actions,) becomes joint position targets (rad), joint_names order."""

HISTORY_FILL = "first_observation"
"""At the start every one of the history_length slots holds the first observation o_0."""


class SidecarError(ValueError):
    """A sidecar is missing, malformed or inconsistent; the message names the file and the field.

    (Defined here so this module can raise it; `helom.deploy.sidecar` re-exports it.)"""


START_FIXED = {
    "base_vel": [0.0] * 6,
    "joint_vel": "zeros",
    "targets": "default_joint_pos",
    "last_action": "zeros",
    "history": HISTORY_FILL,
}
"""Entries of the sidecar's "start" object with a single allowed value."""


@dataclass(frozen=True)
class StartState:
    """The robot's state when the policy takes over (training resets to it, up to yaw and joint noise)."""

    keyframe: str
    """Name of the MJCF keyframe it comes from (Daisy: "home")."""
    base_pos: tuple[float, float, float]
    """World position of the base body (m); flat ground at z = 0."""
    base_quat: tuple[float, float, float, float]
    """Base orientation (w, x, y, z), world from base."""
    joint_pos: tuple[float, ...]
    """Joint angles (rad) in joint_names order: the stance settled under PD at default_joint_pos."""

    def to_json(self) -> dict[str, Any]:
        return {
            "keyframe": self.keyframe,
            "base_pos": list(self.base_pos),
            "base_quat": list(self.base_quat),
            "joint_pos": list(self.joint_pos),
            **START_FIXED,
        }


def check_text(where: str, value: Any, want: str) -> None:
    if value != want:
        raise SidecarError(f"{where}: {value!r} is not what helom.deploy implements ({want!r})")


def check_term_info(where: str, name: str, item: Mapping[str, Any]) -> None:
    """unit / frame / definition of an observation term, where given, must be the implemented ones."""
    for key, want in TERM_INFO.get(name, {}).items():
        if key in item:
            check_text(f"{where}.{key}", item[key], want)


def command_terms(layout: Sequence[str]) -> list[dict[str, str]]:
    """The "command_terms" list for `layout` (unknown names get unit/frame "unknown")."""
    unknown = {"unit": "unknown", "frame": "unknown", "definition": "not a HeLoM command entry"}
    return [{"name": n, **COMMAND_INFO.get(n, unknown)} for n in layout]


def check_command_terms(where: str, raw: Any, layout: Sequence[str]) -> None:
    if not isinstance(raw, list) or len(raw) != len(layout):
        raise SidecarError(
            f"{where}: expected {len(layout)} entries (one per command_layout name), got {raw!r}"
        )
    for i, (item, name) in enumerate(zip(raw, layout, strict=True)):
        if not isinstance(item, Mapping) or item.get("name") != name:
            raise SidecarError(f"{where}[{i}]: expected an object with name {name!r}, got {item!r}")
        for key, want in COMMAND_INFO.get(name, {}).items():
            if key in item:
                check_text(f"{where}[{i}].{key}", item[key], want)


def parse_start(where: str, raw: Any, nj: int) -> StartState:
    """The sidecar's "start" object -> StartState (errors name `where`.<field>)."""
    if not isinstance(raw, Mapping):
        raise SidecarError(f"{where}: expected an object, got {raw!r}")

    def floats(key: str, n: int) -> tuple[float, ...]:
        v = raw.get(key)
        ok = isinstance(v, list) and len(v) == n
        ok = ok and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
        if not ok:
            raise SidecarError(f"{where}.{key}: expected a list of {n} numbers, got {v!r}")
        return tuple(float(x) for x in v)

    keyframe = raw.get("keyframe")
    if not isinstance(keyframe, str) or not keyframe:
        raise SidecarError(f"{where}.keyframe: expected a non-empty string, got {keyframe!r}")
    for key, want in START_FIXED.items():
        if key in raw and raw[key] != want:
            raise SidecarError(f"{where}.{key}: {raw[key]!r} is not what helom.deploy implements ({want!r})")
    quat = floats("base_quat", 4)
    if abs(sum(x * x for x in quat) - 1.0) > 1e-4:
        raise SidecarError(f"{where}.base_quat: not a unit quaternion: {list(quat)}")
    return StartState(keyframe, floats("base_pos", 3), quat, floats("joint_pos", nj))
