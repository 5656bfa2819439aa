"""Plain-MuJoCo replay of a recording: the model driven by the recorded commands from a measured state.

Every gap number of the workflow (nominal, each candidate, updated) comes from this replay, not from
the fitting simulator, so the numbers say how the written MJCF behaves.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from helom.sim2real.diffsim import rotor_from_link
from helom.sim2real.model_writer import DYNAMIC_FRICTION_PREFIX
from helom.sim2real.nominal import (
    ROTOR_SUFFIX,
    TRANSMISSION_SUFFIX,
    find_servo,
    local_quadratic,
    velocity_estimate,
    zoh_index,
)
from helom.sim2real.recording import FLOOR_NAME, Recording, free_joint


@dataclass
class _Joint:
    qadr: int
    dof: int
    pos: int
    vel: int
    mot: int
    rotor_qadr: int
    rotor_dof: int
    spring_k: float
    deadband: float


def servo_joints(m: mujoco.MjModel, names: list[str]) -> list[_Joint]:
    """Addresses, servo actuators and transmission (rotor, spring) of the named joints."""
    out = []
    for n in names:
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
        pos, vel, mot = find_servo(m, jid)
        rid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n + ROTOR_SUFFIX)
        tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, n + TRANSMISSION_SUFFIX)
        k = float(m.tendon_stiffness[tid]) if tid >= 0 else 0.0
        w = float(np.diff(m.tendon_lengthspring[tid])[0]) if tid >= 0 else 0.0
        out.append(
            _Joint(
                qadr=int(m.jnt_qposadr[jid]),
                dof=int(m.jnt_dofadr[jid]),
                pos=pos,
                vel=vel,
                mot=mot,
                rotor_qadr=int(m.jnt_qposadr[rid]) if rid >= 0 else -1,
                rotor_dof=int(m.jnt_dofadr[rid]) if rid >= 0 else -1,
                spring_k=k,
                deadband=w,
            )
        )
    return out


def _set_joint_state(d: mujoco.MjData, jt: _Joint, q: float | None, qd: float | None) -> None:
    """Joint position / velocity (None: left as is), mirrored on its rotor when it has one."""
    if q is not None:
        d.qpos[jt.qadr] = q
        if jt.rotor_qadr >= 0:
            d.qpos[jt.rotor_qadr] = q
    if qd is not None:
        d.qvel[jt.dof] = qd
        if jt.rotor_dof >= 0:
            d.qvel[jt.rotor_dof] = qd


TorqueModel = Callable[[int, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""(physics step, q, qd, q_cmd in force) -> joint torques replacing the servos (actuator network)."""


def replay(
    model: mujoco.MjModel,
    rec: Recording,
    i0: int = 0,
    i1: int | None = None,
    torque_model: TorqueModel | None = None,
) -> np.ndarray:
    """Simulated joint positions at the recording's samples i0..i1-1, starting from sample i0's
    measured state (velocity: logged qd, else a local-fit estimate)."""
    return replay_signals(model, rec, i0, i1, torque_model)["q"]


