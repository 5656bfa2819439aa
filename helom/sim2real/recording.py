"""Measured-log format (docs/LOG_FORMAT.md): loading, validation and writing of one recording.

A recording is one `.npz`. Validation is complete before anything is returned, so a caller that
validates every input first never writes a half-done output.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

REQUIRED = ("t", "q_cmd", "q", "meta")
OPTIONAL_TJ = ("qd", "tau", "qd_cmd", "tau_ff", "servo_on")
"""Optional (T, J) signals. `servo_on` (1 = servo powered, 0 = torque off) is an extension for logs
such as BAM's lift_and_drop, where the servo is switched off and the arm falls freely."""
META_KEYS = ("joint_names", "model", "control_dt")
WHOLE_ROBOT_BASE = {"base_qpos": 7, "base_qvel": 6}
"""Optional (T, n) floating-base state of a whole-robot log (MuJoCo free-joint conventions)."""
OPTIONAL_TK = ("q_other", "qd_other", "q_cmd_other")
"""Optional (T, K) signals of the joints in meta `other_joints` (not fitted; whole-robot replay only)."""
FLOOR_NAME = "ground"


class RecordingError(ValueError):
    """A malformed recording: the message names the file, the field and what was expected."""

    def __init__(self, path: str | Path, fld: str, problem: str):
        self.path, self.field, self.problem = str(path), fld, problem
        super().__init__(f"{path}: field '{fld}': {problem}")


@dataclass
class Recording:
    """One validated recording. Arrays are float64, (T,) or (T, J)."""

    path: Path
    t: np.ndarray
    q_cmd: np.ndarray
    q: np.ndarray
    joint_names: list[str]
    model_path: Path
    control_dt: float
    qd: np.ndarray | None = None
    tau: np.ndarray | None = None
    qd_cmd: np.ndarray | None = None
    tau_ff: np.ndarray | None = None
    servo_on: np.ndarray | None = None
    base_qpos: np.ndarray | None = None
    base_qvel: np.ndarray | None = None
    q_other: np.ndarray | None = None
    qd_other: np.ndarray | None = None
    q_cmd_other: np.ndarray | None = None
    other_joints: list[str] = field(default_factory=list)
    robot_model_path: Path | None = None
    """The MJCF named by meta.model; `model_path` is the scene built from it when meta.floor is true."""
    meta: dict = field(default_factory=dict)

    @property
    def whole_robot(self) -> bool:
        """True if the floating-base state is logged: the replay restores the whole robot."""
        return self.base_qpos is not None

    @property
    def measured_load(self) -> bool:
        """A whole-robot log with the drive torque `tau`: the replay then starts a transmission
        spring at the logged torque."""
        return self.whole_robot and self.tau is not None

    @property
    def floor(self) -> bool:
        return bool(self.meta.get("floor", False))

    @property
    def name(self) -> str:
        return self.path.stem

    @property
    def n_joints(self) -> int:
        return self.q.shape[1]

    def slice(self, i0: int, i1: int) -> Recording:
        """Samples i0..i1-1 as a new recording (same file path, for held-out tails)."""
        keys = OPTIONAL_TJ + tuple(WHOLE_ROBOT_BASE) + OPTIONAL_TK
        kw = {k: (None if getattr(self, k) is None else getattr(self, k)[i0:i1]) for k in keys}
        return Recording(
            path=self.path,
            t=self.t[i0:i1],
            q_cmd=self.q_cmd[i0:i1],
            q=self.q[i0:i1],
            joint_names=list(self.joint_names),
            model_path=self.model_path,
            control_dt=self.control_dt,
            other_joints=list(self.other_joints),
            robot_model_path=self.robot_model_path,
            meta=dict(self.meta, slice=[int(i0), int(i1)]),
            **kw,
        )


def _array(path: Path, data, key: str, shape: tuple[int, ...], what: str) -> np.ndarray:
    a = data[key]
    if a.dtype.kind not in "fiub":
        raise RecordingError(path, key, f"dtype {a.dtype} is not numeric; expected float {what}")
    a = np.asarray(a, dtype=np.float64)
    if a.shape != shape:
        raise RecordingError(path, key, f"shape {a.shape}, expected {shape} ({what})")
    bad = ~np.isfinite(a)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise RecordingError(path, key, f"non-finite value (NaN/inf) at index {idx}")
    return a


