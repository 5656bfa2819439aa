"""Series-elastic actuator (SEA) model as a physics-substep kernel, per (world, actuator).

The servo's PD acts on the motor side (angle theta_m, velocity omega_m, reflected rotor inertia J_m,
both in output units) toward the commanded target, optionally delayed by a per-actuator number of
substeps; a spring between motor and joint carries the torque to the link:

    tau_s   = k_s (theta_m - q) + b_s (omega_m - qd)
    tau_out = clamp(tau_s, +-lim(qd)),   lim(v) = clip(tau_stall (1 - |v| / qd_max), 0, tau_peak)
    tau_m   = clamp(kp s_kp (target - theta_m) - kd s_kd omega_m, +-lim(omega_m))
    J_m d(omega_m)/dt = tau_m - tau_out - mu sign(omega_m)

or, with an effort gain K > 0 (HEBI's cascaded control_strategy 4: the PD closes on the joint and
sets an effort target, an effort loop on the spring torque drives the motor),

    tau_ref = clamp(kp s_kp (target - q) - kd s_kd qd, +-lim(qd))
    tau_m   = clamp(tau_ref + K (tau_ref - tau_s), +-lim(omega_m))

and in both a motor damping B (a back-EMF) adds -B omega_m to tau_m (0 in the stand-in of record);

integrated semi-implicitly at the physics timestep h (the servo damping implicit: D is tau_m's
coefficient of omega_m, kd s_kd + B, or K b_s + B with the effort loop; Coulomb friction as a
velocity-level projection that sticks when it can):

    w*      = (omega_m + h (tau_m_spring_part) / J_m) / (1 + h D / J_m),  f = h mu / J_m / (1 + h D / J_m)
    omega_m' = 0 if |w*| <= f else w* - f sign(w*);   theta_m' = theta_m + h omega_m'

tau_out is written to ctrl in torque mode, sharing ctrl with whoever writes the targets as described
in kernels/actuator_torque_mode.py (the torque last written is tau_last, new targets are latched into
`target`). The servo kp / kd are read from the actuator's position-mode gains whenever they are found
in position mode (at attach time and after a domain randomizer rewrote them), so per-world gain
randomization carries over to the motor-side servo. After a reset the motor restarts at rest at the
joint angle with the latency buffer filled with the current target.

Per-actuator parameters are (nworld or 1, n) rows indexed worldid % shape[0]; tau_peak <= 0 means no
torque limit, qd_max <= 0 no torque-speed curve, delay is in substeps (< ring length).
`servo_substeps` n > 1 integrates the motor in n steps of h / n per physics step with the joint held
and gives the joint their mean spring torque (a stiff effort loop is faster than the physics step).
"""

from __future__ import annotations

import warp as wp

from kernels.actuator_torque_mode import in_position_mode, just_reset, latch_target, set_torque_mode
from kernels.math import vec10

wp.set_module_options({"enable_backward": False})  # evaluated in the simulator, never differentiated

__all__ = ["sea_substep_kernel", "sea_torque_limit", "vec10"]


@wp.func
def sea_torque_limit(v: float, tau_peak: float, tau_stall: float, qd_max: float) -> float:
    """Torque-speed envelope: tau_stall (1 - |v|/qd_max) clipped to [0, tau_peak]; <= 0 peak: none."""
    if tau_peak <= 0.0:
        return 1.0e30
    if qd_max <= 0.0:
        return tau_peak
    return wp.clamp(tau_stall * (1.0 - wp.abs(v) / qd_max), 0.0, tau_peak)


