"""Planner reward terms (HeLoM Table "Planner reward terms", section III-A.2), their sum, success and
termination.

Each `r_*` kernel writes its *unweighted* value into column `term_col` of `terms_out`
(nworld, nterms); `planner_reward_sum` forms reward = sum_k weight_k * dt_k * term_k, the same sum
per group of terms (`group_reward`, one column per critic) and adds the weighted values to
`episode_sum` (nworld, nterms), zeroed per world by `reset_planner_reward`.

Quantities (all world frame, flat ground at z = 0):
- object pose / velocity from its free joint: qpos (position, (w,x,y,z) quaternion), qvel[0:3]
  linear velocity of the body origin, qvel[3:6] angular velocity in the object frame;
- target (nworld, 3) = (x*, y*, yaw*); distances to the target are horizontal (xy), since the
  target height is not commanded;
- theta_z = |e_theta^s|, e_theta^s = wrap(yaw* - yaw_object) (ZYX yaw, kernels.geometry);
- lambda_turn = clip(theta_z / sigma_1, 0, 1), lambda_push = exp(-(theta_z / sigma_2)^2); both 1
  when the phase weights are switched off (ablation "w/o lambda_turn & lambda_push");
- d_i: distance from front-foot site i to the nearest object geom surface (0 inside,
  kernels.geometry), from site_xpos / geom_xpos / geom_xmat of the same kinematics pass;
- h_i: world z of front-foot site i (height above the flat ground);
- d_task: the object-target distance at the episode start, stored per world by the reset kernel.

Note on r_obj_yaw = exp(-theta_z^2 / sigma_theta^2) lambda_turn (as in the table): lambda_turn is 0
at theta_z = 0, so the product peaks at theta_z = min(sigma_theta / sqrt(2), sigma_1) rather than
at zero error. Our sigma_theta = 0.1 rad puts that peak at 4.05 deg, inside the 5 deg success band,
where the terminal reward takes over.

The terminal reward: the table gives r_termination = I_finish with weight 10 dt, the text says "a
fixed terminal reward of +10.0". We implement the table by default (w_termination = 10, multiplied
by dt); `termination_times_dt=False` gives the text's +10.
"""

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
import torch
import warp as wp

from kernels.geometry import object_tilt, object_yaw, point_geom_distance, yaw_error
from kernels.math import free_quat, projected_gravity, quat_rotate
from kernels.rewards import r_action_rate

wp.set_module_options({"enable_backward": False})

PLANNER_REWARD_TERMS: tuple[str, ...] = (
    "r_foot_obj",
    "r_foot_contact",
    "r_obj_tar",
    "r_obj_dir",
    "r_obj_yaw",
    "r_obj_turn",
    "r_obj_tilt",
    "r_termination",
    "r_action_rate",
    "r_action_limits",
)
"""Column order of the `terms` and `episode_sum` buffers (the table's order)."""


