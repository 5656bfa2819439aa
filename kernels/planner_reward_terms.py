"""The Planner's reward terms (HeLoM Table "Planner reward terms", section III-A.2), one kernel each
(unweighted), launch (nworld,), and the helpers they share with the push task's success test.

Each `r_*` kernel writes its value into column `term_col` of `terms_out` (nworld, nterms); the table
in kernels/planner_rewards.py (`PLANNER_TERMS`) names, weights, groups and feeds them
(kernels/reward_table.py for the parameter contract). Quantities and the paper's notation are
described in kernels/planner_rewards.py.
"""

import warp as wp

from kernels.controller_reward_terms import r_action_rate
from kernels.geometry import object_yaw, point_geom_distance, yaw_error
from kernels.math import free_quat, projected_gravity, quat_rotate

wp.set_module_options({"enable_backward": False})

__all__ = [
    "foot_object_distance",
    "lambda_push",
    "lambda_turn",
    "r_action_limits",
    "r_action_rate",
    "r_foot_contact",
    "r_foot_obj",
    "r_obj_dir",
    "r_obj_tar",
    "r_obj_tilt",
    "r_obj_turn",
    "r_obj_yaw",
    "r_termination",
    "target_delta_xy",
    "target_yaw_error",
]

# ---------------------------------------------------------------------------------------------
# Shared helpers.


@wp.func
def lambda_turn(theta_z: float, sigma_1: float) -> float:
    """lambda_turn = clip(theta_z / sigma_1, 0, 1)."""
    return wp.clamp(theta_z / sigma_1, 0.0, 1.0)


@wp.func
def lambda_push(theta_z: float, sigma_2: float) -> float:
    """lambda_push = exp(-(theta_z / sigma_2)^2)."""
    x = theta_z / sigma_2
    return wp.exp(-x * x)


@wp.func
def target_delta_xy(qpos: wp.array2d[float], target: wp.array2d[float], worldid: int, adr: int) -> wp.vec2:
    """p_tar - p_obj in the world xy plane."""
    return wp.vec2(target[worldid, 0] - qpos[worldid, adr], target[worldid, 1] - qpos[worldid, adr + 1])


@wp.func
def target_yaw_error(qpos: wp.array2d[float], target: wp.array2d[float], worldid: int, adr: int) -> float:
    """e_theta^s = wrap(yaw* - yaw_object)."""
    return yaw_error(target[worldid, 2], object_yaw(free_quat(qpos, worldid, adr)))


# ---------------------------------------------------------------------------------------------
# The foot-object distances (an input of r_foot_obj), launch (nworld, nfoot).


@wp.kernel
def foot_object_distance(
    # Model:
    geom_type: wp.array[int],
    geom_size: wp.array2d[wp.vec3],
    geom_aabb: wp.array3d[wp.vec3],
    # Data in:
    site_xpos_in: wp.array2d[wp.vec3],
    geom_xpos_in: wp.array2d[wp.vec3],
    geom_xmat_in: wp.array2d[wp.mat33],
    # In:
    foot_siteid: wp.array[int],
    object_geomid: wp.array[int],
    # Out:
    dist_out: wp.array2d[float],
):
    """d_i = min over object geoms of the foot-site-to-surface distance (0 inside); launch (nworld, nfoot).

    geom_size / geom_aabb are the (possibly per-world) mujoco_warp Model fields, so a world's unused
    object geom (shrunk to a speck inside the used one) never wins the min from outside.
    """
    worldid, i = wp.tid()
    p = site_xpos_in[worldid, foot_siteid[i]]
    ws = worldid % geom_size.shape[0]
    wa = worldid % geom_aabb.shape[0]
    best = float(1.0e10)  # noqa: UP018 (Warp: dynamic, not constant)
    for k in range(object_geomid.shape[0]):
        g = object_geomid[k]
        d = point_geom_distance(
            p,
            geom_type[g],
            geom_size[ws, g],
            geom_aabb[wa, g, 0],
            geom_aabb[wa, g, 1],
            geom_xpos_in[worldid, g],
            geom_xmat_in[worldid, g],
        )
        best = wp.min(best, d)
    dist_out[worldid, i] = best


# ---------------------------------------------------------------------------------------------
# Reward terms (unweighted), launch (nworld,).


