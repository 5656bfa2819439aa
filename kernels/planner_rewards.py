"""The Planner's rewards (HeLoM Table "Planner reward terms", section III-A.2) as one table.

`PLANNER_TERMS` is the table: one `RewardTerm` entry per term (name, kernel, weight field, inputs,
group), from which the column order (`PLANNER_REWARD_TERMS`), the weights and dt factors, the
launches, the reward groups (one critic each: helom.envs.planner.REWARD_GROUPS) and the logged names
derive (kernels/reward_table.py). The term kernels are in kernels/planner_reward_terms.py; each writes
its *unweighted* value into its column of `terms` (nworld, nterms); the one weighted sum forms
reward = sum_k weight_k * dt_k * term_k, the same sum per group (`group_reward`, one column per
critic) and adds the weighted values to `episode_sum` (nworld, nterms), zeroed per world by
`reset_planner_reward`. Success, tilt and time-out are in kernels/planner_termination.py.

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
from collections.abc import Sequence

import numpy as np
import torch
import warp as wp

from kernels.planner_reward_terms import (
    foot_object_distance,
    r_action_limits,
    r_action_rate,
    r_foot_contact,
    r_foot_obj,
    r_obj_dir,
    r_obj_tar,
    r_obj_tilt,
    r_obj_turn,
    r_obj_yaw,
    r_termination,
    target_delta_xy,
)

# Success / tilt / time-out lived here before the split; importers keep finding them here.
from kernels.planner_termination import (  # noqa: F401 (re-exported)
    PlannerTermination,
    PlannerTerminationConfig,
    check_shape,
    planner_termination,
)
from kernels.reward_table import RewardTable, RewardTerm, index_array, term_dt, term_weights

wp.set_module_options({"enable_backward": False})

PLANNER_TERMS: tuple[RewardTerm, ...] = (
    RewardTerm("r_foot_obj", r_foot_obj, "w_foot_obj", ("sigma_fo", "foot_dist"), group="interaction"),
    RewardTerm(
        "r_foot_contact",
        r_foot_contact,
        "w_foot_contact",
        ("site_xpos", "foot_siteid", "h_star", "sigma_fh"),
        group="interaction",
    ),
    RewardTerm(
        "r_obj_tar",
        r_obj_tar,
        "w_obj_tar",
        ("qpos", "object_qposadr", "alpha", "sigma_tn", "sigma_tf", "target", "d_task"),
        group="goal",
    ),
    RewardTerm(
        "r_obj_dir",
        r_obj_dir,
        "w_obj_dir",
        ("qpos", "qvel", "object_qposadr", "object_dofadr", "sigma_2", "use_phase_weights", "target"),
        group="goal",
    ),
    RewardTerm(
        "r_obj_yaw",
        r_obj_yaw,
        "w_obj_yaw",
        ("qpos", "object_qposadr", "sigma_theta", "sigma_1", "use_phase_weights", "target"),
        group="goal",
    ),
    RewardTerm(
        "r_obj_turn",
        r_obj_turn,
        "w_obj_turn",
        (
            "qpos",
            "qvel",
            "object_qposadr",
            "object_dofadr",
            "sigma_e",
            "sigma_1",
            "use_phase_weights",
            "target",
        ),
        group="goal",
        active="use_turn_reward",
    ),
    RewardTerm(
        "r_obj_tilt", r_obj_tilt, "w_obj_tilt", ("qpos", "object_qposadr"), group="regularization_terminal"
    ),
    RewardTerm(
        "r_termination",
        r_termination,
        "w_termination",
        ("success",),
        group="regularization_terminal",
        times_dt="termination_times_dt",
    ),
    RewardTerm(
        "r_action_rate",
        r_action_rate,
        "w_action_rate",
        ("action", "last_action"),
        group="regularization_terminal",
    ),
    RewardTerm(
        "r_action_limits",
        r_action_limits,
        "w_action_limits",
        ("action_low", "action_high", "action"),
        group="regularization_terminal",
    ),
)
"""The Planner's reward table (the paper's order), in the column order of `terms` and `episode_sum`;
groups: the env's reward columns, one critic each (interaction, goal, regularization + terminal)."""

PLANNER_REWARD_TERMS: tuple[str, ...] = tuple(t.name for t in PLANNER_TERMS)
"""Column order of the `terms` and `episode_sum` buffers: the logged names of PLANNER_TERMS."""

STEP_DATA = ("qpos", "qvel", "site_xpos", "target", "action", "last_action", "success")
"""What `PlannerReward.compute` hands the table each step (names the entries' inputs may use)."""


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
        return term_weights(PLANNER_TERMS, self, "kernels/planner_rewards.py PLANNER_TERMS")

    def term_dt(self) -> np.ndarray:
        """Per-term dt factor: dt everywhere, 1 for r_termination when termination_times_dt is off."""
        return term_dt(PLANNER_TERMS, self, "kernels/planner_rewards.py PLANNER_TERMS")