@dataclasses.dataclass(frozen=True)
class PlannerRewardConfig:
    """Weights (table, multiplied by `dt` in the sum), sigmas and ablation switches."""

    dt: float = 0.02
    """Planner control period (s); every weight is multiplied by it (table: "dt = 0.02")."""
    w_foot_obj: float = 1.0
    """Weight of r_foot_obj (table: 1 dt)."""
    w_foot_contact: float = 0.8
    """Weight of r_foot_contact (table: 0.8 dt)."""
    w_obj_tar: float = 3.0
    """Weight of r_obj_tar (table: 3 dt)."""
    w_obj_dir: float = 1.5
    """Weight of r_obj_dir (table: 1.5 dt)."""
    w_obj_yaw: float = 1.0
    """Weight of r_obj_yaw (table: 1 dt)."""
    w_obj_turn: float = 0.4
    """Weight of r_obj_turn (table: 0.4 dt)."""
    w_obj_tilt: float = -10.0
    """Weight of r_obj_tilt (table: -10 dt)."""
    w_termination: float = 10.0
    """Weight of r_termination (table: 10 dt; the text says +10.0, see `termination_times_dt`)."""
    w_action_rate: float = -0.5
    """Weight of r_action_rate (table: -0.5 dt)."""
    w_action_limits: float = -1.0
    """Weight of r_action_limits (table: -1 dt)."""
    termination_times_dt: bool = True
    """True: terminal reward w_termination * dt (the table); False: w_termination (the text's +10)."""
    sigma_1: float = 0.5
    """lambda_turn = clip(theta_z / sigma_1, 0, 1) (paper: 0.5 rad)."""
    sigma_2: float = 0.8
    """lambda_push = exp(-(theta_z / sigma_2)^2) (paper: 0.8 rad)."""
    sigma_fo: float = 0.3
    """Our choice (paper silent): r_foot_obj = mean_i exp(-d_i / sigma_fo), m; ~3.6 % left at 1 m."""
    sigma_fh: float = 0.05
    """Our choice (paper silent): r_foot_contact = mean_i exp(-[h_i - h_star]_+ / sigma_fh), m."""
    h_star: float = 0.15
    """Our choice (paper silent): foot height (m) below which r_foot_contact is 1 (lower ~1/3 of the
    0.45-0.6 m tall objects)."""
    alpha: float = 0.5
    """Our choice (paper silent): mix of the near (exp) and far (hyperbolic) parts of r_obj_tar."""
    sigma_tn: float = 0.2
    """Our choice (paper silent): near part exp(-|p_obj - p_tar| / sigma_tn), m."""
    sigma_tf: float = 0.5
    """Our choice (paper silent): far part (1 + |p_obj - p_tar| / (d_task sigma_tf))^-1 (1/3 at the
    start distance)."""
    d_task_min: float = 0.1
    """Our choice: floor (m) of the stored initial distance d_task, so a target spawned on the object
    does not divide by ~0."""
    sigma_theta: float = 0.1
    """Our choice (paper silent): r_obj_yaw = exp(-theta_z^2 / sigma_theta^2) lambda_turn, rad (small,
    as r_obj_turn is there for large errors; peak of the product at 4.05 deg, module doc)."""
    sigma_e: float = 0.3
    """Our choice (paper silent): r_obj_turn = ReLU(omega_z tanh(e_theta^s / sigma_e)) lambda_turn, rad."""
    use_turn_reward: bool = True
    """False removes r_obj_turn (its column stays 0): the paper's "w/o Key reward" ablation."""
    use_phase_weights: bool = True
    """False sets lambda_turn = lambda_push = 1: the paper's "w/o lambda_turn & lambda_push" ablation."""

    def weights(self) -> np.ndarray:
        """Weights in PLANNER_REWARD_TERMS order without dt (r_obj_turn 0 when use_turn_reward is off)."""
        w = np.array([getattr(self, "w_" + name[2:]) for name in PLANNER_REWARD_TERMS], dtype=np.float32)
        if not self.use_turn_reward:
            w[PLANNER_REWARD_TERMS.index("r_obj_turn")] = 0.0
        return w

    def term_dt(self) -> np.ndarray:
        """Per-term dt factor: dt everywhere, 1 for r_termination when termination_times_dt is off."""
        f = np.full(len(PLANNER_REWARD_TERMS), self.dt, dtype=np.float32)
        if not self.termination_times_dt:
            f[PLANNER_REWARD_TERMS.index("r_termination")] = 1.0
        return f


@dataclasses.dataclass(frozen=True)
class PlannerTerminationConfig:
    """Success, reset and timeout thresholds (paper III-A.2 and IV-A)."""

    dt: float = 0.02
    """Planner control period (s): episode time = episode_step * dt."""
    success_dist: float = 0.05
    """Success needs the horizontal object-target distance < this (m)."""
    success_yaw: float = math.radians(5.0)
    """... and theta_z < this (rad; 5 deg)."""
    max_tilt: float = math.radians(40.0)
    """Reset (failure) when the object's tilt from upright exceeds this (rad; 40 deg)."""
    episode_length_s: float = 25.0
    """Failure (timeout) when the episode reaches this time (s) without success."""

    @property
    def max_episode_steps(self) -> int:
        """Control steps of one episode: round(episode_length_s / dt) (1250)."""
        return int(round(self.episode_length_s / self.dt))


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
def _target_delta_xy(qpos: wp.array2d[float], target: wp.array2d[float], worldid: int, adr: int) -> wp.vec2:
    """p_tar - p_obj in the world xy plane."""
    return wp.vec2(target[worldid, 0] - qpos[worldid, adr], target[worldid, 1] - qpos[worldid, adr + 1])