@wp.kernel
def r_foot_obj(
    # In:
    sigma_fo: float,
    foot_dist_in: wp.array2d[float],
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """1/n sum_i exp(-d_i / sigma_fo), d_i from `foot_object_distance` (nworld, nfoot)."""
    worldid = wp.tid()
    nfoot = foot_dist_in.shape[1]
    total = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for i in range(nfoot):
        total += wp.exp(-foot_dist_in[worldid, i] / sigma_fo)
    terms_out[worldid, term_col] = total / float(nfoot)


@wp.kernel
def r_foot_contact(
    # Data in:
    site_xpos_in: wp.array2d[wp.vec3],
    # In:
    foot_siteid: wp.array[int],
    h_star: float,
    sigma_fh: float,
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """1/n sum_i exp(-[h_i - h_star]_+ / sigma_fh), h_i the world z of foot site i."""
    worldid = wp.tid()
    nfoot = foot_siteid.shape[0]
    total = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for i in range(nfoot):
        h = site_xpos_in[worldid, foot_siteid[i]][2]
        total += wp.exp(-wp.max(h - h_star, 0.0) / sigma_fh)
    terms_out[worldid, term_col] = total / float(nfoot)


@wp.kernel
def r_obj_tar(
    # Data in:
    qpos_in: wp.array2d[float],
    # In:
    object_qposadr: int,
    alpha: float,
    sigma_tn: float,
    sigma_tf: float,
    target_in: wp.array2d[float],
    d_task_in: wp.array[float],
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """alpha exp(-|p_obj - p_tar| / sigma_tn) + (1 - alpha) (1 + |p_obj - p_tar| / (d_task sigma_tf))^-1."""
    worldid = wp.tid()
    d = wp.length(target_delta_xy(qpos_in, target_in, worldid, object_qposadr))
    near = wp.exp(-d / sigma_tn)
    far = 1.0 / (1.0 + d / (d_task_in[worldid] * sigma_tf))
    terms_out[worldid, term_col] = alpha * near + (1.0 - alpha) * far


@wp.kernel
def r_obj_dir(
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    # In:
    object_qposadr: int,
    object_dofadr: int,
    sigma_2: float,
    use_phase_weights: int,
    target_in: wp.array2d[float],
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """(v_obj^xy . d_goal) lambda_push, d_goal the unit xy direction object -> target (0 at the target)."""
    worldid = wp.tid()
    delta = target_delta_xy(qpos_in, target_in, worldid, object_qposadr)
    n = wp.length(delta)
    val = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if n > 1.0e-6:
        v = wp.vec2(qvel_in[worldid, object_dofadr], qvel_in[worldid, object_dofadr + 1])
        val = wp.dot(v, delta) / n
    if use_phase_weights != 0:
        val *= lambda_push(wp.abs(target_yaw_error(qpos_in, target_in, worldid, object_qposadr)), sigma_2)
    terms_out[worldid, term_col] = val


@wp.kernel
def r_obj_yaw(
    # Data in:
    qpos_in: wp.array2d[float],
    # In:
    object_qposadr: int,
    sigma_theta: float,
    sigma_1: float,
    use_phase_weights: int,
    target_in: wp.array2d[float],
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """exp(-theta_z^2 / sigma_theta^2) lambda_turn."""
    worldid = wp.tid()
    theta_z = wp.abs(target_yaw_error(qpos_in, target_in, worldid, object_qposadr))
    val = wp.exp(-theta_z * theta_z / (sigma_theta * sigma_theta))
    if use_phase_weights != 0:
        val *= lambda_turn(theta_z, sigma_1)
    terms_out[worldid, term_col] = val


@wp.kernel
def r_obj_turn(
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    # In:
    object_qposadr: int,
    object_dofadr: int,
    sigma_e: float,
    sigma_1: float,
    use_phase_weights: int,
    target_in: wp.array2d[float],
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """ReLU(omega_z tanh(e_theta^s / sigma_e)) lambda_turn, omega_z the object's world-z angular velocity."""
    worldid = wp.tid()
    q = free_quat(qpos_in, worldid, object_qposadr)
    a = object_dofadr + 3
    w_local = wp.vec3(qvel_in[worldid, a], qvel_in[worldid, a + 1], qvel_in[worldid, a + 2])
    omega_z = quat_rotate(q, w_local)[2]
    e = target_yaw_error(qpos_in, target_in, worldid, object_qposadr)
    val = wp.max(omega_z * wp.tanh(e / sigma_e), 0.0)
    if use_phase_weights != 0:
        val *= lambda_turn(wp.abs(e), sigma_1)
    terms_out[worldid, term_col] = val


@wp.kernel
def r_obj_tilt(
    # Data in:
    qpos_in: wp.array2d[float],
    # In:
    object_qposadr: int,
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """|g_obj^xy|^2 of the unit gravity direction in the object frame."""
    worldid = wp.tid()
    g = projected_gravity(free_quat(qpos_in, worldid, object_qposadr))
    terms_out[worldid, term_col] = g[0] * g[0] + g[1] * g[1]


@wp.kernel
def r_termination(
    # In:
    success_in: wp.array[int],
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """I_finish: 1 where the step's success test passed (the env's `step_success`)."""
    worldid = wp.tid()
    val = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if success_in[worldid] != 0:
        val = 1.0
    terms_out[worldid, term_col] = val


@wp.kernel
def r_action_limits(
    # In:
    action_low: wp.array2d[float],
    action_high: wp.array2d[float],
    action_in: wp.array2d[float],
    term_col: int,
    # Out:
    terms_out: wp.array2d[float],
):
    """sum_j ([a_min_j - a_j]_+ + [a_j - a_max_j]_+), bounds indexed worldid % nbatch."""
    worldid = wp.tid()
    rl = worldid % action_low.shape[0]
    rh = worldid % action_high.shape[0]
    total = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for j in range(action_in.shape[1]):
        a = action_in[worldid, j]
        total += wp.max(action_low[rl, j] - a, 0.0) + wp.max(a - action_high[rh, j], 0.0)
    terms_out[worldid, term_col] = total