@wp.kernel
def sea_substep_kernel(
    # Model:
    timestep: float,
    # In:
    servo_substeps: int,
    act_id: wp.array[int],
    act_qposadr: wp.array[int],
    act_dofadr: wp.array[int],
    enabled: wp.array2d[int],
    spring_k: wp.array2d[float],
    spring_b: wp.array2d[float],
    rotor_inertia: wp.array2d[float],
    coulomb: wp.array2d[float],
    delay: wp.array2d[int],
    tau_peak: wp.array2d[float],
    tau_stall: wp.array2d[float],
    qd_max: wp.array2d[float],
    kp_scale: wp.array2d[float],
    kd_scale: wp.array2d[float],
    effort_gain: wp.array2d[float],
    motor_damping: wp.array2d[float],
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    qacc_warmstart_in: wp.array2d[float],
    ctrl_in: wp.array2d[float],
    # Model:
    gainprm_in: wp.array2d[vec10],
    biasprm_in: wp.array2d[vec10],
    # Out:
    motor_pos_out: wp.array2d[float],
    motor_vel_out: wp.array2d[float],
    target_out: wp.array2d[float],
    ring_out: wp.array3d[float],
    ring_head_out: wp.array2d[int],
    tau_last_out: wp.array2d[float],
    servo_kp_out: wp.array2d[float],
    servo_kd_out: wp.array2d[float],
    # Data out:
    ctrl_out: wp.array2d[float],
    # Out:
    gainprm_out: wp.array2d[vec10],
    biasprm_out: wp.array2d[vec10],
):
    worldid, i = wp.tid()
    if enabled[worldid % enabled.shape[0], i] == 0:
        return
    a = act_id[i]
    qadr = act_qposadr[i]
    dof = act_dofadr[i]
    q = qpos_in[worldid, qadr]
    qd = qvel_in[worldid, dof]
    c = ctrl_in[worldid, a]
    L = ring_out.shape[2]

    gw = worldid % gainprm_in.shape[0]
    bw = worldid % biasprm_in.shape[0]
    gain = gainprm_in[gw, a]
    bias = biasprm_in[bw, a]
    if in_position_mode(bias):  # nominal, or rewritten by a randomizer: latch its kp / kd
        servo_kp_out[worldid, i] = gain[0]
        servo_kd_out[worldid, i] = -bias[2]
        set_torque_mode(worldid, a, gainprm_out, biasprm_out)

    reset = just_reset(worldid, dof, qvel_in, qacc_warmstart_in)
    target_out[worldid, i] = latch_target(reset, c, tau_last_out[worldid, i], target_out[worldid, i])
    if reset:
        motor_pos_out[worldid, i] = q
        motor_vel_out[worldid, i] = 0.0
        for k in range(L):
            ring_out[worldid, i, k] = c
        ring_head_out[worldid, i] = 0

    head = (ring_head_out[worldid, i] + 1) % L
    ring_head_out[worldid, i] = head
    ring_out[worldid, i, head] = target_out[worldid, i]
    dl = wp.min(delay[worldid % delay.shape[0], i], L - 1)
    tgt = ring_out[worldid, i, (head - dl + L) % L]

    th = float(motor_pos_out[worldid, i])  # float(): updated in the substep loop below
    om = float(motor_vel_out[worldid, i])
    k_s = spring_k[worldid % spring_k.shape[0], i]
    b_s = spring_b[worldid % spring_b.shape[0], i]
    J = rotor_inertia[worldid % rotor_inertia.shape[0], i]
    mu = coulomb[worldid % coulomb.shape[0], i]
    peak = tau_peak[worldid % tau_peak.shape[0], i]
    stall = tau_stall[worldid % tau_stall.shape[0], i]
    vmax = qd_max[worldid % qd_max.shape[0], i]
    kp = servo_kp_out[worldid, i] * kp_scale[worldid % kp_scale.shape[0], i]
    kd = servo_kd_out[worldid, i] * kd_scale[worldid % kd_scale.shape[0], i]

    K = effort_gain[worldid % effort_gain.shape[0], i]
    B = motor_damping[worldid % motor_damping.shape[0], i]
    lim_out = sea_torque_limit(qd, peak, stall, vmax)
    # The servo's motor torque u = u_exp - D omega_m (D made implicit below). K = 0: the PD closes on
    # the motor angle. K > 0 (HEBI's control_strategy 4): the PD on the joint angle gives an effort
    # target tau_ref and an effort loop of gain K (feedforward 1) on the spring torque drives the
    # motor, u = tau_ref + K (tau_ref - tau_s). B: damping on the motor velocity (a back-EMF).
    tau_ref = wp.float32(0.0)
    D = kd + B
    if K > 0.0:
        tau_ref = wp.clamp(kp * (tgt - q) - kd * qd, -lim_out, lim_out)
        D = K * b_s + B
    # A stiff effort loop is faster than the physics step: the motor is integrated in `servo_substeps`
    # steps of h / n with the joint held, and the joint gets their mean spring torque (n = 1: one step,
    # the torque of the state at the step's start).
    n = wp.max(servo_substeps, 1)
    h = timestep / float(n)
    tau_sum = wp.float32(0.0)
    for _k in range(n):
        tau_s = k_s * (th - q) + b_s * (om - qd)
        tau_out = wp.clamp(tau_s, -lim_out, lim_out)
        tau_sum += tau_out
        u_exp = kp * (tgt - th)
        if K > 0.0:
            u_exp = (1.0 + K) * tau_ref - K * (k_s * (th - q) - b_s * qd)
        u = u_exp - D * om
        # the servo torque, limited by the motor's envelope at its current speed; damping made implicit
        lim_m = sea_torque_limit(om, peak, stall, vmax)
        tau_m = wp.clamp(u, -lim_m, lim_m)
        den = 1.0 + h * D / J
        w_star = (om + h * (u_exp - tau_out) / J) / den
        if wp.abs(u) > lim_m:
            den = 1.0  # saturated: the damping is inside the clamp, not an extra implicit term
            w_star = om + h * (tau_m - tau_out) / J
        f = h * mu / J / den
        om_new = wp.float32(0.0)
        if wp.abs(w_star) > f:
            om_new = w_star - wp.sign(w_star) * f
        th = th + h * om_new
        om = om_new
    motor_vel_out[worldid, i] = om
    motor_pos_out[worldid, i] = th
    tau_mean = tau_sum / float(n)  # exactly the one torque when n = 1

    ctrl_out[worldid, a] = tau_mean
    tau_last_out[worldid, i] = tau_mean
