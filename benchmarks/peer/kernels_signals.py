"""Warp kernels of the Go1 velocity task's learning signals: mjlab's ten active reward terms and the
actor / critic observations (48 / 72, mjlab's order).

Frames as in mjlab: the base linear velocity is the world velocity of the trunk frame expressed in the
trunk frame (free-joint qvel rotated back), the base angular velocity is qvel's body-frame one; foot
velocities are the world velocities of the foot sites, from mujoco_warp's com-based `cvel`. The ground
is the plane z = 0 (the flat task), so a foot's height above it is its site's z: what mjlab's foot
height ray sensor returns on this terrain without casting rays. Rewards are unweighted here;
kernels/rewards.py's `reward_sum` applies weight * dt and the episode sums.
"""

import warp as wp

from kernels.math import free_quat, projected_gravity, quat_rotate_inv

wp.set_module_options({"enable_backward": False})

REWARD_TERMS: tuple[str, ...] = (
    "track_linear_velocity",
    "track_angular_velocity",
    "upright",
    "pose",
    "dof_pos_limits",
    "action_rate_l2",
    "foot_clearance",
    "foot_swing_height",
    "foot_slip",
    "soft_landing",
)
"""Column order of the reward terms (mjlab's order, its weight-0 terms left out as mjlab skips them)."""

NACTOR = 48
NCRITIC = 72


@wp.func
def _foot_velocity(
    cvel: wp.array2d[wp.spatial_vector],
    subtree_com: wp.array2d[wp.vec3],
    site_xpos: wp.array2d[wp.vec3],
    worldid: int,
    bodyid: int,
    rootid: int,
    siteid: int,
) -> wp.vec3:
    """World linear velocity of a site: cvel is (angular, linear) about the root subtree's COM."""
    v = cvel[worldid, bodyid]
    ang = wp.spatial_top(v)
    lin = wp.spatial_bottom(v)
    return lin + wp.cross(ang, site_xpos[worldid, siteid] - subtree_com[worldid, rootid])


@wp.kernel
def rewards(
    # In:
    base_qposadr: int,
    base_dofadr: int,
    base_bodyid: int,
    joint_qposadr: wp.array[int],
    default_joint_pos: wp.array[float],
    soft_lo: wp.array[float],
    soft_hi: wp.array[float],
    is_calf: wp.array[int],
    foot_siteid: wp.array[int],
    foot_bodyid: wp.array[int],
    foot_found_adr: wp.array[int],
    foot_force_adr: wp.array[int],
    std2_lin: float,
    std2_ang: float,
    std2_upright: float,
    pose_std: wp.array[float],
    walking_threshold: float,
    running_threshold: float,
    target_height: float,
    command_threshold: float,
    step_dt: float,
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    cvel_in: wp.array2d[wp.spatial_vector],
    subtree_com_in: wp.array2d[wp.vec3],
    site_xpos_in: wp.array2d[wp.vec3],
    sensordata_in: wp.array2d[float],
    # In:
    command_in: wp.array2d[float],
    action_in: wp.array2d[float],
    last_action_in: wp.array2d[float],
    # Data in:
    contact_time_in: wp.array2d[float],
    # Out:
    peak_out: wp.array2d[float],
    terms_out: wp.array2d[float],
):
    """The REWARD_TERMS columns of `terms_out`, unweighted; launch (nworld,).

    pose_std = [standing hip/thigh, standing calf, walking hip/thigh, walking calf, running hip/thigh,
    running calf]. A foot lands ("first contact") when its contact time is in (0, step_dt]; its swing
    peak (highest height while in the air) is scored at landing, then cleared. Launched right after the
    physics substeps, it reads the contact sensors of the last substep, as mjlab's rewards do.
    """
    worldid = wp.tid()
    q = free_quat(qpos_in, worldid, base_qposadr)
    d = base_dofadr
    v = quat_rotate_inv(q, wp.vec3(qvel_in[worldid, d], qvel_in[worldid, d + 1], qvel_in[worldid, d + 2]))
    w = wp.vec3(qvel_in[worldid, d + 3], qvel_in[worldid, d + 4], qvel_in[worldid, d + 5])
    cx = command_in[worldid, 0]
    cy = command_in[worldid, 1]
    cz = command_in[worldid, 2]
    ex = cx - v[0]
    ey = cy - v[1]
    terms_out[worldid, 0] = wp.exp(-(ex * ex + ey * ey + v[2] * v[2]) / std2_lin)
    ez = cz - w[2]
    terms_out[worldid, 1] = wp.exp(-(ez * ez + w[0] * w[0] + w[1] * w[1]) / std2_ang)
    g = projected_gravity(q)
    terms_out[worldid, 2] = wp.exp(-(g[0] * g[0] + g[1] * g[1]) / std2_upright)

    speed = wp.sqrt(cx * cx + cy * cy) + wp.abs(cz)
    regime = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if speed >= running_threshold:
        regime = 2
    elif speed >= walking_threshold:
        regime = 1
    nj = joint_qposadr.shape[0]
    pose = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    limits = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    rate = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for j in range(nj):
        qj = qpos_in[worldid, joint_qposadr[j]]
        e = qj - default_joint_pos[j]
        s = pose_std[2 * regime + is_calf[j]]
        pose += e * e / (s * s)
        limits += wp.max(soft_lo[j] - qj, 0.0) + wp.max(qj - soft_hi[j], 0.0)
        da = action_in[worldid, j] - last_action_in[worldid, j]
        rate += da * da
    terms_out[worldid, 3] = wp.exp(-pose / float(nj))
    terms_out[worldid, 4] = limits
    terms_out[worldid, 5] = rate

    active = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if speed > command_threshold:
        active = 1.0
    clearance = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    swing = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    slip = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    landing = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for f in range(foot_siteid.shape[0]):
        vf = _foot_velocity(
            cvel_in, subtree_com_in, site_xpos_in, worldid, foot_bodyid[f], base_bodyid, foot_siteid[f]
        )
        vxy2 = vf[0] * vf[0] + vf[1] * vf[1]
        h = site_xpos_in[worldid, foot_siteid[f]][2]
        clearance += wp.abs(h - target_height) * wp.sqrt(vxy2)
        in_contact = sensordata_in[worldid, foot_found_adr[f]] > 0.0
        peak = peak_out[worldid, f]
        if not in_contact:
            peak = wp.max(peak, h)
        if in_contact:
            slip += vxy2
        ct = contact_time_in[worldid, f]
        if ct > 0.0 and ct < step_dt + 1.0e-6:
            e = peak / target_height - 1.0
            swing += e * e
            a = foot_force_adr[f]
            fv = wp.vec3(
                sensordata_in[worldid, a], sensordata_in[worldid, a + 1], sensordata_in[worldid, a + 2]
            )
            landing += wp.length(fv)
            peak = 0.0
        peak_out[worldid, f] = peak
    terms_out[worldid, 6] = clearance * active
    terms_out[worldid, 7] = swing * active
    terms_out[worldid, 8] = slip * active
    terms_out[worldid, 9] = landing * active


