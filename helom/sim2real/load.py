"""The load the rest of a walking robot puts on each recorded joint, for the per-joint fitting simulator.

The fitting simulator (diffsim.py) integrates each recorded joint alone:
    I qdd = tau_drive(model, effects) + g(q) - d v + tau_load(t),
with g the gravity/passive torque tabulated with the other joints at a reference pose and d the
nominal joint damping. On a walking robot tau_load (ground reaction, inertial and Coriolis coupling
to the base and the other legs, gravity at the real pose) is as large as the drive torque. For a
whole-robot log that measures the drive torque `tau` (a series-elastic actuator's spring torque,
HEBI's X-series effort), the link's own equation gives it from the data:
    tau_load = I qdd_meas - g(q_meas) + d v_meas + F_nom sign(v_meas) - tau_meas,
with I = M[dof, dof] of the nominal model at the measured whole-robot pose (the inertia the link
has there; the table's reference pose is far from a walking one). Along the measured trajectory the
per-joint model then sees exactly the load it saw, and only the drive torque is left to the model
and its effects: the fit names effects of the actuator (everything up to where `tau` is measured:
servo, latency, transmission, motor friction), while link-side differences from the nominal model
beyond the sensor (extra joint damping or friction on the link side) go into the load.

Why not MuJoCo inverse dynamics of the nominal model (`mj_inverse`): its soft contacts turn the
finite-difference accelerations of a 50 Hz log into base residual forces of 8.5e3-3.7e4 N RMS on
a 20 kg robot (198 N), and the ground reaction shared by several stance feet is not determined by
the kinematics (a least-squares split over the feet in contact fitting the base's equations gave
joint torques off by 5-220 Nm RMS on a 4 s log of the nominal model itself, where the drive torques
were 4-13 Nm RMS; docs/STANDIN.md).
Whole-robot logs without `tau` keep the old per-joint path (no load), with a note.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from helom.sim2real.nominal import ModelNominal, local_poly, velocity_estimate
from helom.sim2real.recording import Recording
from helom.sim2real.replay import servo_joints, set_measured_state

LOAD_HALF = 2
"""Samples either side of the local quadratic fits of velocity (-> acceleration) and of tau: at a
50 Hz log, 0.1 s windows, short against a gait's steps."""


@dataclass
class JointLoad:
    """Per sample and recorded joint: (T, J) arrays on the recording's time base."""

    inertia: np.ndarray  # M[dof, dof] of the nominal model at the measured pose, kg m^2
    acc: np.ndarray  # smoothed measured acceleration, rad/s^2
    tau_load: np.ndarray  # torque on the joint from everything but its drive, Nm


def pose_inertia(m: mujoco.MjModel, rec: Recording) -> np.ndarray:
    """(T, J) diagonal of the nominal model's mass matrix at each measured whole-robot pose."""
    d = mujoco.MjData(m)
    joints, others = servo_joints(m, rec.joint_names), servo_joints(m, rec.other_joints)
    zero = np.zeros_like(rec.q)
    dofs = [jt.dof for jt in joints]
    M = np.zeros((m.nv, m.nv))
    out = np.zeros_like(rec.q)
    for k in range(len(rec.t)):
        set_measured_state(m, d, rec, k, zero, joints, others)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_crb(m, d)
        mujoco.mj_fullM(m, d, M)
        out[k] = M[dofs, dofs]
    return out


def joint_load(m: mujoco.MjModel, rec: Recording, nominal: ModelNominal, half: int = LOAD_HALF) -> JointLoad:
    """The load stream of a recording with `rec.measured_load` (module docstring)."""
    if not rec.measured_load:
        raise ValueError(f"{rec.path}: the load needs a whole-robot log (base_qpos) with tau")
    vel = velocity_estimate(rec.t, rec.q, rec.qd)
    # acceleration and torque smoothed by the same fit: tau_load is then a smooth signal, and the
    # fast part of the drive torque (servo, spring) is left to the simulated actuator
    acc = local_poly(rec.t, rec.qd, half)[1] if rec.qd is not None else local_poly(rec.t, rec.q, half)[2]
    tau = local_poly(rec.t, rec.tau, half)[0]
    inertia = pose_inertia(m, rec)
    load = np.zeros_like(rec.q)
    for j, nom in enumerate(nominal.joints):
        own = nom.torque(rec.q[:, j]) - nom.damping * vel[:, j] - nom.frictionloss * np.sign(vel[:, j])
        load[:, j] = inertia[:, j] * acc[:, j] - own - tau[:, j]
    return JointLoad(inertia=inertia, acc=acc, tau_load=load)
