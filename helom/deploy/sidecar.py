"""JSON sidecar of an exported HeLoM policy: everything a robot needs to feed it and apply its output.

File layout (the same envelope `helom.rl.export.write_sidecar` writes, so one file serves both):

    {"format": "helom.policy/1",
     "policy": {...},   # what the exporter says about the network (obs_dim, history, ...), free form
     "env":    {...}}   # the `Sidecar` fields below, validated by `read_sidecar`

`Sidecar.env_info()` is the "env" object; pass it as `env_info` to `helom.rl.export.export_policy`
(it also carries "obs_layout" as [[name, size], ...] pairs, which the exporter checks against the
network's input size). The observation is the concatenation of `observation` terms in order, each
multiplied by its scale (then clipped to +-obs_clip when obs_clip > 0):

    base_ang_vel       (3)   base angular velocity in the base frame (free-joint qvel[3:6]), rad/s
    projected_gravity  (3)   unit gravity direction in the base frame (from the normalized qpos quat)
    joint_pos          (nj)  q - default_joint_pos, joints in `joint_names` order, rad
    joint_vel          (nj)  qd, rad/s
    last_action        (nj)  previous policy action after clipping to +-action_clip (zero at reset)
    command            (ncmd) u_cmd in `command_layout` order

The action a (nj) maps to joint position targets q* = default_joint_pos + action_scale * clip(a).
docs/DEPLOY.md is the contract in full: every field, its unit, frame and formula, the start state
and the history. The file states those meanings too (each term's unit / frame / definition,
"command_terms", "action_to_target", "start"; `helom.deploy.contract`), and reading a file that
states another meaning fails. Files written before those fields existed still read (they are
optional; commanded_feet then defaults to the first two foot_sites).
Nothing here imports Warp: this module runs on the robot's computer.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from helom.deploy.contract import (
    ACTION_TO_TARGET,
    BASE_FRAME,
    TERM_INFO,
    SidecarError,
    StartState,
    check_command_terms,
    check_term_info,
    check_text,
    command_terms,
    parse_start,
)

SIDECAR_FORMAT = "helom.policy/1"
"""Envelope format tag; equal to `helom.rl.export.SIDECAR_FORMAT` (a test checks it)."""

OBS_TERMS = ("base_ang_vel", "projected_gravity", "joint_pos", "joint_vel", "last_action", "command")
"""Observation terms the deployment builder knows, in the order of `kernels.observations.controller_obs`."""

COMMAND_LAYOUT = ("vx", "vy", "wz", "p_lf_x", "p_lf_y", "p_lf_z", "p_rf_x", "p_rf_y", "p_rf_z")
"""HeLoM u_cmd (= `kernels.commands.COMMAND_LAYOUT`, not imported: that module needs Warp)."""

DEFAULT_OBS_SCALE = {"base_ang_vel": 0.25, "joint_vel": 0.05}
"""Training defaults (legged_gym conventions); terms not listed have scale 1."""

HISTORY_INPUTS = ("frames", "flat")


@dataclass(frozen=True)
class ObsTerm:
    """One block of the observation vector."""

    name: str
    """One of `OBS_TERMS`."""
    size: int
    """Number of elements of the block."""
    scale: float | tuple[float, ...]
    """Multiplier of the raw quantity: one float for the block, or `size` floats."""


@dataclass(frozen=True)
class Sidecar:
    """Deployment facts of one exported Controller policy (the sidecar's "env" object)."""

    observation: tuple[ObsTerm, ...]
    """Ordered observation layout; the policy input is the concatenation of these blocks."""
    joint_names: tuple[str, ...]
    """Model joint names, in the order of the joint blocks of the observation and of the action."""
    default_joint_pos: tuple[float, ...]
    """q_default per joint (rad): joint_pos is q - q_default, targets are q_default + scale * a."""
    action_scale: float | tuple[float, ...]
    """rad per unit action, one float or one per joint."""
    action_clip: float
    """The action is clipped to [-action_clip, action_clip] before scaling (and before it is fed back)."""
    control_rate_hz: float
    """Policy rate (Hz): one observation, one action, one new set of targets per 1 / control_rate_hz s."""
    physics_substeps: int
    """Simulator steps per control step (targets held constant during them)."""
    physics_dt: float
    """Simulator timestep used in training (s); control_rate_hz * physics_substeps * physics_dt == 1."""
    kp: float | tuple[float, ...]
    """Nominal joint PD stiffness (N m / rad) of the position actuators, one float or one per joint."""
    kd: float | tuple[float, ...]
    """Nominal joint PD damping (N m s / rad), one float or one per joint."""
    history_length: int
    """H: observations o_{t-H+1..t} fed to the estimator, oldest first, newest = current o_t; at reset
    every slot holds the first observation."""
    command_layout: tuple[str, ...]
    """Names of the command entries in order (HeLoM: `COMMAND_LAYOUT`; velocities and front-foot
    targets in the base frame)."""
    command_default: tuple[float, ...]
    """Neutral command: zero velocities, front feet (p_lf, p_rf) at their home positions in the base frame."""
    base_joint: str
    """Name of the base free joint (qpos: position, (w, x, y, z) quaternion; qvel: world linear, body
    angular velocity)."""
    foot_sites: tuple[str, ...]
    """Foot site names (the first two are the commanded left-front and right-front feet)."""
    history_input: str = "frames"
    """How the policy takes the history: "frames" (1, H, D) like `helom.rl.export`, or "flat" (1, H * D)."""
    obs_clip: float = 0.0
    """Clip every scaled observation element to [-obs_clip, obs_clip]; 0 disables clipping."""
    base_body: str = ""
    """Body of `base_joint`, whose frame is "the base frame" of every base-frame quantity ("" when
    the file did not say)."""
    commanded_feet: tuple[str, ...] = ()
    """Sites whose targets the command sets: (p_lf site, p_rf site); () when the layout has none."""
    start: StartState | None = None
    """The state the policy starts from (None when the file did not say)."""
    policy: Mapping[str, Any] = field(default_factory=dict, compare=False)
    """The sidecar's "policy" object as read (network facts from the exporter); not part of "env"."""

    @property
    def obs_dim(self) -> int:
        """Length D of one observation."""
        return sum(t.size for t in self.observation)

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @property
    def control_dt(self) -> float:
        """Control period (s)."""
        return 1.0 / self.control_rate_hz

    def obs_scale_vector(self) -> np.ndarray:
        """(obs_dim,) float32 element scales in layout order (the kernel's `obs_scale`)."""
        parts = [np.broadcast_to(np.asarray(t.scale, np.float32), (t.size,)) for t in self.observation]
        return np.concatenate(parts).astype(np.float32)

    def per_joint(self, value: float | tuple[float, ...]) -> np.ndarray:
        """(num_joints,) float64 of a one-float-or-one-per-joint field (action_scale, kp, kd)."""
        return np.broadcast_to(np.asarray(value, np.float64), (self.num_joints,))

    def joint_targets(self, action: np.ndarray) -> np.ndarray:
        """PD targets (..., num_joints) of clipped actions (..., num_joints), ACTION_TO_TARGET:
        default_joint_pos + action_scale * a."""
        return np.asarray(self.default_joint_pos, np.float64) + self.per_joint(self.action_scale) * action

    def obs_slices(self) -> dict[str, slice]:
        """Term name -> slice of the observation vector."""
        out, start = {}, 0
        for t in self.observation:
            out[t.name] = slice(start, start + t.size)
            start += t.size
        return out

    def env_info(self) -> dict[str, Any]:
        """The sidecar's "env" object (JSON-ready)."""

        def num(v):
            return list(v) if isinstance(v, tuple) else v

        out = {
            "observation": [
                {"name": t.name, "size": t.size, "scale": num(t.scale), **TERM_INFO[t.name]}
                for t in self.observation
            ],
            "obs_layout": [[t.name, t.size] for t in self.observation],
            "joint_names": list(self.joint_names),
            "default_joint_pos": list(self.default_joint_pos),
            "action_scale": num(self.action_scale),
            "action_clip": self.action_clip,
            "control_rate_hz": self.control_rate_hz,
            "physics_substeps": self.physics_substeps,
            "physics_dt": self.physics_dt,
            "kp": num(self.kp),
            "kd": num(self.kd),
            "history_length": self.history_length,
            "history_input": self.history_input,
            "command_layout": list(self.command_layout),
            "command_default": list(self.command_default),
            "base_joint": self.base_joint,
            "foot_sites": list(self.foot_sites),
            "obs_clip": self.obs_clip,
            "command_terms": command_terms(self.command_layout),
            "action_to_target": ACTION_TO_TARGET,
            "base_frame": BASE_FRAME,
            "commanded_feet": list(self.commanded_feet),
        }
        if self.base_body:
            out["base_body"] = self.base_body
        if self.start is not None:
            out["start"] = self.start.to_json()
        return out

    @classmethod
    def from_env_info(
        cls, env: Mapping[str, Any], policy: Mapping[str, Any] | None = None, where: str = "sidecar"
    ) -> Sidecar:
        """Validate an "env" object (and the "policy" one, for consistency) into a `Sidecar`.

        `where` prefixes every error message (the file name when reading a file).
        """
        return _parse(env, dict(policy or {}), where)

    def validate(self, where: str = "sidecar") -> None:
        """Raise SidecarError when the fields are inconsistent (same checks as reading a file)."""
        _parse(self.env_info(), dict(self.policy), where)


# ---------------------------------------------------------------------------------------------
# Parsing / validation


class _Fields:
    """Typed access to a JSON object with errors naming `where`.env.<key>."""

    def __init__(self, obj: Mapping[str, Any], where: str) -> None:
        self.obj = obj
        self.where = where

    def err(self, key: str, msg: str) -> SidecarError:
        return SidecarError(f"{self.where}: env.{key}: {msg}")

    def get(self, key: str, default: Any = ...) -> Any:
        if key not in self.obj:
            if default is ...:
                raise self.err(key, "missing")
            return default
        return self.obj[key]

    def str_(self, key: str, default: Any = ...) -> str:
        v = self.get(key, default)
        if not isinstance(v, str) or not v:
            raise self.err(key, f"expected a non-empty string, got {v!r}")
        return v

    def int_(self, key: str, minimum: int, default: Any = ...) -> int:
        v = self.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            raise self.err(key, f"expected an integer >= {minimum}, got {v!r}")
        return v

    def float_(self, key: str, *, positive: bool = False, nonneg: bool = False, default: Any = ...) -> float:
        v = self.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.err(key, f"expected a finite number, got {v!r}")
        if positive and v <= 0:
            raise self.err(key, f"expected a number > 0, got {v!r}")
        if nonneg and v < 0:
            raise self.err(key, f"expected a number >= 0, got {v!r}")
        return float(v)

    def floats(self, key: str, length: int) -> tuple[float, ...]:
        v = self.get(key)
        if not isinstance(v, list) or len(v) != length:
            got = f"{len(v)} entries" if isinstance(v, list) else repr(v)
            raise self.err(key, f"expected a list of {length} numbers, got {got}")
        for i, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                raise self.err(f"{key}[{i}]", f"expected a finite number, got {x!r}")
        return tuple(float(x) for x in v)

    def float_or_floats(self, key: str, length: int) -> float | tuple[float, ...]:
        v = self.get(key)
        if isinstance(v, list):
            return self.floats(key, length)
        return self.float_(key)

    def strs(self, key: str) -> tuple[str, ...]:
        v = self.get(key)
        if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v):
            raise self.err(key, f"expected a non-empty list of non-empty strings, got {v!r}")
        if len(set(v)) != len(v):
            raise self.err(key, f"names must be unique, got {v!r}")
        return tuple(v)