@wp.kernel
def observations(
    # In:
    seed: int,
    base_qposadr: int,
    joint_qposadr: wp.array[int],
    joint_dofadr: wp.array[int],
    default_joint_pos: wp.array[float],
    imu_lin_vel_adr: int,
    imu_ang_vel_adr: int,
    foot_siteid: wp.array[int],
    foot_found_adr: wp.array[int],
    foot_force_adr: wp.array[int],
    noise: wp.array[float],
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    site_xpos_in: wp.array2d[wp.vec3],
    sensordata_in: wp.array2d[float],
    # In:
    encoder_bias_in: wp.array2d[float],
    action_in: wp.array2d[float],
    command_in: wp.array2d[float],
    air_time_in: wp.array2d[float],
    # Out:
    rng_counter_out: wp.array[int],
    actor_out: wp.array2d[float],
    critic_out: wp.array2d[float],
):
    """Actor (NACTOR) and critic (NCRITIC) rows in mjlab's order; launch (nworld,).

    Both: imu linear velocity (3), imu angular velocity (3), projected gravity (3), joint position minus
    default (12), joint velocity (12), action (12), command (3). The actor's first five groups get
    U(-n, n) noise (noise = [lin, ang, gravity, joint pos, joint vel]) and its joint positions the
    encoder bias; the critic's are exact and go on with foot height (4), air time (4), contact (4) and
    sign(F) log(1 + |F|) of the contact forces (12). All sensors are read as they are after the step's
    mj_forward. (mjlab caches its contact-sensor readings per substep and refreshes that copy when any
    world was reset in the step, which at thousands of worlds is every step: then its observations see
    these post-forward readings too.)
    """
    worldid = wp.tid()
    state = wp.rand_init(seed, worldid + rng_counter_out[worldid] * actor_out.shape[0])
    rng_counter_out[worldid] = rng_counter_out[worldid] + 1
    for i in range(3):
        x = sensordata_in[worldid, imu_lin_vel_adr + i]
        critic_out[worldid, i] = x
        actor_out[worldid, i] = x + wp.randf(state, -noise[0], noise[0])
        x = sensordata_in[worldid, imu_ang_vel_adr + i]
        critic_out[worldid, 3 + i] = x
        actor_out[worldid, 3 + i] = x + wp.randf(state, -noise[1], noise[1])
    g = projected_gravity(free_quat(qpos_in, worldid, base_qposadr))
    for i in range(3):
        critic_out[worldid, 6 + i] = g[i]
        actor_out[worldid, 6 + i] = g[i] + wp.randf(state, -noise[2], noise[2])
    nj = joint_qposadr.shape[0]
    for j in range(nj):
        e = qpos_in[worldid, joint_qposadr[j]] - default_joint_pos[j]
        critic_out[worldid, 9 + j] = e
        actor_out[worldid, 9 + j] = e + encoder_bias_in[worldid, j] + wp.randf(state, -noise[3], noise[3])
        qd = qvel_in[worldid, joint_dofadr[j]]
        critic_out[worldid, 9 + nj + j] = qd
        actor_out[worldid, 9 + nj + j] = qd + wp.randf(state, -noise[4], noise[4])
        a = action_in[worldid, j]
        critic_out[worldid, 9 + 2 * nj + j] = a
        actor_out[worldid, 9 + 2 * nj + j] = a
    c = 9 + 3 * nj
    for i in range(3):
        critic_out[worldid, c + i] = command_in[worldid, i]
        actor_out[worldid, c + i] = command_in[worldid, i]
    c = c + 3
    nf = foot_siteid.shape[0]
    for f in range(nf):
        critic_out[worldid, c + f] = site_xpos_in[worldid, foot_siteid[f]][2]
        critic_out[worldid, c + nf + f] = air_time_in[worldid, f]
        contact = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
        if sensordata_in[worldid, foot_found_adr[f]] > 0.0:
            contact = 1.0
        critic_out[worldid, c + 2 * nf + f] = contact
        for k in range(3):
            x = sensordata_in[worldid, foot_force_adr[f] + k]
            critic_out[worldid, c + 3 * nf + 3 * f + k] = wp.sign(x) * wp.log(1.0 + wp.abs(x))