def _meta(path: Path, raw) -> dict:
    try:
        text = raw.item() if isinstance(raw, np.ndarray) else raw
        if isinstance(text, bytes):
            text = text.decode()
        meta = json.loads(str(text))
    except (ValueError, TypeError) as e:
        raise RecordingError(path, "meta", f"not a JSON string ({e})") from None
    if not isinstance(meta, dict):
        raise RecordingError(path, "meta", "JSON is not an object")
    for k in META_KEYS:
        if k not in meta:
            raise RecordingError(path, f"meta.{k}", f"missing; meta needs {', '.join(META_KEYS)}")
    names = meta["joint_names"]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
        raise RecordingError(path, "meta.joint_names", "expected a non-empty list of joint names")
    if len(set(names)) != len(names):
        raise RecordingError(path, "meta.joint_names", "joint names repeat")
    if not isinstance(meta["model"], str) or not meta["model"]:
        raise RecordingError(path, "meta.model", "expected the MJCF path relative to the .npz")
    dt = meta["control_dt"]
    if isinstance(dt, bool) or not isinstance(dt, int | float) or not np.isfinite(dt) or dt <= 0:
        raise RecordingError(path, "meta.control_dt", f"{dt!r}; expected a positive number of seconds")
    if "floor" in meta and not isinstance(meta["floor"], bool):
        raise RecordingError(path, "meta.floor", f"{meta['floor']!r}; expected true or false")
    mu = meta.get("floor_friction", 1.0)
    if isinstance(mu, bool) or not isinstance(mu, int | float) or not np.isfinite(mu) or mu <= 0:
        raise RecordingError(path, "meta.floor_friction", f"{mu!r}; expected a positive number")
    other = meta.get("other_joints", [])
    if not isinstance(other, list) or not all(isinstance(n, str) and n for n in other):
        raise RecordingError(path, "meta.other_joints", "expected a list of joint names")
    if len(set(other)) != len(other) or set(other) & set(names):
        raise RecordingError(path, "meta.other_joints", "joint names repeat (or are also in joint_names)")
    return meta


def floor_scene(path: Path, model_path: Path, friction: float) -> Path:
    """The nominal MJCF plus a ground plane (as helom.model.scene.build_scene adds it: same name,
    collision bits and friction layout), written once to a cache folder keyed by the model's content.
    Nominal and updated models of a floor recording are then built from this scene."""
    import hashlib
    import tempfile

    from helom.model.scene import GROUND_CONAFFINITY, GROUND_CONTYPE

    key = hashlib.sha1(model_path.read_bytes() + str(model_path).encode() + repr(float(friction)).encode())
    folder = Path(tempfile.gettempdir()) / "helom_sim2real_scenes" / key.hexdigest()[:16]
    out = folder / f"{model_path.stem}_floor.xml"
    if out.is_file():
        return out
    try:
        spec = mujoco.MjSpec.from_file(str(model_path))
        for attr in ("meshdir", "texturedir"):  # the scene lives elsewhere: keep asset folders
            val = getattr(spec, attr, "") or ""
            setattr(spec, attr, str((model_path.parent / val).resolve()))
        floor = spec.worldbody.add_geom(name=FLOOR_NAME, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])
        floor.contype, floor.conaffinity = GROUND_CONTYPE, GROUND_CONAFFINITY
        floor.friction = [float(friction), 0.005, 0.0001]
        spec.compile()
        xml = spec.to_xml()
    except Exception as e:
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise RecordingError(path, "meta.floor", f"cannot add a floor to {model_path}: {msg}") from None
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(xml)
    tmp.replace(out)
    return out


def free_joint(model: mujoco.MjModel) -> int:
    """Id of the model's floating-base (free) joint, -1 if none."""
    for j in range(model.njnt):
        if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE):
            return j
    return -1


def load_model(path: Path, model_path: Path) -> mujoco.MjModel:
    """Load a recording's nominal model, as a RecordingError naming `meta.model` if it fails."""
    if not model_path.is_file():
        raise RecordingError(path, "meta.model", f"model file {model_path} does not exist")
    try:
        return mujoco.MjModel.from_xml_path(str(model_path))
    except Exception as e:  # MuJoCo raises ValueError with the parser message
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise RecordingError(path, "meta.model", f"MuJoCo cannot load {model_path}: {msg}") from None


def check_joints(path: Path, model: mujoco.MjModel, names: list[str]) -> None:
    """Each joint must be a 1-DoF joint of the model driven by a position actuator (the servo)."""
    for n in names:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)
        if jid < 0:
            raise RecordingError(path, "meta.joint_names", f"joint '{n}' is not in the model")
        if int(model.jnt_type[jid]) not in (
            int(mujoco.mjtJoint.mjJNT_HINGE),
            int(mujoco.mjtJoint.mjJNT_SLIDE),
        ):
            raise RecordingError(path, "meta.joint_names", f"joint '{n}' is not a hinge or slide joint")
        from helom.sim2real.nominal import find_servo  # local: nominal imports this module

        if find_servo(model, jid)[0] < 0:
            raise RecordingError(path, "meta.joint_names", f"joint '{n}' has no position actuator (servo)")