def _parse_observation(f: _Fields, nj: int, ncmd: int) -> tuple[ObsTerm, ...]:
    raw = f.get("observation")
    if not isinstance(raw, list) or not raw:
        raise f.err("observation", f"expected a non-empty list of {{name, size, scale}}, got {raw!r}")
    expected = {"base_ang_vel": 3, "projected_gravity": 3, "joint_pos": nj, "joint_vel": nj}
    expected |= {"last_action": nj, "command": ncmd}
    terms, seen = [], set()
    for i, item in enumerate(raw):
        key = f"observation[{i}]"
        if not isinstance(item, dict):
            raise f.err(key, f"expected an object {{name, size, scale}}, got {item!r}")
        for k in ("name", "size", "scale"):
            if k not in item:
                raise f.err(f"{key}.{k}", "missing")
        name = item["name"]
        if name not in expected:
            raise f.err(f"{key}.name", f"unknown term {name!r}; known: {list(OBS_TERMS)}")
        if name in seen:
            raise f.err(f"{key}.name", f"term {name!r} appears twice")
        seen.add(name)
        size = item["size"]
        if isinstance(size, bool) or not isinstance(size, int) or size != expected[name]:
            raise f.err(f"{key}.size", f"term {name!r} has {expected[name]} elements here, got {size!r}")
        scale = _Fields({f"{key}.scale": item["scale"]}, f.where).float_or_floats(f"{key}.scale", size)
        check_term_info(f"{f.where}: env.{key}", name, item)
        terms.append(ObsTerm(name, size, scale))
    return tuple(terms)


