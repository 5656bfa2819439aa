"""The Controller's rewards (HeLoM Table III) as one table, their weighted sum, and episode termination.

`CONTROLLER_TERMS` is the table: one `RewardTerm` entry per term (name, kernel, weight field,
inputs), from which the column order (`REWARD_TERMS`), the weights, the launches and the logged names
derive (kernels/reward_table.py). The term kernels are in kernels/controller_reward_terms.py; each
writes its *unweighted* value into its column of `terms` (nworld, nterms), and the one weighted sum
forms reward = sum_k weight_k * dt * term_k and accumulates the same weighted values into
`episode_sum` (nworld, nterms), which `reset_reward_state` zeroes per world. Every term counts in
the one group "total" (the Controller has one critic).
"""

import dataclasses
from collections.abc import Sequence

import numpy as np
import torch
import warp as wp

from kernels.controller_reward_terms import (
    r_action_rate,
    r_joint_acc,
    r_joint_deviation,
    r_leg_lift,
    r_orientation,
    r_torque,
    r_tracking_p,
    r_tracking_xy,
    r_tracking_z,
    r_velocity_penalty,
)
from kernels.math import free_quat, projected_gravity
from kernels.reward_table import RewardTable, RewardTerm, index_array, term_weights

wp.set_module_options({"enable_backward": False})

CONTROLLER_TERMS: tuple[RewardTerm, ...] = (
    RewardTerm(
        "r_tracking_xy",
        r_tracking_xy,
        "w_tracking_xy",
        ("qpos", "qvel", "base_qposadr", "base_dofadr", "cmd_vel_adr", "sigma_xy", "command"),
    ),
    RewardTerm(
        "r_tracking_z",
        r_tracking_z,
        "w_tracking_z",
        ("qvel", "base_dofadr", "cmd_yaw_adr", "sigma_z", "command"),
    ),
    RewardTerm(
        "r_tracking_p",
        r_tracking_p,
        "w_tracking_p",
        ("tracked_foot", "cmd_foot_adr", "sigma_p", "foot_pos", "command"),
    ),
    RewardTerm("r_leg_lift", r_leg_lift, "w_leg_lift", ("sensordata", "lift_touch_adr", "f_lift")),
    RewardTerm(
        "r_joint_deviation",
        r_joint_deviation,
        "w_joint_deviation",
        ("qpos", "joint_qposadr", "default_joint_pos", "joint_weight"),
    ),
    RewardTerm(
        "r_joint_acc", r_joint_acc, "w_joint_acc", ("qvel", "joint_dofadr", "dt"), outputs=("prev_qvel",)
    ),
    RewardTerm("r_torque", r_torque, "w_torque", ("actuator_force", "actuator_id")),
    RewardTerm("r_action_rate", r_action_rate, "w_action_rate", ("action", "last_action")),
    RewardTerm(
        "r_velocity_penalty",
        r_velocity_penalty,
        "w_velocity_penalty",
        ("qpos", "qvel", "base_qposadr", "base_dofadr"),
    ),
    RewardTerm("r_orientation", r_orientation, "w_orientation", ("qpos", "base_qposadr")),
)
"""The Controller's reward table (Table III), in the column order of `terms` and `episode_sum`."""

REWARD_TERMS: tuple[str, ...] = tuple(t.name for t in CONTROLLER_TERMS)
"""Column order of the `terms` and `episode_sum` buffers: the logged names of CONTROLLER_TERMS."""

STEP_DATA = ("qpos", "qvel", "foot_pos", "command", "sensordata", "actuator_force", "action", "last_action")
"""What `ControllerReward.compute` receives each step (names the entries' inputs may use)."""


@dataclasses.dataclass(frozen=True)
class ControllerRewardConfig:
    """Weights (Table III, multiplied by `dt` in the sum) and kernel constants."""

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
        """Weights in REWARD_TERMS order (without the dt factor), from CONTROLLER_TERMS."""
        return term_weights(CONTROLLER_TERMS, self, "kernels/rewards.py CONTROLLER_TERMS")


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
# Reset, termination.