def load_recording(path: str | Path) -> Recording:
    """Read and validate one recording; raises RecordingError on the first malformation."""
    path = Path(path)
    if not path.is_file():
        raise RecordingError(path, "<file>", "does not exist")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except Exception as e:
        raise RecordingError(path, "<file>", f"not a readable .npz ({type(e).__name__}: {e})") from None
    for k in REQUIRED:
        if k not in data:
            raise RecordingError(path, k, f"missing; a recording needs {', '.join(REQUIRED)}")
    meta = _meta(path, data["meta"])
    names = meta["joint_names"]
    J = len(names)
    t = np.asarray(data["t"])
    if t.ndim != 1 or t.shape[0] < 2:
        raise RecordingError(path, "t", f"shape {t.shape}, expected (T,) with T >= 2")
    T = t.shape[0]
    t = _array(path, data, "t", (T,), "seconds")
    dt = np.diff(t)
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0))
        raise RecordingError(path, "t", f"not strictly increasing at index {i + 1} ({t[i]} -> {t[i + 1]})")
    arrays = {k: _array(path, data, k, (T, J), "samples x joints, rad") for k in ("q_cmd", "q")}
    for k in OPTIONAL_TJ:
        if k in data:
            arrays[k] = _array(path, data, k, (T, J), "samples x joints")
    if "servo_on" in arrays and not np.isin(arrays["servo_on"], (0.0, 1.0)).all():
        raise RecordingError(path, "servo_on", "expected only 0 and 1")
    for k, n in WHOLE_ROBOT_BASE.items():
        if k in data:
            arrays[k] = _array(path, data, k, (T, n), "samples x free-joint coordinates")
    if ("base_qpos" in arrays) != ("base_qvel" in arrays):
        k = "base_qvel" if "base_qpos" in arrays else "base_qpos"
        raise RecordingError(path, k, "missing; base_qpos and base_qvel come together")
    if "base_qpos" in arrays and (np.linalg.norm(arrays["base_qpos"][:, 3:], axis=1) < 1e-6).any():
        i = int(np.argmax(np.linalg.norm(arrays["base_qpos"][:, 3:], axis=1) < 1e-6))
        raise RecordingError(path, "base_qpos", f"zero quaternion at sample {i}")
    other = meta.get("other_joints", [])
    for k in OPTIONAL_TK:
        if k in data:
            if not other:
                raise RecordingError(path, k, "given, but meta.other_joints names no joints")
            arrays[k] = _array(path, data, k, (T, len(other)), "samples x other_joints")
    robot_path = (path.parent / meta["model"]).resolve()
    model = load_model(path, robot_path)
    check_joints(path, model, names)
    if other:
        check_joints(path, model, other)
    if "base_qpos" in arrays and free_joint(model) < 0:
        raise RecordingError(path, "base_qpos", f"the model {robot_path} has no free joint")
    model_path = robot_path
    if meta.get("floor"):
        model_path = floor_scene(path, robot_path, float(meta.get("floor_friction", 1.0)))
    return Recording(
        path=path,
        t=t,
        joint_names=list(names),
        model_path=model_path,
        control_dt=float(meta["control_dt"]),
        other_joints=list(other),
        robot_model_path=robot_path,
        meta=meta,
        **arrays,
    )


def load_recordings(paths: list[str | Path]) -> list[Recording]:
    """Validate all recordings before any is used. They may use different nominal models (e.g. one
    bench per servo gain) but must log the same joints, since effects are fitted per joint name."""
    recs = [load_recording(p) for p in paths]
    for r in recs[1:]:
        if r.joint_names != recs[0].joint_names:
            raise RecordingError(
                r.path,
                "meta.joint_names",
                f"{r.joint_names} differs from {recs[0].path}'s {recs[0].joint_names}",
            )
    return recs


def save_recording(
    path: str | Path,
    t: np.ndarray,
    q_cmd: np.ndarray,
    q: np.ndarray,
    joint_names: list[str],
    model: str | Path,
    control_dt: float,
    extra_meta: dict | None = None,
    **optional: np.ndarray,
) -> Path:
    """Write one recording. `model` is made relative to the .npz's folder."""
    path = Path(path)
    rel = Path(model)
    if rel.is_absolute():
        rel = Path(_relpath(rel, path.parent.resolve()))
    meta = {"joint_names": list(joint_names), "model": str(rel), "control_dt": float(control_dt)}
    meta.update(extra_meta or {})
    arrays = {"t": np.asarray(t, np.float64), "q_cmd": np.asarray(q_cmd, np.float64), "q": np.asarray(q)}
    for k, v in optional.items():
        if v is not None:
            arrays[k] = np.asarray(v, np.float64)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)
    return path


def _relpath(target: Path, start: Path) -> str:
    import os

    return os.path.relpath(target, start)
