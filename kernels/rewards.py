"""Controller reward terms of HeLoM Table III, their weighted sum, and episode termination.

Each `r_*` kernel writes its *unweighted* value into column `term_col` of `terms_out`
(nworld, nterms); `reward_sum` then forms reward = sum_k weight_k * dt * term_k and accumulates the
same weighted values into `episode_sum` (nworld, nterms), which `reset_reward_state` zeroes per world.

Frames: base linear velocity and angular velocity are expressed in the *base* frame (as in
legged_gym / DreamWaQ, whose velocity commands are base-frame commands), so r_tracking_xy compares
the command with the base-frame planar velocity and r_velocity_penalty penalizes the base-frame
vertical velocity; foot positions and their targets are in the base frame as well.
"""

import dataclasses
from collections.abc import Sequence

import numpy as np
import torch
import warp as wp

from kernels.math import free_quat, projected_gravity, quat_rotate_inv

wp.set_module_options({"enable_backward": False})

REWARD_TERMS: tuple[str, ...] = (
    "r_tracking_xy",
    "r_tracking_z",
    "r_tracking_p",
    "r_leg_lift",
    "r_joint_deviation",
    "r_joint_acc",
    "r_torque",
    "r_action_rate",
    "r_velocity_penalty",
    "r_orientation",
)
"""Column order of the `terms` and `episode_sum` buffers."""


@dataclasses.dataclass(frozen=True)
class ControllerRewardConfig:
    """Weights (Table III, multiplied by `dt` in `reward_sum`) and kernel constants."""

    dt: float = 0.02
    """Control period (s): reward weights are weight * dt, and r_joint_acc differentiates over dt."""
    w_tracking_xy: float = 2.0
    """Weight of r_tracking_xy (Table III: 2 dt)."""
    w_tracking_z: float = 1.0
    """Weight of r_tracking_z (Table III: 1 dt)."""
    w_tracking_p: float = 2.0
    """Weight of r_tracking_p (Table III: 2 dt)."""
    w_leg_lift: float = 0.5
    """Weight of r_leg_lift (Table III: 0.5 dt)."""
    w_joint_deviation: float = -0.3
    """Weight of r_joint_deviation (Table III: -0.3 dt)."""
    w_joint_acc: float = -2.5e-7
    """Weight of r_joint_acc (Table III: -2.5e-7 dt)."""
    w_torque: float = -1e-5
    """Weight of r_torque (Table III: -1e-5 dt)."""
    w_action_rate: float = -0.03
    """Weight of r_action_rate (Table III: -0.03 dt)."""
    w_velocity_penalty: float = -2.0
    """Weight of r_velocity_penalty (Table III: -2 dt)."""
    w_orientation: float = -20.0
    """Weight of r_orientation (Table III: -20 dt)."""
    sigma_xy: float = 0.25
    """Our choice (paper silent): r_tracking_xy = exp(-|v_cmd_xy - v_xy|^2 / sigma_xy), (m/s)^2."""
    sigma_z: float = 0.25
    """Our choice (paper silent): r_tracking_z = exp(-(w_cmd_z - w_z)^2 / sigma_z), (rad/s)^2."""
    sigma_p: float = 0.005
    """Our choice (paper silent): r_tracking_p = sum_i exp(-|p_cmd_i - p_i|^2 / sigma_p), m^2."""
    f_lift: float = 1.0
    """Our choice (paper silent): a commanded foot counts as lifted when its touch force < f_lift (N)."""
    only_positive: bool = False
    """Clip the summed step reward at 0 (legged_gym option; the paper does not say, so off)."""

    def weights(self) -> np.ndarray:
        """Weights in REWARD_TERMS order (without the dt factor)."""
        return np.array([getattr(self, "w_" + name[2:]) for name in REWARD_TERMS], dtype=np.float32)


