"""Warp kernels of the Go1 velocity task's step that kernels/ has no counterpart for (mjlab semantics).

Action mapping with per-joint scales, the foot air/contact timers (once per physics substep), the
interval push, the masked reset of the root pose and task state, the velocity command (resampling,
heading control, standing envs) and the startup randomization kernels/domain_rand.py does not cover
(encoder bias, torsional and rolling foot friction). Each launch is capturable: no allocation, no host
sync. Random draws: wp.rand_init(seed + salt, w + counter[w] * nworld), one counter per stream, so a
stream is reproducible from its seed whatever the others do.
"""

import warp as wp

from kernels.math import free_quat, quat_rotate, quat_rotate_inv, quat_yaw, wrap_to_pi

wp.set_module_options({"enable_backward": False})

CMD_HEADING = wp.constant(1)
CMD_STANDING = wp.constant(2)


@wp.kernel
def apply_action(
    # In:
    actuator_id: wp.array[int],
    default_joint_pos: wp.array[float],
    action_scale: wp.array[float],
    action_in: wp.array2d[float],
    # Out:
    action_out: wp.array2d[float],
    last_action_out: wp.array2d[float],
    # Data out:
    ctrl_out: wp.array2d[float],
):
    """Previous action <- action, action <- action_in (raw, unclipped as in mjlab), joint target
    q0_j + scale_j a_j into the joint's actuator; launch (nworld, njoint)."""
    worldid, j = wp.tid()
    a = action_in[worldid, j]
    last_action_out[worldid, j] = action_out[worldid, j]
    action_out[worldid, j] = a
    ctrl_out[worldid, actuator_id[j]] = default_joint_pos[j] + action_scale[j] * a


@wp.kernel
def air_time(
    # In:
    dt: float,
    foot_found_adr: wp.array[int],
    # Data in:
    sensordata_in: wp.array2d[float],
    # Out:
    air_out: wp.array2d[float],
    contact_out: wp.array2d[float],
):
    """mjlab's ContactSensor air-time tracking after one physics substep of `dt`; launch (nworld, nfoot).

    In contact (found > 0): contact time += dt, air time = 0; else air time += dt, contact time = 0.
    (mjlab's last_air_time / last_contact_time feed no active term of this task, so they are not kept.)
    """
    worldid, f = wp.tid()
    if sensordata_in[worldid, foot_found_adr[f]] > 0.0:
        contact_out[worldid, f] = contact_out[worldid, f] + dt
        air_out[worldid, f] = 0.0
    else:
        air_out[worldid, f] = air_out[worldid, f] + dt
        contact_out[worldid, f] = 0.0


@wp.kernel
def push(
    # In:
    seed: int,
    dt: float,
    base_qposadr: int,
    base_dofadr: int,
    interval_lo: float,
    interval_hi: float,
    push_lin: wp.vec3,
    push_ang: wp.vec3,
    # Data in:
    qpos_in: wp.array2d[float],
    # Out:
    rng_counter_out: wp.array[int],
    time_left_out: wp.array[float],
    # Data out:
    qvel_out: wp.array2d[float],
):
    """Interval event push_by_setting_velocity: when the world's timer runs out, add U(-r, r) to the
    world-frame base linear and angular velocity and draw the next interval; launch (nworld,)."""
    worldid = wp.tid()
    t = time_left_out[worldid] - dt
    if t >= 1.0e-6:
        time_left_out[worldid] = t
        return
    state = wp.rand_init(seed, worldid + rng_counter_out[worldid] * qvel_out.shape[0])
    rng_counter_out[worldid] = rng_counter_out[worldid] + 1
    d = base_dofadr
    for i in range(3):
        qvel_out[worldid, d + i] = qvel_out[worldid, d + i] + wp.randf(state, -push_lin[i], push_lin[i])
    q = free_quat(qpos_in, worldid, base_qposadr)
    # qvel holds the angular velocity in the base frame; the push is drawn in the world frame
    w = quat_rotate(q, wp.vec3(qvel_out[worldid, d + 3], qvel_out[worldid, d + 4], qvel_out[worldid, d + 5]))
    w = w + wp.vec3(
        wp.randf(state, -push_ang[0], push_ang[0]),
        wp.randf(state, -push_ang[1], push_ang[1]),
        wp.randf(state, -push_ang[2], push_ang[2]),
    )
    wb = quat_rotate_inv(q, w)
    for i in range(3):
        qvel_out[worldid, d + 3 + i] = wb[i]
    time_left_out[worldid] = wp.randf(state, interval_lo, interval_hi)


