"""What the fitting simulator and the model writer need to know about a nominal model, per recorded
joint: its servo (position / velocity / motor actuators), joint damping, friction loss, armature,
delay; plus the signal helpers (velocity estimates, zero-order hold) shared by the workflow. The
multibody part (the chain the recorded joints form: bodies, axes, inertias) is in chain.py."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

ROTOR_SUFFIX = "_rotor"
TRANSMISSION_SUFFIX = "_transmission"


def find_servo(m: mujoco.MjModel, jid: int) -> tuple[int, int, int]:
    """(position actuator, velocity actuator, motor actuator) ids acting on joint `jid`, -1 if absent.

    The servo may sit on the joint itself or, in an updated model with a series transmission, on its
    rotor joint `<joint>_rotor`."""
    targets = {jid}
    name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, jid)
    rid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{name}{ROTOR_SUFFIX}") if name else -1
    if rid >= 0:
        targets.add(rid)
    pos = vel = mot = -1
    for a in range(m.nu):
        if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or m.actuator_trnid[a, 0] not in targets:
            continue
        g, b = m.actuator_gainprm[a], m.actuator_biasprm[a]
        if m.actuator_gaintype[a] != mujoco.mjtGain.mjGAIN_FIXED:
            continue
        if m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE and abs(b[1] + g[0]) < 1e-9 * max(1, g[0]):
            pos = a if pos < 0 else pos
        elif (
            m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE and b[1] == 0 and abs(b[2] + g[0]) < 1e-12
        ):
            vel = a if vel < 0 else vel
        elif m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE:
            mot = a if mot < 0 else mot
    return pos, vel, mot


def _range(lo_hi: np.ndarray, limited: bool) -> float:
    """Symmetric force limit of an actuator, inf when unlimited (asymmetric limits are not fitted)."""
    if not limited:
        return np.inf
    return float(min(abs(lo_hi[0]), abs(lo_hi[1])))


@dataclass
class JointNominal:
    """Nominal servo and joint parameters of one recorded joint (the chain it moves with, its
    inertia and gravity, are in chain.py)."""

    name: str
    jid: int
    qadr: int
    dofadr: int
    pos_act: int
    vel_act: int
    mot_act: int
    kp: float
    kvp: float  # position actuator's own kv (damping on -qdot)
    kvv: float  # velocity actuator gain (on qd_cmd - qdot); 0 if none
    tau_max: float  # position actuator force limit, inf if none
    damping: float
    frictionloss: float
    armature: float
    delay: float
    fric_b: float  # MuJoCo friction-loss reference-acceleration damping b = 2 / (dmax timeconst)
    fric_d: float  # its impedance
    invweight0: float
    stiffness: float  # joint spring (jnt_stiffness) and its rest position (qpos_spring)
    springref: float
    ctrl_lo: float  # the position servo's ctrlrange (MuJoCo clamps the command), +-inf if none
    ctrl_hi: float
    inertia0: float  # M[dof, dof] at qpos0 including armature (typical magnitude, backlash stiffness)


@dataclass
class ModelNominal:
    timestep: float
    integrator: int
    joints: list[JointNominal]


def extract(m: mujoco.MjModel, joint_names: list[str]) -> ModelNominal:
    """The per-joint servo and joint quantities of `m` the fitting simulator and the writer use."""
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    joints = []
    for name in joint_names:
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        qadr, dof = int(m.jnt_qposadr[jid]), int(m.jnt_dofadr[jid])
        pos, vel, mot = find_servo(m, jid)
        g, b = m.actuator_gainprm[pos], m.actuator_biasprm[pos]
        if abs(m.actuator_gear[pos, 0] - 1.0) > 1e-12:
            raise ValueError(f"{name}: servo gear {m.actuator_gear[pos, 0]} != 1 is not supported")
        tc = max(m.dof_solref[dof, 0], 2 * m.opt.timestep)
        dmin, dmax = m.dof_solimp[dof, 0], m.dof_solimp[dof, 1]
        lo, hi = m.actuator_ctrlrange[pos] if m.actuator_ctrllimited[pos] else (-np.inf, np.inf)
        joints.append(
            JointNominal(
                name=name,
                jid=jid,
                qadr=qadr,
                dofadr=dof,
                pos_act=pos,
                vel_act=vel,
                mot_act=mot,
                kp=float(g[0]),
                kvp=float(-b[2]),
                kvv=float(m.actuator_gainprm[vel, 0]) if vel >= 0 else 0.0,
                tau_max=_range(m.actuator_forcerange[pos], bool(m.actuator_forcelimited[pos])),
                damping=float(m.dof_damping[dof]),
                frictionloss=float(m.dof_frictionloss[dof]),
                armature=float(m.dof_armature[dof]),
                delay=float(m.actuator_delay[pos]),
                fric_b=2.0 / (dmax * tc),
                fric_d=float(dmin),
                invweight0=float(m.dof_invweight0[dof]),
                stiffness=float(m.jnt_stiffness[jid]),
                springref=float(m.qpos_spring[qadr]),
                ctrl_lo=float(lo),
                ctrl_hi=float(hi),
                inertia0=float(M[dof, dof]),
            )
        )
    return ModelNominal(timestep=float(m.opt.timestep), integrator=int(m.opt.integrator), joints=joints)


def velocity_estimate(
    t: np.ndarray, q: np.ndarray, qd: np.ndarray | None = None, half: int = 4
) -> np.ndarray:
    """Measured velocity if logged, else the slope of a local quadratic least-squares fit over
    2 * half + 1 samples (a Savitzky-Golay derivative on the recording's own, possibly uneven, times):
    robust to encoder quantisation, which plain differences turn into velocity spikes."""
    if qd is not None:
        return qd
    return local_quadratic(t, q, half)[0]


def local_quadratic(t: np.ndarray, q: np.ndarray, half: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """(velocity, acceleration) of a local quadratic least-squares fit at every sample."""
    return local_poly(t, q, half)[1:]


def local_poly(t: np.ndarray, x: np.ndarray, half: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(value, first, second derivative) of a local quadratic least-squares fit of each column of
    `x` over 2 * half + 1 samples around every sample (clipped at the ends)."""
    T = len(t)
    idx = np.arange(T)[:, None] + np.arange(-half, half + 1)[None, :]
    idx = np.clip(idx, 0, T - 1)
    dt = t[idx] - t[:, None]  # (T, W)
    A = np.stack([np.ones_like(dt), dt, dt * dt], axis=2)  # (T, W, 3)
    AtA = np.einsum("twi,twj->tij", A, A) + 1e-12 * np.eye(3)
    val, d1, d2 = np.empty_like(x), np.empty_like(x), np.empty_like(x)
    for j in range(x.shape[1]):
        Aty = np.einsum("twi,tw->ti", A, x[idx, j])
        c = np.linalg.solve(AtA, Aty[..., None])[:, :, 0]
        val[:, j], d1[:, j], d2[:, j] = c[:, 0], c[:, 1], 2 * c[:, 2]
    return val, d1, d2


def zoh_index(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Index of the command in force at each of `times` (each sample held until the next)."""
    return np.clip(np.searchsorted(t, times + 1e-12, side="right") - 1, 0, len(t) - 1)