@dataclasses.dataclass(frozen=True)
class TerminationConfig:
    """Episode termination thresholds (paper silent on all three: our choices)."""

    min_base_height: float = 0.1
    """Done when the free-joint height drops below this (m)."""
    max_gravity_xy: float = 0.8
    """Done when |g_xy| of the projected gravity exceeds this (sin of the tilt, 0.8 ~ 53 deg)."""
    max_episode_steps: int = 1000
    """Timeout after this many control steps (1000 * 0.02 s = 20 s, legged_gym's default)."""


# ---------------------------------------------------------------------------------------------
# Reward terms (unweighted), launch (nworld,).


@wp.func
def _base_lin_vel(
    qpos: wp.array2d[float], qvel: wp.array2d[float], worldid: int, qadr: int, dadr: int
) -> wp.vec3:
    v_world = wp.vec3(qvel[worldid, dadr], qvel[worldid, dadr + 1], qvel[worldid, dadr + 2])
    return quat_rotate_inv(free_quat(qpos, worldid, qadr), v_world)


@wp.kernel
def r_tracking_xy(
    # Model:
    base_qposadr: int,
    base_dofadr: int,
    cmd_vel_adr: int,
    sigma_xy: float,
    term_col: int,
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    command_in: wp.array2d[float],
    # Data out:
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
    # Model:
    base_dofadr: int,
    cmd_yaw_adr: int,
    sigma_z: float,
    term_col: int,
    # Data in:
    qvel_in: wp.array2d[float],
    command_in: wp.array2d[float],
    # Data out:
    terms_out: wp.array2d[float],
):
    """exp(-(w_cmd_z - w_z)^2 / sigma_z), w_z the base-frame yaw rate; w_cmd_z = command[cmd_yaw_adr]."""
    worldid = wp.tid()
    e = command_in[worldid, cmd_yaw_adr] - qvel_in[worldid, base_dofadr + 5]
    terms_out[worldid, term_col] = wp.exp(-e * e / sigma_z)


@wp.kernel
def r_tracking_p(
    # Model:
    tracked_foot: wp.array[int],
    cmd_foot_adr: int,
    sigma_p: float,
    term_col: int,
    # Data in:
    foot_pos_in: wp.array2d[wp.vec3],
    command_in: wp.array2d[float],
    # Data out:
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
    # Model:
    lift_touch_adr: wp.array[int],
    f_lift: float,
    term_col: int,
    # Data in:
    sensordata_in: wp.array2d[float],
    # Data out:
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
    # Model:
    joint_qposadr: wp.array[int],
    default_joint_pos: wp.array2d[float],
    joint_weight: wp.array[float],
    term_col: int,
    # Data in:
    qpos_in: wp.array2d[float],
    # Data out:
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
    # Model:
    joint_dofadr: wp.array[int],
    dt: float,
    term_col: int,
    # Data in:
    qvel_in: wp.array2d[float],
    # Data out:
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
    # Model:
    actuator_id: wp.array[int],
    term_col: int,
    # Data in:
    actuator_force_in: wp.array2d[float],
    # Data out:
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
    # Model:
    term_col: int,
    # Data in:
    action_in: wp.array2d[float],
    last_action_in: wp.array2d[float],
    # Data out:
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
    # Model:
    base_qposadr: int,
    base_dofadr: int,
    term_col: int,
    # Data in:
    qpos_in: wp.array2d[float],
    qvel_in: wp.array2d[float],
    # Data out:
    terms_out: wp.array2d[float],
):
    """v_z^2, v_z the base-frame vertical linear velocity."""
    worldid = wp.tid()
    v = _base_lin_vel(qpos_in, qvel_in, worldid, base_qposadr, base_dofadr)
    terms_out[worldid, term_col] = v[2] * v[2]