@wp.func
def _yaw_err(qpos: wp.array2d[float], target: wp.array2d[float], worldid: int, adr: int) -> float:
    """e_theta^s = wrap(yaw* - yaw_object)."""
    return yaw_error(target[worldid, 2], object_yaw(free_quat(qpos, worldid, adr)))


# ---------------------------------------------------------------------------------------------
# Reward terms (unweighted), launch (nworld,) unless noted.


@wp.kernel
def foot_object_distance(
    # Model:
    foot_siteid: wp.array[int],
    object_geomid: wp.array[int],
    geom_type: wp.array[int],
    geom_size: wp.array2d[wp.vec3],
    geom_aabb: wp.array3d[wp.vec3],
    # Data in:
    site_xpos_in: wp.array2d[wp.vec3],
    geom_xpos_in: wp.array2d[wp.vec3],
    geom_xmat_in: wp.array2d[wp.mat33],
    # Data out:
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


@wp.kernel
def r_foot_obj(
    # Model:
    sigma_fo: float,
    term_col: int,
    # Data in:
    foot_dist_in: wp.array2d[float],
    # Data out:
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
    # Model:
    foot_siteid: wp.array[int],
    h_star: float,
    sigma_fh: float,
    term_col: int,
    # Data in:
    site_xpos_in: wp.array2d[wp.vec3],
    # Data out:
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
    # Model:
    object_qposadr: int,
    alpha: float,
    sigma_tn: float,
    sigma_tf: float,
    term_col: int,
    # Data in:
    qpos_in: wp.array2d[float],
    target_in: wp.array2d[float],
    d_task_in: wp.array[float],
    # Data out:
    terms_out: wp.array2d[float],
):
    """alpha exp(-|p_obj - p_tar| / sigma_tn) + (1 - alpha) (1 + |p_obj - p_tar| / (d_task sigma_tf))^-1."""
    worldid = wp.tid()
    d = wp.length(_target_delta_xy(qpos_in, target_in, worldid, object_qposadr))
    near = wp.exp(-d / sigma_tn)
    far = 1.0 / (1.0 + d / (d_task_in[worldid] * sigma_tf))
    terms_out[worldid, term_col] = alpha * near + (1.0 - alpha) * far


@wp.kernel
def r_obj_dir(
    # Model:
    object_qposadr: int,
    object_dofadr: int,
    sigma_2: float,
    use_phase_weights: int,
    term_col: int,
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    target_in: wp.array2d[float],
    # Data out:
    terms_out: wp.array2d[float],
):
    """(v_obj^xy . d_goal) lambda_push, d_goal the unit xy direction object -> target (0 at the target)."""
    worldid = wp.tid()
    delta = _target_delta_xy(qpos_in, target_in, worldid, object_qposadr)
    n = wp.length(delta)
    val = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if n > 1.0e-6:
        v = wp.vec2(qvel_in[worldid, object_dofadr], qvel_in[worldid, object_dofadr + 1])
        val = wp.dot(v, delta) / n
    if use_phase_weights != 0:
        val *= lambda_push(wp.abs(_yaw_err(qpos_in, target_in, worldid, object_qposadr)), sigma_2)
    terms_out[worldid, term_col] = val


@wp.kernel
def r_obj_yaw(
    # Model:
    object_qposadr: int,
    sigma_theta: float,
    sigma_1: float,
    use_phase_weights: int,
    term_col: int,
    # Data in:
    qpos_in: wp.array2d[float],
    target_in: wp.array2d[float],
    # Data out:
    terms_out: wp.array2d[float],
):
    """exp(-theta_z^2 / sigma_theta^2) lambda_turn."""
    worldid = wp.tid()
    theta_z = wp.abs(_yaw_err(qpos_in, target_in, worldid, object_qposadr))
    val = wp.exp(-theta_z * theta_z / (sigma_theta * sigma_theta))
    if use_phase_weights != 0:
        val *= lambda_turn(theta_z, sigma_1)
    terms_out[worldid, term_col] = val


@wp.kernel
def r_obj_turn(
    # Model:
    object_qposadr: int,
    object_dofadr: int,
    sigma_e: float,
    sigma_1: float,
    use_phase_weights: int,
    term_col: int,
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    target_in: wp.array2d[float],
    # Data out:
    terms_out: wp.array2d[float],
):
    """ReLU(omega_z tanh(e_theta^s / sigma_e)) lambda_turn, omega_z the object's world-z angular velocity."""
    worldid = wp.tid()
    q = free_quat(qpos_in, worldid, object_qposadr)
    a = object_dofadr + 3
    w_local = wp.vec3(qvel_in[worldid, a], qvel_in[worldid, a + 1], qvel_in[worldid, a + 2])
    omega_z = quat_rotate(q, w_local)[2]
    e = _yaw_err(qpos_in, target_in, worldid, object_qposadr)
    val = wp.max(omega_z * wp.tanh(e / sigma_e), 0.0)
    if use_phase_weights != 0:
        val *= lambda_turn(wp.abs(e), sigma_1)
    terms_out[worldid, term_col] = val


@wp.kernel
def r_obj_tilt(
    # Model:
    object_qposadr: int,
    term_col: int,
    # Data in:
    qpos_in: wp.array2d[float],
    # Data out:
    terms_out: wp.array2d[float],
):
    """|g_obj^xy|^2 of the unit gravity direction in the object frame."""
    worldid = wp.tid()
    g = projected_gravity(free_quat(qpos_in, worldid, object_qposadr))
    terms_out[worldid, term_col] = g[0] * g[0] + g[1] * g[1]


@wp.kernel
def r_termination(
    # Model:
    term_col: int,
    # Data in:
    success_in: wp.array[int],
    # Data out:
    terms_out: wp.array2d[float],
):
    """I_finish: 1 where the success test of `planner_termination` passed this step."""
    worldid = wp.tid()
    val = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if success_in[worldid] != 0:
        val = 1.0
    terms_out[worldid, term_col] = val


@wp.kernel
def r_action_limits(
    # Model:
    action_low: wp.array2d[float],
    action_high: wp.array2d[float],
    term_col: int,
    # Data in:
    action_in: wp.array2d[float],
    # Data out:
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


# ---------------------------------------------------------------------------------------------
# Sum, reset, success / termination.


@wp.kernel
def planner_reward_sum(
    # Model:
    weight: wp.array[float],
    term_dt: wp.array[float],
    term_group: wp.array[int],
    # Data in:
    terms_in: wp.array2d[float],
    # Data out:
    reward_out: wp.array[float],
    group_reward_out: wp.array2d[float],
    episode_sum_out: wp.array2d[float],
):
    """The one planner-reward sum, launch (nworld,): with r_k = weight_k * dt_k * term_k,
    reward = sum_k r_k, group_reward[:, g] = sum of the r_k of the terms with term_group g (one
    column per critic; a term of group -1 counts in the total only) and episode_sum += r_k."""
    worldid = wp.tid()
    for g in range(group_reward_out.shape[1]):
        group_reward_out[worldid, g] = 0.0
    total = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for k in range(terms_in.shape[1]):
        r = weight[k] * term_dt[k] * terms_in[worldid, k]
        episode_sum_out[worldid, k] = episode_sum_out[worldid, k] + r
        total += r
        g = term_group[k]
        if g >= 0:
            group_reward_out[worldid, g] = group_reward_out[worldid, g] + r
    reward_out[worldid] = total


@wp.kernel
def reset_planner_reward(
    # Model:
    object_qposadr: int,
    d_task_min: float,
    # Data in:
    reset_in: wp.array[int],
    qpos_in: wp.array2d[float],
    target_in: wp.array2d[float],
    # Data out:
    episode_sum_out: wp.array2d[float],
    d_task_out: wp.array[float],
):
    """Where reset_in != 0: zero the episode sums, d_task = max(|p_obj - p_tar|_xy, d_task_min).

    Launch (nworld,) after the reset wrote the new object pose and target.
    """
    worldid = wp.tid()
    if reset_in[worldid] == 0:
        return
    for k in range(episode_sum_out.shape[1]):
        episode_sum_out[worldid, k] = 0.0
    d = wp.length(_target_delta_xy(qpos_in, target_in, worldid, object_qposadr))
    d_task_out[worldid] = wp.max(d, d_task_min)


@wp.kernel
def planner_termination(
    # Model:
    object_qposadr: int,
    success_dist: float,
    success_yaw: float,
    max_tilt: float,
    max_episode_steps: int,
    dt: float,
    # Data in:
    qpos_in: wp.array2d[float],
    target_in: wp.array2d[float],
    episode_step_in: wp.array[int],
    # Data out:
    success_out: wp.array[int],
    tilt_out: wp.array[int],
    timeout_out: wp.array[int],
    done_out: wp.array[int],
    success_time_out: wp.array[float],
):
    """Success / failure of the push task, launch (nworld,).

    tilt:    object tilt from upright > max_tilt (reset, failure);
    success: |p_obj - p_tar|_xy < success_dist and theta_z < success_yaw, and not tilt;
    timeout: episode_step >= max_episode_steps without success (failure; the learner bootstraps);
    done = success | tilt | timeout; success_time = episode_step * dt where success, else -1.
    episode_step counts the control steps taken in the episode, including the current one.
    """
    worldid = wp.tid()
    q = free_quat(qpos_in, worldid, object_qposadr)
    d = wp.length(_target_delta_xy(qpos_in, target_in, worldid, object_qposadr))
    theta_z = wp.abs(_yaw_err(qpos_in, target_in, worldid, object_qposadr))
    step = episode_step_in[worldid]
    tilt = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if object_tilt(q) > max_tilt:
        tilt = 1
    success = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if d < success_dist and theta_z < success_yaw and tilt == 0:
        success = 1
    timeout = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if success == 0 and step >= max_episode_steps:
        timeout = 1
    success_out[worldid] = success
    tilt_out[worldid] = tilt
    timeout_out[worldid] = timeout
    done_out[worldid] = wp.max(success, wp.max(tilt, timeout))
    t = float(-1.0)  # noqa: UP018 (Warp: dynamic, not constant)
    if success != 0:
        t = float(step) * dt
    success_time_out[worldid] = t


# ---------------------------------------------------------------------------------------------
# Host side.


def _index_array(owner: str, name: str, values: Sequence[int] | np.ndarray, device) -> wp.array:
    arr = np.asarray(values)
    if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer) or (arr < 0).any():
        raise ValueError(
            f"kernels/planner_rewards.py {owner}: {name} must be a non-empty 1-D array of "
            f"non-negative ints, got {arr!r}"
        )
    return wp.array(arr.astype(np.int32), dtype=int, device=device)


def _check_shape(owner: str, name: str, arr: wp.array, shape: tuple[int, ...]) -> None:
    if tuple(arr.shape) != shape:
        raise ValueError(
            f"kernels/planner_rewards.py {owner}: {name} must have shape {shape}, got {arr.shape}"
        )


class PlannerReward:
    """Owns `terms` (nworld, 10), `reward` (nworld,), `group_reward` (nworld, ngroup), `episode_sum`
    (nworld, 10), `d_task` (nworld,) and `foot_dist` (nworld, nfoot), each with a `*_torch` view.
    Columns follow PLANNER_REWARD_TERMS; `term_group` (10,) gives each term's column of
    `group_reward` (default: one group, the total).

    Per control step: `PlannerTermination.compute` (success), then `compute`, read the episode sums
    for logging, then `reset(mask, qpos, target)` for the worlds that were reset (after their new
    object pose and target are written). `foot_siteid` are the front-foot sites (left first),
    `object_geomid` all geoms of the object body; `action_low` / `action_high` are (nact,) or
    (nbatch, nact) bounds of the Planner action (the Controller's command ranges).
    """

    def __init__(
        self,
        nworld: int,
        cfg: PlannerRewardConfig,
        *,
        object_qposadr: int,
        object_dofadr: int,
        foot_siteid: Sequence[int] | np.ndarray,
        object_geomid: Sequence[int] | np.ndarray,
        action_low: np.ndarray,
        action_high: np.ndarray,
        term_group: Sequence[int] | np.ndarray | None = None,
        device: wp.DeviceLike = None,
    ) -> None:
        owner = "PlannerReward"
        self.device = wp.get_device(device)
        self.nworld = nworld
        self.cfg = cfg
        self.object_qposadr = int(object_qposadr)
        self.object_dofadr = int(object_dofadr)
        self.foot_siteid = _index_array(owner, "foot_siteid", foot_siteid, self.device)
        self.object_geomid = _index_array(owner, "object_geomid", object_geomid, self.device)
        self.nfoot = self.foot_siteid.shape[0]
        lo = np.atleast_2d(np.asarray(action_low, np.float32))
        hi = np.atleast_2d(np.asarray(action_high, np.float32))
        if lo.ndim != 2 or lo.shape != hi.shape or (lo > hi).any():
            raise ValueError(
                f"kernels/planner_rewards.py {owner}: action_low / action_high must be equal-shape "
                f"(nact,) or (nbatch, nact) arrays with low <= high, got {np.shape(action_low)} and "
                f"{np.shape(action_high)}"
            )
        self.nact = lo.shape[1]
        self.action_low = wp.array(lo, dtype=float, device=self.device)
        self.action_high = wp.array(hi, dtype=float, device=self.device)
        self.weight = wp.array(cfg.weights(), dtype=float, device=self.device)
        self.term_dt = wp.array(cfg.term_dt(), dtype=float, device=self.device)
        nterm = len(PLANNER_REWARD_TERMS)
        group = np.zeros(nterm, np.int32) if term_group is None else np.asarray(term_group)
        if group.shape != (nterm,) or not np.issubdtype(group.dtype, np.integer) or (group < -1).any():
            raise ValueError(
                f"kernels/planner_rewards.py {owner}: term_group must be ({nterm},) ints >= -1 (one per "
                f"term of PLANNER_REWARD_TERMS, -1 = in no group), got {term_group!r}"
            )
        self.ngroup = int(group.max()) + 1 if (group >= 0).any() else 1
        self.term_group = wp.array(group.astype(np.int32), dtype=int, device=self.device)

        self.terms = wp.zeros((nworld, nterm), dtype=float, device=self.device)
        self.reward = wp.zeros(nworld, dtype=float, device=self.device)
        self.group_reward = wp.zeros((nworld, self.ngroup), dtype=float, device=self.device)
        self.episode_sum = wp.zeros((nworld, nterm), dtype=float, device=self.device)
        self.d_task = wp.full(nworld, cfg.d_task_min, dtype=float, device=self.device)
        self.foot_dist = wp.zeros((nworld, self.nfoot), dtype=float, device=self.device)
        self.terms_torch: torch.Tensor = wp.to_torch(self.terms)
        self.reward_torch: torch.Tensor = wp.to_torch(self.reward)
        self.group_reward_torch: torch.Tensor = wp.to_torch(self.group_reward)
        self.episode_sum_torch: torch.Tensor = wp.to_torch(self.episode_sum)
        self.d_task_torch: torch.Tensor = wp.to_torch(self.d_task)
        self.foot_dist_torch: torch.Tensor = wp.to_torch(self.foot_dist)

    def compute(
        self,
        m,
        d,
        target: wp.array,
        action: wp.array,
        last_action: wp.array,
        success: wp.array,
    ) -> None:
        """Every term, the weighted reward (total and per group) and the episode sums (once per step).

        Reads mujoco_warp Model `m` (geom_type, geom_size, geom_aabb) and Data `d` (qpos, qvel,
        site_xpos, geom_xpos, geom_xmat); `target` (nworld, 3) world x*, y*, yaw*; `action` /
        `last_action` (nworld, nact) a_t^p, a_{t-1}^p; `success` (nworld,) int from PlannerTermination.
        """
        owner = "PlannerReward"
        _check_shape(owner, "target", target, (self.nworld, 3))
        _check_shape(owner, "action", action, (self.nworld, self.nact))
        _check_shape(owner, "last_action", last_action, (self.nworld, self.nact))
        _check_shape(owner, "success", success, (self.nworld,))
        cfg, n, dev = self.cfg, self.nworld, self.device
        col = {name: k for k, name in enumerate(PLANNER_REWARD_TERMS)}
        oq, od = self.object_qposadr, self.object_dofadr
        phase = int(cfg.use_phase_weights)
        wp.launch(
            foot_object_distance,
            dim=(n, self.nfoot),
            inputs=[
                self.foot_siteid,
                self.object_geomid,
                m.geom_type,
                m.geom_size,
                m.geom_aabb,
                d.site_xpos,
                d.geom_xpos,
                d.geom_xmat,
            ],
            outputs=[self.foot_dist],
            device=dev,
        )
        launches = [
            (r_foot_obj, [cfg.sigma_fo, col["r_foot_obj"], self.foot_dist]),
            (
                r_foot_contact,
                [self.foot_siteid, cfg.h_star, cfg.sigma_fh, col["r_foot_contact"], d.site_xpos],
            ),
            (
                r_obj_tar,
                [oq, cfg.alpha, cfg.sigma_tn, cfg.sigma_tf, col["r_obj_tar"], d.qpos, target, self.d_task],
            ),
            (r_obj_dir, [oq, od, cfg.sigma_2, phase, col["r_obj_dir"], d.qpos, d.qvel, target]),
            (r_obj_yaw, [oq, cfg.sigma_theta, cfg.sigma_1, phase, col["r_obj_yaw"], d.qpos, target]),
            (r_obj_tilt, [oq, col["r_obj_tilt"], d.qpos]),
            (r_termination, [col["r_termination"], success]),
            (r_action_rate, [col["r_action_rate"], action, last_action]),
            (
                r_action_limits,
                [self.action_low, self.action_high, col["r_action_limits"], action],
            ),
        ]
        if cfg.use_turn_reward:
            launches.append(
                (
                    r_obj_turn,
                    [oq, od, cfg.sigma_e, cfg.sigma_1, phase, col["r_obj_turn"], d.qpos, d.qvel, target],
                )
            )
        for kernel, inputs in launches:
            wp.launch(kernel, dim=n, inputs=inputs, outputs=[self.terms], device=dev)
        wp.launch(
            planner_reward_sum,
            dim=n,
            inputs=[self.weight, self.term_dt, self.term_group, self.terms],
            outputs=[self.reward, self.group_reward, self.episode_sum],
            device=dev,
        )

    def reset(self, reset_mask: wp.array, qpos: wp.array, target: wp.array) -> None:
        """Zeroes episode sums and stores d_task (from the post-reset object pose and target)."""
        _check_shape("PlannerReward", "target", target, (self.nworld, 3))
        wp.launch(
            reset_planner_reward,
            dim=self.nworld,
            inputs=[self.object_qposadr, self.cfg.d_task_min, reset_mask, qpos, target],
            outputs=[self.episode_sum, self.d_task],
            device=self.device,
        )


class PlannerTermination:
    """Owns `success`, `tilt`, `timeout`, `done` (nworld,) int and `success_time` (nworld,) float
    buffers (with `*_torch` views) written by `planner_termination`."""

    def __init__(
        self,
        nworld: int,
        cfg: PlannerTerminationConfig,
        *,
        object_qposadr: int,
        device: wp.DeviceLike = None,
    ) -> None:
        self.device = wp.get_device(device)
        self.nworld = nworld
        self.cfg = cfg
        self.object_qposadr = int(object_qposadr)
        self.success = wp.zeros(nworld, dtype=int, device=self.device)
        self.tilt = wp.zeros(nworld, dtype=int, device=self.device)
        self.timeout = wp.zeros(nworld, dtype=int, device=self.device)
        self.done = wp.zeros(nworld, dtype=int, device=self.device)
        self.success_time = wp.full(nworld, -1.0, dtype=float, device=self.device)
        self.success_torch: torch.Tensor = wp.to_torch(self.success)
        self.tilt_torch: torch.Tensor = wp.to_torch(self.tilt)
        self.timeout_torch: torch.Tensor = wp.to_torch(self.timeout)
        self.done_torch: torch.Tensor = wp.to_torch(self.done)
        self.success_time_torch: torch.Tensor = wp.to_torch(self.success_time)

    def compute(self, qpos: wp.array, target: wp.array, episode_step: wp.array) -> None:
        """Writes the flags from the object pose, `target` (nworld, 3) and the step counter (nworld,) int."""
        _check_shape("PlannerTermination", "target", target, (self.nworld, 3))
        c = self.cfg
        wp.launch(
            planner_termination,
            dim=self.nworld,
            inputs=[
                self.object_qposadr,
                c.success_dist,
                c.success_yaw,
                c.max_tilt,
                c.max_episode_steps,
                c.dt,
                qpos,
                target,
                episode_step,
            ],
            outputs=[self.success, self.tilt, self.timeout, self.done, self.success_time],
            device=self.device,
        )