@wp.kernel
def reset_planner_reward(
    # Data in:
    qpos_in: wp.array2d[float],
    # In:
    object_qposadr: int,
    d_task_min: float,
    reset_in: wp.array[int],
    target_in: wp.array2d[float],
    # Out:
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
    d = wp.length(target_delta_xy(qpos_in, target_in, worldid, object_qposadr))
    d_task_out[worldid] = wp.max(d, d_task_min)


class PlannerReward:
    """Owns `terms` (nworld, nterm), `reward` (nworld,), `group_reward` (nworld, ngroup),
    `episode_sum` (nworld, nterm) (those of `table`, a RewardTable), `d_task` (nworld,) and
    `foot_dist` (nworld, nfoot), each with a `*_torch` view. Columns follow `names`
    (PLANNER_REWARD_TERMS for the default `terms=PLANNER_TERMS`), group columns follow `groups`.

    Per control step: the success test, then `compute`, read the episode sums for logging, then
    `reset(mask, qpos, target)` for the worlds that were reset (after their new object pose and
    target are written). `foot_siteid` are the front-foot sites (left first), `object_geomid` all
    geoms of the object body; `action_low` / `action_high` are (nact,) or (nbatch, nact) bounds of
    the Planner action (the Controller's command ranges). A table's entries may read STEP_DATA, the
    constants below (the constructor's arguments, `foot_dist`, `d_task`) and any field of `cfg`.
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
        terms: Sequence[RewardTerm] = PLANNER_TERMS,
        device: wp.DeviceLike = None,
    ) -> None:
        owner = self.owner = "kernels/planner_rewards.py PlannerReward"
        self.device = wp.get_device(device)
        self.nworld = nworld
        self.cfg = cfg
        self.object_qposadr = int(object_qposadr)
        self.object_dofadr = int(object_dofadr)
        self.foot_siteid = index_array(owner, "foot_siteid", foot_siteid, self.device)
        self.object_geomid = index_array(owner, "object_geomid", object_geomid, self.device)
        self.nfoot = self.foot_siteid.shape[0]
        lo = np.atleast_2d(np.asarray(action_low, np.float32))
        hi = np.atleast_2d(np.asarray(action_high, np.float32))
        if lo.ndim != 2 or lo.shape != hi.shape or (lo > hi).any():
            raise ValueError(
                f"{owner}: action_low / action_high must be equal-shape (nact,) or (nbatch, nact) arrays "
                f"with low <= high, got {np.shape(action_low)} and {np.shape(action_high)}"
            )
        self.nact = lo.shape[1]
        self.action_low = wp.array(lo, dtype=float, device=self.device)
        self.action_high = wp.array(hi, dtype=float, device=self.device)
        self.d_task = wp.full(nworld, cfg.d_task_min, dtype=float, device=self.device)
        self.foot_dist = wp.zeros((nworld, self.nfoot), dtype=float, device=self.device)
        constants = {
            "object_qposadr": self.object_qposadr,
            "object_dofadr": self.object_dofadr,
            "foot_siteid": self.foot_siteid,
            "object_geomid": self.object_geomid,
            "action_low": self.action_low,
            "action_high": self.action_high,
            "d_task": self.d_task,
            "foot_dist": self.foot_dist,
        }
        self.table = t = RewardTable(
            nworld, terms, cfg, data=STEP_DATA, constants=constants, owner=owner, device=self.device
        )
        self.names, self.groups, self.ngroup = t.names, t.groups, len(t.groups)
        self.weight, self.term_dt, self.term_group = t.weight, t.term_dt, t.term_group
        self.terms, self.reward, self.group_reward = t.terms, t.reward, t.group_reward
        self.episode_sum = t.episode_sum
        self.terms_torch: torch.Tensor = t.terms_torch
        self.reward_torch: torch.Tensor = t.reward_torch
        self.group_reward_torch: torch.Tensor = t.group_reward_torch
        self.episode_sum_torch: torch.Tensor = t.episode_sum_torch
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
        `last_action` (nworld, nact) a_t^p, a_{t-1}^p; `success` (nworld,) int, this step's success.
        """
        owner, n = self.owner, self.nworld
        check_shape(owner, "target", target, (n, 3))
        check_shape(owner, "action", action, (n, self.nact))
        check_shape(owner, "last_action", last_action, (n, self.nact))
        check_shape(owner, "success", success, (n,))
        wp.launch(
            foot_object_distance,
            dim=(n, self.nfoot),
            inputs=[
                m.geom_type,
                m.geom_size,
                m.geom_aabb,
                d.site_xpos,
                d.geom_xpos,
                d.geom_xmat,
                self.foot_siteid,
                self.object_geomid,
            ],
            outputs=[self.foot_dist],
            device=self.device,
        )
        self.table.compute(
            {
                "qpos": d.qpos,
                "qvel": d.qvel,
                "site_xpos": d.site_xpos,
                "target": target,
                "action": action,
                "last_action": last_action,
                "success": success,
            }
        )

    def reset(self, reset_mask: wp.array, qpos: wp.array, target: wp.array) -> None:
        """Zeroes episode sums and stores d_task (from the post-reset object pose and target)."""
        check_shape(self.owner, "target", target, (self.nworld, 3))
        wp.launch(
            reset_planner_reward,
            dim=self.nworld,
            inputs=[qpos, self.object_qposadr, self.cfg.d_task_min, reset_mask, target],
            outputs=[self.episode_sum, self.d_task],
            device=self.device,
        )