def _parse(env: Mapping[str, Any], policy: dict[str, Any], where: str) -> Sidecar:
    if not isinstance(env, Mapping):
        raise SidecarError(f"{where}: env: expected an object, got {type(env).__name__}")
    f = _Fields(env, where)
    joint_names = f.strs("joint_names")
    nj = len(joint_names)
    command_layout = f.strs("command_layout")
    ncmd = len(command_layout)
    observation = _parse_observation(f, nj, ncmd)
    rate = f.float_("control_rate_hz", positive=True)
    substeps = f.int_("physics_substeps", 1)
    physics_dt = f.float_("physics_dt", positive=True)
    if abs(rate * substeps * physics_dt - 1.0) > 1e-6:
        raise f.err(
            "control_rate_hz",
            f"{rate} Hz does not match physics_substeps * physics_dt = {substeps} * {physics_dt} s",
        )
    history_input = f.str_("history_input", default="frames")
    if history_input not in HISTORY_INPUTS:
        raise f.err("history_input", f"expected one of {HISTORY_INPUTS}, got {history_input!r}")
    for key, want in (("action_to_target", ACTION_TO_TARGET), ("base_frame", BASE_FRAME)):
        if key in env:
            check_text(f"{where}: env.{key}", env[key], want)
    if "command_terms" in env:
        check_command_terms(f"{where}: env.command_terms", env["command_terms"], command_layout)
    foot_sites = f.strs("foot_sites")
    commanded_feet = _commanded_feet(f, command_layout, foot_sites)
    start = parse_start(f"{where}: env.start", env["start"], nj) if "start" in env else None
    sc = Sidecar(
        observation=observation,
        joint_names=joint_names,
        default_joint_pos=f.floats("default_joint_pos", nj),
        action_scale=f.float_or_floats("action_scale", nj),
        action_clip=f.float_("action_clip", positive=True),
        control_rate_hz=rate,
        physics_substeps=substeps,
        physics_dt=physics_dt,
        kp=f.float_or_floats("kp", nj),
        kd=f.float_or_floats("kd", nj),
        history_length=f.int_("history_length", 1),
        history_input=history_input,
        command_layout=command_layout,
        command_default=f.floats("command_default", ncmd),
        base_joint=f.str_("base_joint"),
        foot_sites=foot_sites,
        obs_clip=f.float_("obs_clip", nonneg=True, default=0.0),
        base_body=f.str_("base_body") if "base_body" in env else "",
        commanded_feet=commanded_feet,
        start=start,
        policy=policy,
    )
    layout = env.get("obs_layout")
    if layout is not None and layout != [[t.name, t.size] for t in observation]:
        raise f.err("obs_layout", f"{layout!r} disagrees with env.observation")
    _check_policy(sc, policy, where)
    return sc