def replay_signals(
    model: mujoco.MjModel,
    rec: Recording,
    i0: int = 0,
    i1: int | None = None,
    torque_model: TorqueModel | None = None,
) -> dict[str, np.ndarray]:
    """{"q", "qd", "tau"} at samples i0..i1-1; tau is the drive torque on the link (actuator force,
    or the transmission spring's when the servo sits on a rotor), comparable to a logged torque;
    "solver_capped": the fraction of physics steps whose constraint solver stopped at the model's
    iteration limit (then a step depends on the solver's warm start, a state no log holds)."""
    i1 = len(rec.t) if i1 is None else i1
    m = model
    if rec.floor and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_NAME) < 0:
        raise ValueError(
            f"{rec.path}: a floor recording (meta.floor) replays in a model with a geom '{FLOOR_NAME}': "
            f"build it from the recording's model_path ({rec.model_path})"
        )
    dyn = dynamic_friction(model, rec.joint_names)
    if rec.servo_on is not None or torque_model is not None or dyn:
        m = copy.deepcopy(model)
    d = mujoco.MjData(m)
    h = m.opt.timestep
    joints = servo_joints(m, rec.joint_names)
    t0 = rec.t[i0]
    n_steps = int(np.ceil((rec.t[i1 - 1] - t0) / h - 1e-9)) + 1
    vel = velocity_estimate(rec.t, rec.q, rec.qd)
    gains = {a: (m.actuator_gainprm[a].copy(), m.actuator_biasprm[a].copy()) for a in range(m.nu)}
    servo_acts = [a for j in joints for a in (j.pos, j.vel) if a >= 0]
    if torque_model is not None:
        for a in servo_acts:
            m.actuator_gainprm[a, 0] = 0.0
            m.actuator_biasprm[a, 1:3] = 0.0

    def cmd_at(times: np.ndarray, arr: np.ndarray | None, j: int) -> np.ndarray:
        if arr is None:
            return np.zeros_like(times)
        return arr[zoh_index(rec.t, times), j]

    mujoco.mj_resetData(m, d)
    others = servo_joints(m, rec.other_joints) if rec.whole_robot else []
    set_measured_state(m, d, rec, i0, vel, joints, others)
    if any(jt.rotor_qadr >= 0 for jt in joints):
        # as the fitting simulator: the spring deflected by the torque the link's measured motion
        # needs (measured, where the ground and the rest of the robot also load it), on the loaded
        # side of the dead band
        acc = local_quadratic(rec.t[max(i0 - 4, 0) : i0 + 5], rec.q[max(i0 - 4, 0) : i0 + 5])[1]
        a0 = acc[min(i0, 4)]
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        dofs = [jt.dof for jt in joints]
        for j, jt in enumerate(joints):
            if jt.rotor_qadr >= 0:
                tau = (
                    rec.tau[i0, j]
                    if rec.measured_load
                    else M[jt.dof, dofs] @ a0 - (d.qfrc_passive[jt.dof] - d.qfrc_bias[jt.dof])
                )
                d.qpos[jt.rotor_qadr] = rotor_from_link(rec.q[i0, j], tau, jt.spring_k, jt.deadband)
    for j, jt in enumerate(joints):
        for a, arr in ((jt.pos, rec.q_cmd), (jt.vel, rec.qd_cmd)):
            if a >= 0 and m.actuator_history[a, 0] > 0:
                # the commands before the start (the first one, at a recording's start)
                ns = int(m.actuator_history[a, 0])
                times = -h * np.arange(ns - 1, -1, -1, dtype=np.float64) - h
                vals = cmd_at(t0 + times, arr, j) if arr is not None else np.zeros(ns)
                mujoco.mj_initCtrlHistory(m, d, a, times, vals)
    mujoco.mj_forward(m, d)
    J = len(joints)
    qs, vs, taus = np.zeros((n_steps + 1, J)), np.zeros((n_steps + 1, J)), np.zeros((n_steps + 1, J))

    def record(n: int) -> None:
        for j, jt in enumerate(joints):
            qs[n, j] = d.qpos[jt.qadr]
            vs[n, j] = d.qvel[jt.dof]
            taus[n, j] = d.qfrc_actuator[jt.dof] + d.qfrc_spring[jt.dof] + d.qfrc_applied[jt.dof]

    record(0)
    step_times = t0 + h * np.arange(n_steps)
    kidx = zoh_index(rec.t, step_times)
    servo_prev = np.ones(J)
    capped = 0
    servo_last = np.zeros(J)  # servo torque of the last physics step (load-dependent friction)
    # joints not recorded: position servos at their logged targets, else held at the start pose
    hold_cmd: dict[int, int] = {}
    if rec.whole_robot:
        fixed, hold_cmd = _hold_targets(m, d, rec, others, {jt.pos for jt in joints})
        for a, v in fixed.items():
            d.ctrl[a] = v
    for n in range(n_steps):
        k = kidx[n]
        for a, c in hold_cmd.items():
            d.ctrl[a] = rec.q_cmd_other[k, c]
        for j, jt in enumerate(joints):
            d.ctrl[jt.pos] = rec.q_cmd[k, j]
            if jt.vel >= 0:
                d.ctrl[jt.vel] = 0.0 if rec.qd_cmd is None else rec.qd_cmd[k, j]
            tff = 0.0 if rec.tau_ff is None else rec.tau_ff[k, j]
            if jt.mot >= 0:
                d.ctrl[jt.mot] = tff
            else:
                d.qfrc_applied[jt.dof] = tff
            if rec.servo_on is not None and torque_model is None and rec.servo_on[k, j] != servo_prev[j]:
                on = rec.servo_on[k, j]
                for a in (jt.pos, jt.vel):
                    if a >= 0:
                        m.actuator_gainprm[a] = gains[a][0] * on
                        m.actuator_biasprm[a] = gains[a][1] * on
                servo_prev[j] = on
        if torque_model is not None:
            qj = np.array([d.qpos[jt.qadr] for jt in joints])
            vj = np.array([d.qvel[jt.dof] for jt in joints])
            tau = torque_model(n, qj, vj, rec.q_cmd[k])
            if rec.servo_on is not None:
                tau = tau * rec.servo_on[k]
            for j, jt in enumerate(joints):
                tff = 0.0 if rec.tau_ff is None else rec.tau_ff[k, j]
                d.qfrc_applied[jt.dof] = tau[j] + tff
        if dyn and n == 0:  # the first step's own servo torque (the fitting simulator uses the same)
            mujoco.mj_fwdActuation(m, d)
            for _, _, _, acts, j in dyn:
                servo_last[j] = float(sum(d.actuator_force[a] for a in acts))
        for dof, base, (f_st, v_st, k_load), _, j in dyn:
            m.dof_frictionloss[dof] = (
                base + f_st * np.exp(-((d.qvel[dof] / v_st) ** 2)) + k_load * abs(servo_last[j])
            )
        mujoco.mj_step(m, d)
        capped += int(d.solver_niter[0] >= m.opt.iterations)
        for _, _, _, acts, j in dyn:
            servo_last[j] = float(sum(d.actuator_force[a] for a in acts))
        record(n + 1)
    grid = h * np.arange(n_steps + 1)
    rel = rec.t[i0:i1] - t0
    at = lambda x: np.stack([np.interp(rel, grid, x[:, j]) for j in range(J)], axis=1)  # noqa: E731
    return {"q": at(qs), "qd": at(vs), "tau": at(taus), "solver_capped": capped / max(n_steps, 1)}