@wp.kernel
def reset_task(
    # In:
    seed: int,
    base_qposadr: int,
    joint_qposadr: wp.array[int],
    home_qpos: wp.array[float],
    reset_xy: float,
    reset_z_lo: float,
    reset_z_hi: float,
    reset_yaw: float,
    interval_lo: float,
    interval_hi: float,
    reset_in: wp.array[int],
    # Out:
    rng_counter_out: wp.array[int],
    qpos_ref_out: wp.array2d[float],
    action_out: wp.array2d[float],
    last_action_out: wp.array2d[float],
    air_out: wp.array2d[float],
    contact_out: wp.array2d[float],
    peak_out: wp.array2d[float],
    episode_sum_out: wp.array2d[float],
    push_time_out: wp.array[float],
):
    """New episodes where reset != 0 (mjlab's reset events and manager resets); launch (nworld,).

    Start pose into `qpos_ref` (kernels.episode.reset_state_kernel then writes qpos, zero qvel and
    warm start): keyframe pose moved by U(-xy, xy) in x, y and U(z_lo, z_hi) up, turned by U(-yaw, yaw)
    (the keyframe's base orientation is the identity); joints at the keyframe (offset range 0). Actions,
    contact timers, swing peaks and episode sums start at zero; the push timer is drawn anew.
    """
    worldid = wp.tid()
    if reset_in[worldid] == 0:
        return
    state = wp.rand_init(seed, worldid + rng_counter_out[worldid] * reset_in.shape[0])
    rng_counter_out[worldid] = rng_counter_out[worldid] + 1
    for i in range(home_qpos.shape[0]):
        qpos_ref_out[worldid, i] = home_qpos[i]
    a = base_qposadr
    qpos_ref_out[worldid, a] = home_qpos[a] + wp.randf(state, -reset_xy, reset_xy)
    qpos_ref_out[worldid, a + 1] = home_qpos[a + 1] + wp.randf(state, -reset_xy, reset_xy)
    qpos_ref_out[worldid, a + 2] = home_qpos[a + 2] + wp.randf(state, reset_z_lo, reset_z_hi)
    yaw = wp.randf(state, -reset_yaw, reset_yaw)
    qpos_ref_out[worldid, a + 3] = wp.cos(0.5 * yaw)
    qpos_ref_out[worldid, a + 4] = 0.0
    qpos_ref_out[worldid, a + 5] = 0.0
    qpos_ref_out[worldid, a + 6] = wp.sin(0.5 * yaw)
    for j in range(action_out.shape[1]):
        action_out[worldid, j] = 0.0
        last_action_out[worldid, j] = 0.0
    for f in range(air_out.shape[1]):
        air_out[worldid, f] = 0.0
        contact_out[worldid, f] = 0.0
        peak_out[worldid, f] = 0.0
    for k in range(episode_sum_out.shape[1]):
        episode_sum_out[worldid, k] = 0.0
    push_time_out[worldid] = wp.randf(state, interval_lo, interval_hi)