def _commanded_feet(f: _Fields, layout: Sequence[str], foot_sites: tuple[str, ...]) -> tuple[str, ...]:
    """(p_lf site, p_rf site) when the layout commands feet, else (); absent: foot_sites[:2]."""
    wants = any(n.startswith(("p_lf_", "p_rf_")) for n in layout)
    if "commanded_feet" not in f.obj:
        return tuple(foot_sites[:2]) if wants else ()
    if not wants:
        if f.obj["commanded_feet"] != []:
            raise f.err("commanded_feet", f"command_layout {list(layout)} commands no feet: expected []")
        return ()
    feet = f.strs("commanded_feet")
    if len(feet) != 2 or not set(feet) <= set(foot_sites):
        raise f.err(
            "commanded_feet", f"expected 2 of foot_sites {list(foot_sites)} (p_lf, p_rf), got {list(feet)}"
        )
    return feet


def _check_policy(sc: Sidecar, policy: dict[str, Any], where: str) -> None:
    """The exporter's network facts must agree with the env facts."""
    checks = [("obs_dim", sc.obs_dim), ("num_actions", sc.num_joints)]
    est = policy.get("estimator")
    if isinstance(est, Mapping):
        checks.append(("estimator.history_length", sc.history_length))
        policy = {**policy, "estimator.history_length": est.get("history_length")}
    for key, want in checks:
        got = policy.get(key)
        if got is not None and got != want:
            raise SidecarError(f"{where}: policy.{key} is {got!r}, but env implies {want}")


