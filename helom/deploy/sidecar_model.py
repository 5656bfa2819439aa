"""A `Sidecar` from the training scene's MjModel (what `ControllerEnv.export_info` writes).

Kept apart from the schema (`helom.deploy.sidecar`, which re-exports these names). No Warp.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np

from helom.deploy.contract import StartState
from helom.deploy.sidecar import COMMAND_LAYOUT, DEFAULT_OBS_SCALE, OBS_TERMS, ObsTerm, Sidecar, SidecarError


def _name2id(mjm: mujoco.MjModel, objtype: mujoco.mjtObj, name: str, what: str) -> int:
    i = mujoco.mj_name2id(mjm, objtype, name)
    if i < 0:
        raise SidecarError(f"model: no {what} named {name!r}")
    return i


def joint_actuators(mjm: mujoco.MjModel, joint_names: Sequence[str]) -> np.ndarray:
    """Actuator id driving each named joint (exactly one joint-transmission actuator per joint)."""
    ids = []
    for name in joint_names:
        jid = _name2id(mjm, mujoco.mjtObj.mjOBJ_JOINT, name, "joint")
        act = [
            a
            for a in range(mjm.nu)
            if int(mjm.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)
            and mjm.actuator_trnid[a, 0] == jid
        ]
        if len(act) != 1:
            raise SidecarError(f"model: joint {name!r} needs exactly one actuator, found {len(act)}")
        ids.append(act[0])
    return np.asarray(ids, dtype=np.int64)


def _one_or_many(values: np.ndarray) -> float | tuple[float, ...]:
    values = np.asarray(values, dtype=np.float64)
    if np.allclose(values, values[0], rtol=0, atol=1e-12):
        return float(values[0])
    return tuple(float(v) for v in values)


def _scales(
    obs_scale: Mapping[str, Any] | Sequence[float] | np.ndarray | None,
    sizes: list[tuple[str, int]],
) -> list[ObsTerm]:
    n = sum(s for _, s in sizes)
    if obs_scale is None:
        obs_scale = DEFAULT_OBS_SCALE
    if isinstance(obs_scale, Mapping):
        unknown = set(obs_scale) - {name for name, _ in sizes}
        if unknown:
            raise SidecarError(f"obs_scale: unknown terms {sorted(unknown)}; known: {list(OBS_TERMS)}")
        out = []
        for name, size in sizes:
            s = obs_scale.get(name, 1.0)
            if np.ndim(s) == 0:
                out.append(ObsTerm(name, size, float(s)))
            elif np.shape(s) == (size,):
                out.append(ObsTerm(name, size, _one_or_many(s)))
            else:
                raise SidecarError(f"obs_scale[{name!r}]: expected a number or {size} numbers, got {s!r}")
        return out
    vec = np.asarray(obs_scale, dtype=np.float64)
    if vec.shape != (n,):
        raise SidecarError(f"obs_scale: expected a mapping term -> scale or ({n},) numbers, got {vec.shape}")
    out, start = [], 0
    for name, size in sizes:
        out.append(ObsTerm(name, size, _one_or_many(vec[start : start + size])))
        start += size
    return out


def home_foot_positions(
    mjm: mujoco.MjModel,
    base_joint: str,
    joint_names: Sequence[str],
    default_joint_pos: Sequence[float],
    foot_sites: Sequence[str],
    keyframe: str = "home",
) -> np.ndarray:
    """(nfoot, 3) feet in the base frame with the keyframe's base and the joints at q_default (the
    targets, not the sagged keyframe angles), as the training env computes its default command."""
    d = mujoco.MjData(mjm)
    kid = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_KEY, keyframe)
    if kid >= 0:
        mujoco.mj_resetDataKeyframe(mjm, d, kid)
    jids = [_name2id(mjm, mujoco.mjtObj.mjOBJ_JOINT, j, "joint") for j in joint_names]
    d.qpos[mjm.jnt_qposadr[jids]] = default_joint_pos
    mujoco.mj_kinematics(mjm, d)
    body = mjm.jnt_bodyid[_name2id(mjm, mujoco.mjtObj.mjOBJ_JOINT, base_joint, "joint")]
    r = d.xmat[body].reshape(3, 3)
    sites = [_name2id(mjm, mujoco.mjtObj.mjOBJ_SITE, s, "site") for s in foot_sites]
    return np.array([(d.site_xpos[s] - d.xpos[body]) @ r for s in sites])


def build_sidecar_from_model(
    mjm: mujoco.MjModel,
    obs_scale: Mapping[str, Any] | Sequence[float] | np.ndarray | None,
    action_scale: float | Sequence[float],
    action_clip: float,
    *,
    control_rate_hz: float = 50.0,
    history_length: int = 11,
    history_input: str = "frames",
    joint_names: Sequence[str] | None = None,
    base_joint: str | None = None,
    foot_sites: Sequence[str] | None = None,
    command_layout: Sequence[str] = COMMAND_LAYOUT,
    command_default: Sequence[float] | None = None,
    obs_clip: float = 0.0,
    keyframe: str = "home",
    policy_info: Mapping[str, Any] | None = None,
) -> Sidecar:
    """Sidecar of a Controller trained on `mjm` (the training scene), validated.

    obs_scale: term name -> scale (float or per element; missing terms 1), the env's (obs_dim,) scale
    vector in `OBS_TERMS` order, or None for `DEFAULT_OBS_SCALE`.
    joint_names: default = the joints of the joint-transmission actuators, in actuator order.
    base_joint: default = the model's first free joint. foot_sites: default = sites whose name ends in
    "foot", in model order (Daisy: L1_foot..L6_foot; L1/L2 are the commanded front feet).
    default_joint_pos: the keyframe's ctrl of each joint's actuator (Daisy's `home` ctrl).
    kp / kd: from the actuators (gainprm[0], -biasprm[2]). physics_dt: mjm.opt.timestep, and
    physics_substeps = 1 / (control_rate_hz * physics_dt), which must be an integer.
    command_default: default = zeros, except p_lf_* / p_rf_* entries which get the home positions of
    foot_sites[0] / foot_sites[1] in the base frame (see `home_foot_positions`).
    """
    if joint_names is None:
        jids = [
            int(mjm.actuator_trnid[a, 0])
            for a in range(mjm.nu)
            if int(mjm.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)
        ]
        joint_names = [mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_JOINT, j) for j in jids]
    joint_names = list(joint_names)
    acts = joint_actuators(mjm, joint_names)
    if base_joint is None:
        free = [j for j in range(mjm.njnt) if int(mjm.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE)]
        if not free:
            raise SidecarError("model: no free joint for the base")
        base_joint = mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_JOINT, free[0])
    if foot_sites is None:
        foot_sites = [
            mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_SITE, s)
            for s in range(mjm.nsite)
            if (mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_SITE, s) or "").endswith("foot")
        ]
    foot_sites = list(foot_sites)
    kid = _name2id(mjm, mujoco.mjtObj.mjOBJ_KEY, keyframe, "keyframe")
    q_default = mjm.key_ctrl[kid][acts].astype(np.float64)

    nj, ncmd = len(joint_names), len(command_layout)
    sizes = [("base_ang_vel", 3), ("projected_gravity", 3), ("joint_pos", nj), ("joint_vel", nj)]
    sizes += [("last_action", nj), ("command", ncmd)]
    terms = _scales(obs_scale, sizes)

    dt = float(mjm.opt.timestep)
    substeps_f = 1.0 / (control_rate_hz * dt)
    substeps = round(substeps_f)
    if substeps < 1 or abs(substeps_f - substeps) > 1e-6:
        raise SidecarError(
            f"control_rate_hz: {control_rate_hz} Hz is not an integer number of model timesteps ({dt} s)"
        )

    base_id = _name2id(mjm, mujoco.mjtObj.mjOBJ_JOINT, base_joint, "joint")
    foot_cmd = any(n.startswith(("p_lf_", "p_rf_")) for n in command_layout)
    if command_default is None:
        cmd = np.zeros(ncmd)
        named = {n: i for i, n in enumerate(command_layout)}
        if foot_cmd:
            if len(foot_sites) < 2:
                raise SidecarError("foot_sites: need the two commanded front feet for command_default")
            feet = home_foot_positions(mjm, base_joint, joint_names, q_default, foot_sites[:2], keyframe)
            for f, prefix in enumerate(("p_lf_", "p_rf_")):
                for k, axis in enumerate("xyz"):
                    if prefix + axis in named:
                        cmd[named[prefix + axis]] = feet[f, k]
        command_default = cmd
    cmd_default = np.asarray(command_default, dtype=np.float64)
    if cmd_default.shape != (ncmd,):
        raise SidecarError(f"command_default: expected {ncmd} numbers, got shape {cmd_default.shape}")

    scale = action_scale if np.ndim(action_scale) == 0 else _one_or_many(np.asarray(action_scale))
    sc = Sidecar(
        observation=tuple(terms),
        joint_names=tuple(joint_names),
        default_joint_pos=tuple(float(x) for x in q_default),
        action_scale=float(scale) if np.ndim(scale) == 0 else scale,
        action_clip=float(action_clip),
        control_rate_hz=float(control_rate_hz),
        physics_substeps=int(substeps),
        physics_dt=dt,
        kp=_one_or_many(mjm.actuator_gainprm[acts, 0]),
        kd=_one_or_many(-mjm.actuator_biasprm[acts, 2]),
        history_length=int(history_length),
        history_input=history_input,
        command_layout=tuple(command_layout),
        command_default=tuple(float(x) for x in cmd_default),
        base_joint=str(base_joint),
        foot_sites=tuple(foot_sites),
        obs_clip=float(obs_clip),
        base_body=mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_BODY, int(mjm.jnt_bodyid[base_id])),
        commanded_feet=tuple(foot_sites[:2]) if foot_cmd else (),
        start=_start_state(mjm, kid, keyframe, base_id, joint_names),
        policy=dict(policy_info or {}),
    )
    sc.validate("build_sidecar_from_model")
    return sc


def _start_state(
    mjm: mujoco.MjModel, kid: int, keyframe: str, base_id: int, joint_names: Sequence[str]
) -> StartState:
    """The keyframe's base pose and joint angles (training's reset state without its noise)."""
    q = mjm.key_qpos[kid]
    a = int(mjm.jnt_qposadr[base_id])
    jadr = [int(mjm.jnt_qposadr[_name2id(mjm, mujoco.mjtObj.mjOBJ_JOINT, j, "joint")]) for j in joint_names]
    quat = q[a + 3 : a + 7] / np.linalg.norm(q[a + 3 : a + 7])
    return StartState(
        keyframe,
        tuple(float(x) for x in q[a : a + 3]),
        tuple(float(x) for x in quat),
        tuple(float(q[i]) for i in jadr),
    )