@wp.kernel
def command_step(
    # In:
    seed: int,
    dt: float,
    base_qposadr: int,
    resample_lo: float,
    resample_hi: float,
    ranges: wp.array[float],
    heading_lo: float,
    heading_hi: float,
    rel_standing: float,
    rel_heading: float,
    rel_forward: float,
    heading_stiffness: float,
    # Data in:
    qpos_in: wp.array2d[float],
    # In:
    reset_in: wp.array[int],
    # Out:
    rng_counter_out: wp.array[int],
    time_left_out: wp.array[float],
    heading_target_out: wp.array[float],
    flags_out: wp.array[int],
    command_out: wp.array2d[float],
):
    """mjlab's UniformVelocityCommand after a step; launch (nworld,). `ranges` = [vx_lo, vx_hi, vy_lo,
    vy_hi, wz_lo, wz_hi] (the curriculum rewrites it).

    A world just reset gets a new command with a full timer (mjlab: resample on reset, then dt = 0);
    others count down dt and resample at 0. A resample draws (v_x, v_y, w_z), a heading target, and
    whether the world is a heading world, a standing world and a forward world (v_x = max(|v_x|, 0.3),
    v_y = w_z = 0), each with its probability. Then heading worlds get w_z = clip(k wrap(target -
    heading)) and standing worlds a zero command.
    """
    worldid = wp.tid()
    t = time_left_out[worldid]
    if reset_in[worldid] != 0:
        t = 0.0
    else:
        t = t - dt
    if t <= 0.0:
        state = wp.rand_init(seed, worldid + rng_counter_out[worldid] * reset_in.shape[0])
        rng_counter_out[worldid] = rng_counter_out[worldid] + 1
        t = wp.randf(state, resample_lo, resample_hi)
        vx = wp.randf(state, ranges[0], ranges[1])
        vy = wp.randf(state, ranges[2], ranges[3])
        wz = wp.randf(state, ranges[4], ranges[5])
        heading_target_out[worldid] = wp.randf(state, heading_lo, heading_hi)
        flags = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
        if wp.randf(state) <= rel_heading:
            flags = flags | CMD_HEADING
        if wp.randf(state) <= rel_standing:
            flags = flags | CMD_STANDING
        if wp.randf(state) <= rel_forward:
            vx = wp.max(wp.abs(vx), 0.3)
            vy = 0.0
            wz = 0.0
        flags_out[worldid] = flags
        command_out[worldid, 0] = vx
        command_out[worldid, 1] = vy
        command_out[worldid, 2] = wz
    time_left_out[worldid] = t
    flags = flags_out[worldid]
    if flags & CMD_HEADING:
        heading = quat_yaw(free_quat(qpos_in, worldid, base_qposadr))
        err = wrap_to_pi(heading_target_out[worldid] - heading)
        command_out[worldid, 2] = wp.clamp(heading_stiffness * err, ranges[4], ranges[5])
    if flags & CMD_STANDING:
        for i in range(3):
            command_out[worldid, i] = 0.0


@wp.kernel
def startup_randomization(
    # In:
    seed: int,
    foot_geomid: wp.array[int],
    spin_lo: float,
    spin_hi: float,
    roll_lo: float,
    roll_hi: float,
    bias: float,
    # Out:
    geom_friction_out: wp.array2d[wp.vec3],
    encoder_bias_out: wp.array2d[float],
):
    """Startup events beyond kernels/domain_rand.py: torsional and rolling friction of the foot geoms,
    log-uniform and shared by the four feet (the slide friction is DomainRandomizer's), and the encoder
    bias U(-bias, bias) per joint; launch (nworld,)."""
    worldid = wp.tid()
    state = wp.rand_init(seed, worldid)
    spin = wp.exp(wp.randf(state, wp.log(spin_lo), wp.log(spin_hi)))
    roll = wp.exp(wp.randf(state, wp.log(roll_lo), wp.log(roll_hi)))
    for i in range(foot_geomid.shape[0]):
        g = foot_geomid[i]
        f = geom_friction_out[worldid, g]
        geom_friction_out[worldid, g] = wp.vec3(f[0], spin, roll)
    for j in range(encoder_bias_out.shape[1]):
        encoder_bias_out[worldid, j] = wp.randf(state, -bias, bias)