# ---------------------------------------------------------------------------------------------
# Files


def load_sidecar_json(path: str | Path) -> Any:
    """The parsed JSON of a sidecar file, unvalidated (any stage's: a planner's too); raises
    SidecarError naming the file when it cannot be read or is not JSON."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise SidecarError(f"{path}: cannot read sidecar ({e.strerror or e})") from e
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise SidecarError(f"{path}: not valid JSON (line {e.lineno}, column {e.colno}: {e.msg})") from e


def read_sidecar(path: str | Path) -> Sidecar:
    """Read and validate a sidecar file; raises SidecarError naming the file and the field."""
    path = Path(path)
    data = load_sidecar_json(path)
    if not isinstance(data, dict):
        raise SidecarError(f"{path}: expected a JSON object at the top level, got {type(data).__name__}")
    fmt = data.get("format")
    if fmt != SIDECAR_FORMAT:
        raise SidecarError(f"{path}: format: expected {SIDECAR_FORMAT!r}, got {fmt!r}")
    if "env" not in data:
        raise SidecarError(f"{path}: env: missing")
    policy = data.get("policy", {})
    if not isinstance(policy, dict):
        raise SidecarError(f"{path}: policy: expected an object, got {type(policy).__name__}")
    return _parse(data["env"], policy, str(path))


def sidecar_json(sidecar: Sidecar, policy_info: Mapping[str, Any] | None = None) -> str:
    """Validated JSON text of the sidecar file (`policy_info` defaults to `sidecar.policy`)."""
    policy = dict(sidecar.policy if policy_info is None else policy_info)
    env = sidecar.env_info()
    _parse(env, policy, "sidecar")
    return json.dumps({"format": SIDECAR_FORMAT, "policy": policy, "env": env}, indent=2)


def write_sidecar(path: str | Path, sidecar: Sidecar, policy_info: Mapping[str, Any] | None = None) -> Path:
    """Validate, then write the sidecar file atomically (nothing is written when validation fails)."""
    text = sidecar_json(sidecar, policy_info)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".tmp-{path.name}")
    tmp.write_text(text)
    os.replace(tmp, path)
    return path


# The builders from a model live in helom.deploy.sidecar_model; imported on first use (that module
# imports this one).
_FROM_MODEL = ("build_sidecar_from_model", "home_foot_positions", "joint_actuators")


def __getattr__(name: str) -> Any:
    if name in _FROM_MODEL:
        from helom.deploy import sidecar_model

        return getattr(sidecar_model, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