@wp.kernel
def r_orientation(
    # Model:
    base_qposadr: int,
    term_col: int,
    # Data in:
    qpos_in: wp.array2d[float],
    # Data out:
    terms_out: wp.array2d[float],
):
    """|g_xy|^2 of the base-frame unit gravity direction."""
    worldid = wp.tid()
    g = projected_gravity(free_quat(qpos_in, worldid, base_qposadr))
    terms_out[worldid, term_col] = g[0] * g[0] + g[1] * g[1]


# ---------------------------------------------------------------------------------------------
# Sum, reset, termination.


@wp.kernel
def reward_sum(
    # Model:
    weight: wp.array[float],
    dt: float,
    only_positive: int,
    # Data in:
    terms_in: wp.array2d[float],
    # Data out:
    reward_out: wp.array[float],
    episode_sum_out: wp.array2d[float],
):
    """reward = sum_k weight_k * dt * term_k (clipped at 0 if only_positive); episode_sum += each one.

    Launch (nworld,). The episode sums hold the weighted (unclipped) per-term contributions.
    """
    worldid = wp.tid()
    total = float(0.0)  # noqa: UP018 (Warp: dynamic, not constant)
    for k in range(terms_in.shape[1]):
        r = weight[k] * dt * terms_in[worldid, k]
        episode_sum_out[worldid, k] = episode_sum_out[worldid, k] + r
        total += r
    if only_positive != 0:
        total = wp.max(total, 0.0)
    reward_out[worldid] = total


@wp.kernel
def reset_reward_state(
    # Model:
    joint_dofadr: wp.array[int],
    # Data in:
    reset_in: wp.array[int],
    qvel_in: wp.array2d[float],
    # Data out:
    episode_sum_out: wp.array2d[float],
    prev_qvel_out: wp.array2d[float],
):
    """For worlds with reset_in != 0: zero the episode sums, prev_qvel = current (post-reset) qvel."""
    worldid = wp.tid()
    if reset_in[worldid] == 0:
        return
    for k in range(episode_sum_out.shape[1]):
        episode_sum_out[worldid, k] = 0.0
    for j in range(joint_dofadr.shape[0]):
        prev_qvel_out[worldid, j] = qvel_in[worldid, joint_dofadr[j]]


@wp.kernel
def termination(
    # Model:
    base_qposadr: int,
    min_base_height: float,
    max_gravity_xy: float,
    max_episode_steps: int,
    # Data in:
    qpos_in: wp.array2d[float],
    episode_step_in: wp.array[int],
    # Data out:
    done_out: wp.array[int],
    timeout_out: wp.array[int],
):
    """done = base too low | |g_xy| > max_gravity_xy | timeout; timeout = episode_step >= max steps.

    Launch (nworld,). `done` includes timeouts; `timeout` tells the learner to bootstrap.
    """
    worldid = wp.tid()
    g = projected_gravity(free_quat(qpos_in, worldid, base_qposadr))
    gxy = wp.sqrt(g[0] * g[0] + g[1] * g[1])
    timeout = int(0)  # noqa: UP018 (Warp: dynamic, not constant)
    if episode_step_in[worldid] >= max_episode_steps:
        timeout = 1
    done = timeout
    if qpos_in[worldid, base_qposadr + 2] < min_base_height or gxy > max_gravity_xy:
        done = 1
    done_out[worldid] = done
    timeout_out[worldid] = timeout


# ---------------------------------------------------------------------------------------------
# Host-side helpers.


def _index_array(owner: str, name: str, values: Sequence[int] | np.ndarray, device) -> wp.array:
    arr = np.asarray(values)
    if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer) or (arr < 0).any():
        raise ValueError(
            f"kernels/rewards.py {owner}: {name} must be a non-empty 1-D array of non-negative "
            f"ints, got {arr!r}"
        )
    return wp.array(arr.astype(np.int32), dtype=int, device=device)


