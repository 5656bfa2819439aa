"""The Controller's reward terms of HeLoM Table III, one kernel each (unweighted), launch (nworld,).

Each kernel writes its value into column `term_col` of `terms_out` (nworld, nterms); the table in
kernels/rewards.py (`CONTROLLER_TERMS`) names them, weights them and feeds them (kernels/reward_table.py
for the parameter contract).

Frames: base linear velocity and angular velocity are expressed in the *base* frame (as in
legged_gym / DreamWaQ, whose velocity commands are base-frame commands), so r_tracking_xy compares
the command with the base-frame planar velocity and r_velocity_penalty penalizes the base-frame
vertical velocity; foot positions and their targets are in the base frame as well.
"""

import warp as wp

from kernels.math import free_quat, projected_gravity, quat_rotate_inv

wp.set_module_options({"enable_backward": False})


@wp.func
def _base_lin_vel(
    qpos: wp.array2d[float], qvel: wp.array2d[float], worldid: int, qadr: int, dadr: int
) -> wp.vec3:
    v_world = wp.vec3(qvel[worldid, dadr], qvel[worldid, dadr + 1], qvel[worldid, dadr + 2])
    return quat_rotate_inv(free_quat(qpos, worldid, qadr), v_world)


@wp.kernel
def r_tracking_xy(
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    # In:
    base_qposadr: int,
    base_dofadr: int,
    cmd_vel_adr: int,
    sigma_xy: float,
    command_in: wp.array2d[float],
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """exp(-|v_cmd_xy - v_xy|^2 / sigma_xy), v_xy base-frame; v_cmd_xy = command[cmd_vel_adr:+2]."""
    worldid = wp.tid()
    v = _base_lin_vel(qpos_in, qvel_in, worldid, base_qposadr, base_dofadr)
    ex = command_in[worldid, cmd_vel_adr] - v[0]
    ey = command_in[worldid, cmd_vel_adr + 1] - v[1]
    terms_out[worldid, term_col] = wp.exp(-(ex * ex + ey * ey) / sigma_xy)


@wp.kernel
def r_tracking_z(
    # Data in:
    qvel_in: wp.array2d[float],
    # In:
    base_dofadr: int,
    cmd_yaw_adr: int,
    sigma_z: float,
    command_in: wp.array2d[float],
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """exp(-(w_cmd_z - w_z)^2 / sigma_z), w_z the base-frame yaw rate; w_cmd_z = command[cmd_yaw_adr]."""
    worldid = wp.tid()
    e = command_in[worldid, cmd_yaw_adr] - qvel_in[worldid, base_dofadr + 5]
    terms_out[worldid, term_col] = wp.exp(-e * e / sigma_z)


@wp.kernel
def r_tracking_p(
    # In:
    tracked_foot: wp.array[int],
    cmd_foot_adr: int,
    sigma_p: float,
    foot_pos_in: wp.array2d[wp.vec3],
    command_in: wp.array2d[float],
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """sum_i exp(-|p_cmd_i - p_i|^2 / sigma_p) over commanded feet (base frame).

    p_i = foot_pos_in[w, tracked_foot[i]], p_cmd_i = command[cmd_foot_adr + 3 i : cmd_foot_adr + 3 i + 3].
    """
    worldid = wp.tid()
    total = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for i in range(tracked_foot.shape[0]):
        a = cmd_foot_adr + 3 * i
        p_cmd = wp.vec3(command_in[worldid, a], command_in[worldid, a + 1], command_in[worldid, a + 2])
        e = p_cmd - foot_pos_in[worldid, tracked_foot[i]]
        total += wp.exp(-wp.dot(e, e) / sigma_p)
    terms_out[worldid, term_col] = total


@wp.kernel
def r_leg_lift(
    # Data in:
    sensordata_in: wp.array2d[float],
    # In:
    lift_touch_adr: wp.array[int],
    f_lift: float,
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """sum_i I(F_z,i < f_lift), F_z,i = touch sensor value sensordata[lift_touch_adr[i]] (N)."""
    worldid = wp.tid()
    total = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for i in range(lift_touch_adr.shape[0]):
        if sensordata_in[worldid, lift_touch_adr[i]] < f_lift:
            total += 1.0
    terms_out[worldid, term_col] = total


@wp.kernel
def r_joint_deviation(
    # Data in:
    qpos_in: wp.array2d[float],
    # In:
    joint_qposadr: wp.array[int],
    default_joint_pos: wp.array2d[float],
    joint_weight: wp.array[float],
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """sum_j joint_weight_j (q_j - q_default_j)^2; q_default = default_joint_pos[worldid % nbatch]."""
    worldid = wp.tid()
    drow = worldid % default_joint_pos.shape[0]
    total = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for j in range(joint_qposadr.shape[0]):
        e = qpos_in[worldid, joint_qposadr[j]] - default_joint_pos[drow, j]
        total += joint_weight[j] * e * e
    terms_out[worldid, term_col] = total


@wp.kernel
def r_joint_acc(
    # Data in:
    qvel_in: wp.array2d[float],
    # In:
    joint_dofadr: wp.array[int],
    dt: float,
    term_col: int,
    # Out:
    prev_qvel_out: wp.array2d[float],
    terms_out: wp.array2d[float],
):
    """sum_j ((qd_t - qd_{t-1}) / dt)^2; then stores qd_t in `prev_qvel_out` (nworld, nj).

    Launch exactly once per control step; `reset_reward_state` reseeds prev_qvel after a reset.
    """
    worldid = wp.tid()
    total = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for j in range(joint_dofadr.shape[0]):
        qd = qvel_in[worldid, joint_dofadr[j]]
        acc = (qd - prev_qvel_out[worldid, j]) / dt
        total += acc * acc
        prev_qvel_out[worldid, j] = qd
    terms_out[worldid, term_col] = total


@wp.kernel
def r_torque(
    # Data in:
    actuator_force_in: wp.array2d[float],
    # In:
    actuator_id: wp.array[int],
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """sum_a tau_a^2 over the listed actuators (mujoco_warp actuator_force)."""
    worldid = wp.tid()
    total = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for i in range(actuator_id.shape[0]):
        tau = actuator_force_in[worldid, actuator_id[i]]
        total += tau * tau
    terms_out[worldid, term_col] = total


@wp.kernel
def r_action_rate(
    # In:
    action_in: wp.array2d[float],
    last_action_in: wp.array2d[float],
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """|a_t - a_{t-1}|^2 over all action entries."""
    worldid = wp.tid()
    total = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for i in range(action_in.shape[1]):
        e = action_in[worldid, i] - last_action_in[worldid, i]
        total += e * e
    terms_out[worldid, term_col] = total


@wp.kernel
def r_velocity_penalty(
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    # In:
    base_qposadr: int,
    base_dofadr: int,
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """v_z^2, v_z the base-frame vertical linear velocity."""
    worldid = wp.tid()
    v = _base_lin_vel(qpos_in, qvel_in, worldid, base_qposadr, base_dofadr)
    terms_out[worldid, term_col] = v[2] * v[2]


@wp.kernel
def r_orientation(
    # Data in:
    qpos_in: wp.array2d[float],
    # In:
    base_qposadr: int,
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """|g_xy|^2 of the base-frame unit gravity direction."""
    worldid = wp.tid()
    g = projected_gravity(free_quat(qpos_in, worldid, base_qposadr))
    terms_out[worldid, term_col] = g[0] * g[0] + g[1] * g[1]