def dynamic_friction(m: mujoco.MjModel, names: list[str]) -> list[tuple]:
    """[(dof, written frictionloss, (static, velocity, coefficient), servo actuators, column)] of the
    joints whose updated model carries speed- and load-dependent friction (model_writer.py)."""
    out = []
    for j, n in enumerate(names):
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, DYNAMIC_FRICTION_PREFIX + n)
        if i < 0:
            continue
        a = int(m.numeric_adr[i])
        p = tuple(float(x) for x in m.numeric_data[a : a + 3])
        if p[1] <= 0:
            raise ValueError(f"custom numeric {DYNAMIC_FRICTION_PREFIX + n}: velocity {p[1]} must be > 0")
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
        pos, vel, _ = find_servo(m, jid)
        dof = int(m.jnt_dofadr[jid])
        out.append((dof, float(m.dof_frictionloss[dof]), p, [x for x in (pos, vel) if x >= 0], j))
    return out


def set_measured_state(
    m: mujoco.MjModel, d: mujoco.MjData, rec: Recording, i: int, vel: np.ndarray, joints, others
) -> None:
    """Sample i's measured state: floating base and other joints (whole-robot logs), then the
    recorded joints at q[i] and velocity `vel[i]`."""
    if rec.whole_robot:
        _set_whole_robot(m, d, rec, i, others)
    for j, jt in enumerate(joints):
        _set_joint_state(d, jt, rec.q[i, j], vel[i, j])


def _set_whole_robot(m: mujoco.MjModel, d: mujoco.MjData, rec: Recording, i0: int, others) -> None:
    """Floating base and the joints not in joint_names at sample i0 (those with no log keep the
    model's qpos0 and rest); the recorded joints are set by the caller."""
    fj = free_joint(m)
    qa, da = int(m.jnt_qposadr[fj]), int(m.jnt_dofadr[fj])
    b = rec.base_qpos[i0].copy()
    b[3:] /= np.linalg.norm(b[3:])
    d.qpos[qa : qa + 7] = b
    d.qvel[da : da + 6] = rec.base_qvel[i0]
    for k, jt in enumerate(others):
        _set_joint_state(
            d,
            jt,
            None if rec.q_other is None else rec.q_other[i0, k],
            None if rec.qd_other is None else rec.qd_other[i0, k],
        )


def _hold_targets(m, d, rec: Recording, others, recorded: set[int]) -> tuple[dict, dict]:
    """({position actuator: fixed target}, {position actuator: column of q_cmd_other}) for every
    position servo of the model not on a recorded joint: its logged command if there is one, else
    its joint's position at the start, held."""
    out: dict[int, float] = {}
    cmd: dict[int, int] = {}
    for k, jt in enumerate(others):
        if rec.q_cmd_other is not None:
            cmd[jt.pos] = k
        else:
            out[jt.pos] = float(d.qpos[jt.qadr])
    for a in range(m.nu):
        if a in recorded or a in out or a in cmd or m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        jid = int(m.actuator_trnid[a, 0])
        if int(m.jnt_type[jid]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            continue
        if find_servo(m, jid)[0] == a:
            out[a] = float(d.qpos[int(m.jnt_qposadr[jid])])
    return out, cmd


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))