class ControllerReward:
    """Owns `terms` (nworld, 10), `reward` (nworld,), `episode_sum` (nworld, 10), `prev_qvel` (nworld, nj).

    Columns follow REWARD_TERMS. Call `compute` once per control step after physics, read
    `episode_sum` for logging, then `reset(mask, qvel)` for the worlds that were reset.
    `tracked_foot` indexes the foot buffer given to `compute` (the two commanded front feet),
    `lift_touch_adr` are the touch-sensor sensordata addresses of the same feet.
    """

    def __init__(
        self,
        nworld: int,
        cfg: ControllerRewardConfig,
        *,
        base_qposadr: int,
        base_dofadr: int,
        joint_qposadr: Sequence[int] | np.ndarray,
        joint_dofadr: Sequence[int] | np.ndarray,
        default_joint_pos: np.ndarray,
        tracked_foot: Sequence[int] | np.ndarray,
        lift_touch_adr: Sequence[int] | np.ndarray,
        actuator_id: Sequence[int] | np.ndarray,
        joint_weight: np.ndarray | None = None,
        cmd_vel_adr: int = 0,
        cmd_yaw_adr: int = 2,
        cmd_foot_adr: int = 3,
        device: wp.DeviceLike = None,
    ) -> None:
        owner = "ControllerReward"
        self.device = wp.get_device(device)
        self.nworld = nworld
        self.cfg = cfg
        self.base_qposadr = int(base_qposadr)
        self.base_dofadr = int(base_dofadr)
        self.joint_qposadr = _index_array(owner, "joint_qposadr", joint_qposadr, self.device)
        self.joint_dofadr = _index_array(owner, "joint_dofadr", joint_dofadr, self.device)
        nj = self.joint_qposadr.shape[0]
        if self.joint_dofadr.shape[0] != nj:
            raise ValueError(
                f"kernels/rewards.py {owner}: joint_dofadr has {self.joint_dofadr.shape[0]} "
                f"entries, joint_qposadr {nj}"
            )
        dq = np.atleast_2d(np.asarray(default_joint_pos, dtype=np.float32))
        if dq.ndim != 2 or dq.shape[1] != nj:
            raise ValueError(
                f"kernels/rewards.py {owner}: default_joint_pos must be ({nj},) or (nbatch, {nj}), "
                f"got {np.shape(default_joint_pos)}"
            )
        self.default_joint_pos = wp.array(dq, dtype=float, device=self.device)
        jw = np.ones(nj, np.float32) if joint_weight is None else np.asarray(joint_weight, np.float32)
        if jw.shape != (nj,):
            raise ValueError(
                f"kernels/rewards.py {owner}: joint_weight must have shape ({nj},), got {jw.shape}"
            )
        self.joint_weight = wp.array(jw, dtype=float, device=self.device)
        self.tracked_foot = _index_array(owner, "tracked_foot", tracked_foot, self.device)
        self.lift_touch_adr = _index_array(owner, "lift_touch_adr", lift_touch_adr, self.device)
        self.actuator_id = _index_array(owner, "actuator_id", actuator_id, self.device)
        self.cmd_vel_adr = int(cmd_vel_adr)
        self.cmd_yaw_adr = int(cmd_yaw_adr)
        self.cmd_foot_adr = int(cmd_foot_adr)
        self.weight = wp.array(cfg.weights(), dtype=float, device=self.device)

        nterm = len(REWARD_TERMS)
        self.terms = wp.zeros((nworld, nterm), dtype=float, device=self.device)
        self.reward = wp.zeros(nworld, dtype=float, device=self.device)
        self.episode_sum = wp.zeros((nworld, nterm), dtype=float, device=self.device)
        self.prev_qvel = wp.zeros((nworld, nj), dtype=float, device=self.device)
        self.terms_torch: torch.Tensor = wp.to_torch(self.terms)
        self.reward_torch: torch.Tensor = wp.to_torch(self.reward)
        self.episode_sum_torch: torch.Tensor = wp.to_torch(self.episode_sum)

    def compute(
        self,
        qpos: wp.array,
        qvel: wp.array,
        foot_pos: wp.array,
        command: wp.array,
        sensordata: wp.array,
        actuator_force: wp.array,
        action: wp.array,
        last_action: wp.array,
    ) -> None:
        """Evaluates every term, the weighted reward and the episode sums (once per control step)."""
        cfg, n, dev = self.cfg, self.nworld, self.device
        col = {name: k for k, name in enumerate(REWARD_TERMS)}
        bq, bd = self.base_qposadr, self.base_dofadr
        out = [self.terms]
        launches = (
            (
                r_tracking_xy,
                [bq, bd, self.cmd_vel_adr, cfg.sigma_xy, col["r_tracking_xy"], qpos, qvel, command],
            ),
            (r_tracking_z, [bd, self.cmd_yaw_adr, cfg.sigma_z, col["r_tracking_z"], qvel, command]),
            (
                r_tracking_p,
                [self.tracked_foot, self.cmd_foot_adr, cfg.sigma_p, col["r_tracking_p"], foot_pos, command],
            ),
            (r_leg_lift, [self.lift_touch_adr, cfg.f_lift, col["r_leg_lift"], sensordata]),
            (
                r_joint_deviation,
                [
                    self.joint_qposadr,
                    self.default_joint_pos,
                    self.joint_weight,
                    col["r_joint_deviation"],
                    qpos,
                ],
            ),
            (r_torque, [self.actuator_id, col["r_torque"], actuator_force]),
            (r_action_rate, [col["r_action_rate"], action, last_action]),
            (r_velocity_penalty, [bq, bd, col["r_velocity_penalty"], qpos, qvel]),
            (r_orientation, [bq, col["r_orientation"], qpos]),
        )
        for kernel, inputs in launches:
            wp.launch(kernel, dim=n, inputs=inputs, outputs=out, device=dev)
        wp.launch(
            r_joint_acc,
            dim=n,
            inputs=[self.joint_dofadr, cfg.dt, col["r_joint_acc"], qvel],
            outputs=[self.prev_qvel, self.terms],
            device=dev,
        )
        wp.launch(
            reward_sum,
            dim=n,
            inputs=[self.weight, cfg.dt, int(cfg.only_positive), self.terms],
            outputs=[self.reward, self.episode_sum],
            device=dev,
        )

    def reset(self, reset_mask: wp.array, qvel: wp.array) -> None:
        """Zeroes episode sums and reseeds prev_qvel (from the post-reset qvel) where reset_mask != 0."""
        wp.launch(
            reset_reward_state,
            dim=self.nworld,
            inputs=[self.joint_dofadr, reset_mask, qvel],
            outputs=[self.episode_sum, self.prev_qvel],
            device=self.device,
        )


class Termination:
    """Owns `done` and `timeout` (nworld,) int buffers written by the `termination` kernel."""

    def __init__(
        self, nworld: int, cfg: TerminationConfig, *, base_qposadr: int, device: wp.DeviceLike = None
    ) -> None:
        self.device = wp.get_device(device)
        self.nworld = nworld
        self.cfg = cfg
        self.base_qposadr = int(base_qposadr)
        self.done = wp.zeros(nworld, dtype=int, device=self.device)
        self.timeout = wp.zeros(nworld, dtype=int, device=self.device)
        self.done_torch: torch.Tensor = wp.to_torch(self.done)
        self.timeout_torch: torch.Tensor = wp.to_torch(self.timeout)

    def compute(self, qpos: wp.array, episode_step: wp.array) -> None:
        """Writes done/timeout from the base state and the per-world step counter (int, (nworld,))."""
        c = self.cfg
        wp.launch(
            termination,
            dim=self.nworld,
            inputs=[
                self.base_qposadr,
                c.min_base_height,
                c.max_gravity_xy,
                int(c.max_episode_steps),
                qpos,
                episode_step,
            ],
            outputs=[self.done, self.timeout],
            device=self.device,
        )