@wp.kernel
def reset_reward_state(
    # Data in:
    qvel_in: wp.array2d[float],
    # In:
    joint_dofadr: wp.array[int],
    reset_in: wp.array[int],
    # Out:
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
    # Data in:
    qpos_in: wp.array2d[float],
    # In:
    base_qposadr: int,
    min_base_height: float,
    max_gravity_xy: float,
    max_episode_steps: int,
    episode_step_in: wp.array[int],
    # Out:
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
# Host side.


class ControllerReward:
    """Owns `terms` (nworld, nterm), `reward` (nworld,), `episode_sum` (nworld, nterm), `prev_qvel`
    (nworld, nj), each with a `*_torch` view (the first three are those of `table`, a RewardTable).

    Columns follow `names` (REWARD_TERMS for the default `terms=CONTROLLER_TERMS`). Call `compute`
    once per control step after physics, read `episode_sum` for logging, then `reset(mask, qvel)`
    for the worlds that were reset. `tracked_foot` indexes the foot buffer given to `compute` (the
    two commanded front feet), `lift_touch_adr` are the touch-sensor sensordata addresses of the same
    feet. A table's entries may read STEP_DATA, the constants below (the constructor's index
    arguments, `prev_qvel`) and any field of `cfg`.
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
        terms: Sequence[RewardTerm] = CONTROLLER_TERMS,
        device: wp.DeviceLike = None,
    ) -> None:
        owner = "kernels/rewards.py ControllerReward"
        self.device = wp.get_device(device)
        self.nworld = nworld
        self.cfg = cfg
        self.base_qposadr = int(base_qposadr)
        self.base_dofadr = int(base_dofadr)
        self.joint_qposadr = index_array(owner, "joint_qposadr", joint_qposadr, self.device)
        self.joint_dofadr = index_array(owner, "joint_dofadr", joint_dofadr, self.device)
        nj = self.joint_qposadr.shape[0]
        if self.joint_dofadr.shape[0] != nj:
            raise ValueError(
                f"{owner}: joint_dofadr has {self.joint_dofadr.shape[0]} entries, joint_qposadr {nj}"
            )
        dq = np.atleast_2d(np.asarray(default_joint_pos, dtype=np.float32))
        if dq.ndim != 2 or dq.shape[1] != nj:
            raise ValueError(
                f"{owner}: default_joint_pos must be ({nj},) or (nbatch, {nj}), "
                f"got {np.shape(default_joint_pos)}"
            )
        self.default_joint_pos = wp.array(dq, dtype=float, device=self.device)
        jw = np.ones(nj, np.float32) if joint_weight is None else np.asarray(joint_weight, np.float32)
        if jw.shape != (nj,):
            raise ValueError(f"{owner}: joint_weight must have shape ({nj},), got {jw.shape}")
        self.joint_weight = wp.array(jw, dtype=float, device=self.device)
        self.tracked_foot = index_array(owner, "tracked_foot", tracked_foot, self.device)
        self.lift_touch_adr = index_array(owner, "lift_touch_adr", lift_touch_adr, self.device)
        self.actuator_id = index_array(owner, "actuator_id", actuator_id, self.device)
        self.cmd_vel_adr = int(cmd_vel_adr)
        self.cmd_yaw_adr = int(cmd_yaw_adr)
        self.cmd_foot_adr = int(cmd_foot_adr)
        self.prev_qvel = wp.zeros((nworld, nj), dtype=float, device=self.device)
        constants = {
            "base_qposadr": self.base_qposadr,
            "base_dofadr": self.base_dofadr,
            "joint_qposadr": self.joint_qposadr,
            "joint_dofadr": self.joint_dofadr,
            "default_joint_pos": self.default_joint_pos,
            "joint_weight": self.joint_weight,
            "tracked_foot": self.tracked_foot,
            "lift_touch_adr": self.lift_touch_adr,
            "actuator_id": self.actuator_id,
            "cmd_vel_adr": self.cmd_vel_adr,
            "cmd_yaw_adr": self.cmd_yaw_adr,
            "cmd_foot_adr": self.cmd_foot_adr,
            "prev_qvel": self.prev_qvel,
        }
        self.table = RewardTable(
            nworld,
            terms,
            cfg,
            data=STEP_DATA,
            constants=constants,
            only_positive=cfg.only_positive,
            owner=owner,
            device=self.device,
        )
        self.names = self.table.names
        self.weight = self.table.weight
        self.terms, self.reward, self.episode_sum = (
            self.table.terms,
            self.table.reward,
            self.table.episode_sum,
        )
        self.terms_torch: torch.Tensor = self.table.terms_torch
        self.reward_torch: torch.Tensor = self.table.reward_torch
        self.episode_sum_torch: torch.Tensor = self.table.episode_sum_torch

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
        self.table.compute(
            {
                "qpos": qpos,
                "qvel": qvel,
                "foot_pos": foot_pos,
                "command": command,
                "sensordata": sensordata,
                "actuator_force": actuator_force,
                "action": action,
                "last_action": last_action,
            }
        )

    def reset(self, reset_mask: wp.array, qvel: wp.array) -> None:
        """Zeroes episode sums and reseeds prev_qvel (from the post-reset qvel) where reset_mask != 0."""
        wp.launch(
            reset_reward_state,
            dim=self.nworld,
            inputs=[qvel, self.joint_dofadr, reset_mask],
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
                qpos,
                self.base_qposadr,
                c.min_base_height,
                c.max_gravity_xy,
                int(c.max_episode_steps),
                episode_step,
            ],
            outputs=[self.done, self.timeout],
            device=self.device,
        )
