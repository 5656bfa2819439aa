"""`PlannerEnv`: the locomotion core driven by the Planner's commands and the frozen Controller.

One step (package doc for the task) is three segments, captured on a GPU as one CUDA graph
(`helom.sim.graph.CapturedStep`; torch's capture holds the Warp launches of both Warp segments):

    pre     a_p -> u_cmd (kernels.planner_command), o_t^c of the core, the controller's history
    policy  the frozen Controller network -> the core's joint actions (torch, static tensors)
    post    action mapping and physics (core), Planner terms, outcome, curriculum, masked resets,
            o_{t+1}^p and x_{t+1}^p
"""

from __future__ import annotations

import tempfile
import warnings
from collections.abc import Sequence
from dataclasses import asdict, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import torch
import warp as wp

from helom.envs.locomotion import FRONT_FEET, LocomotionCore, stagger_first_episodes
from helom.envs.planner.config import PlannerEnvConfig, friction_average, planner_scene
from helom.envs.planner.disturb import (
    RobotProbes,
    arm_for_training,
    disturb_midway,
    object_yaw,
    robot_collision_geoms,
)
from helom.envs.planner.frozen_policy import (
    FrozenController,
    FrozenPolicy,
    check_controller,
    config_from_sidecar,
)
from helom.envs.planner.outcome import judge_step, record_finished
from helom.envs.planner.placement import front_reach, place_episode
from helom.envs.planner.stats import (
    curriculum_progress_arrays,
    episode_stats,
    load_planner_state,
    planner_export_info,
    planner_state_arrays,
)
from helom.objects.sampling import ObjectSampler
from helom.sim.graph import CapturedStep, Segment
from kernels import episode as episode_kernels
from kernels import rows as row_kernels
from kernels.commands import COMMAND_LAYOUT, P_LF_Y, P_RF_Y
from kernels.curriculum import PLANNER_TARGET_HI, PLANNER_TARGET_LO, Curriculum
from kernels.planner_command import planner_command
from kernels.planner_obs import PlannerObs, PlannerPrivilegedObs, planner_privileged_obs
from kernels.planner_outcome import judged_episodes
from kernels.planner_rewards import PLANNER_TERMS, PlannerReward, PlannerTermination
from kernels.reward_table import RewardTerm
from kernels.rewards import Termination


class PlannerEnv:
    """Batched Planner task implementing helom.rl.env.VecEnv (package doc).

    `reward_terms`: the reward table (kernels.planner_rewards.PLANNER_TERMS); the reward columns
    (its groups), the episode sums and the logged names all follow it.
    """

    def __init__(
        self,
        cfg: PlannerEnvConfig,
        controller: FrozenPolicy,
        *,
        reward_terms: Sequence[RewardTerm] = PLANNER_TERMS,
    ):
        self.cfg = cfg
        self.controller = controller
        n = int(cfg.num_envs)
        seed = int(cfg.seed)
        if not 0.0 <= cfg.disturb_prob <= 1.0:
            raise ValueError(
                f"PlannerEnvConfig.disturb_prob: {cfg.disturb_prob}, expected a probability in [0, 1]"
            )
        if abs(cfg.rewards.dt - cfg.termination.dt) > 1e-12:
            raise ValueError(
                f"PlannerEnvConfig: rewards.dt {cfg.rewards.dt} != termination.dt {cfg.termination.dt}"
            )
        self.primitive = cfg.irregular_object is None
        ccfg = replace(
            cfg.controller,
            num_envs=n,
            device=cfg.device,
            seed=seed,
            nconmax=cfg.nconmax,
            njmax=cfg.njmax,
            overflow_check_every=cfg.overflow_check_every,
        )
        ccfg = config_from_sidecar(ccfg, controller)
        with tempfile.TemporaryDirectory(prefix="helom_scene_") as tmp:
            scene, self.irregular = planner_scene(cfg.irregular_object, Path(tmp))
            # Table IV randomizes the robot only: the object and the ground get their parameters from
            # the object table.
            self.core = LocomotionCore(ccfg, scene, randomize_ground=False)
        core, sim = self.core, self.core.sim
        check_controller(controller, core)
        mjm, dev = sim.mjm, sim.device
        self.num_envs = n
        self.num_actions = len(COMMAND_LAYOUT)
        self.device = core.device
        self.dt = core.dt
        if abs(self.dt - cfg.termination.dt) > 1e-9:
            raise ValueError(
                f"PlannerEnvConfig.termination.dt {cfg.termination.dt} differs from the control period "
                f"{self.dt} of the simulator"
            )
        self.max_episode_length = cfg.termination.max_episode_steps

        obj = mujoco.mjtObj
        self.object_body = sim.name2id(obj.mjOBJ_BODY, "object")
        jnt = int(mjm.body_jntadr[self.object_body])
        if mjm.body_jntnum[self.object_body] != 1 or mjm.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError("PlannerEnv: the scene's body 'object' needs exactly one free joint")
        self.object_qposadr, self.object_dofadr = int(mjm.jnt_qposadr[jnt]), int(mjm.jnt_dofadr[jnt])
        self.object_geoms = np.nonzero(mjm.geom_bodyid == self.object_body)[0].astype(np.int32)
        self.ground_geom = sim.name2id(obj.mjOBJ_GEOM, "ground")
        self.friction_average = friction_average(cfg.friction_combine)
        """1 when the object geoms carry the averaged object-ground friction (and priority 1), else 0."""
        if self.friction_average:  # the object's friction (the combined value) wins in its contacts
            priority = sim.m.geom_priority.numpy()
            priority[self.object_geoms] = 1
            sim.m.geom_priority.assign(priority)
        foot_sites = [sim.name2id(obj.mjOBJ_SITE, f) for f in FRONT_FEET]
        foot_geoms = [sim.name2id(obj.mjOBJ_GEOM, f) for f in FRONT_FEET]
        self.front_reach = front_reach(mjm, sim.home_key, core.joint_qposadr, core.actuator_id)
        self.objects = ObjectSampler(
            sim.m,
            mjm,
            n,
            cfg.objects,
            init_seed=seed,
            seed=seed * 7919 + 12,
            object_body=self.object_body,
            object_geoms=self.object_geoms,
            ground_geom=self.ground_geom,
            friction_average=bool(self.friction_average),
            irregular=self.irregular,
            device=dev,
        )
        if self.primitive:
            self.box_geom, self.cylinder_geom = self.objects.box_geom, self.objects.cylinder_geom
        self.object_type = self.objects.object_type
        self.object_size = self.objects.object_size
        self.object_params = self.objects.object_params

        low, high = ccfg.commands.low_high()
        default = core.default_command.astype(np.float32)
        self.command_default = default
        self.command_low = (default + low).astype(np.float32)
        self.command_high = (default + high).astype(np.float32)
        self.command_offset = (default + 0.5 * (low + high)).astype(np.float32)
        self.command_scale = (0.5 * (high - low)).astype(np.float32)
        self.min_foot_sep = float(ccfg.commands.min_foot_sep_y)

        with wp.ScopedDevice(dev):
            self.action_in = wp.zeros((n, self.num_actions), dtype=float)
            self.command = wp.zeros((n, self.num_actions), dtype=float)
            self.command_raw = wp.zeros((n, self.num_actions), dtype=float)
            self.last_command_raw = wp.zeros((n, self.num_actions), dtype=float)
            self.cmd_default_wp = wp.array(self.command_default, dtype=float)
            self.cmd_offset_wp = wp.array(self.command_offset, dtype=float)
            self.cmd_scale_wp = wp.array(self.command_scale, dtype=float)
            self.cmd_low_wp = wp.array(self.command_low, dtype=float)
            self.cmd_high_wp = wp.array(self.command_high, dtype=float)
            self.target = wp.zeros((n, 3), dtype=float)
            self.episode_step = wp.zeros(n, dtype=int)
            self.episode_start = wp.zeros(n, dtype=int)  # episode_step at the episode's start (stagger)
            self.reached = wp.zeros(n, dtype=int)
            self.success_time = wp.full(n, -1.0, dtype=float)
            self.step_success = wp.zeros(n, dtype=int)
            self.done = wp.zeros(n, dtype=int)
            self.judged = wp.zeros(n, dtype=int)  # done and counted by the curriculum
            self.time_out = wp.zeros(n, dtype=int)
            self.success2d = wp.zeros((n, 2), dtype=float)
            self.end_on_success_flag = wp.array([int(cfg.end_on_success)], dtype=int)
            self.place_rng = wp.zeros(n, dtype=int)
            self.last_valid = wp.zeros(n, dtype=float)
            self.last_outcome = wp.zeros(n, dtype=int)
            self.last_time = wp.full(n, -1.0, dtype=float)
            self.last_length = wp.zeros(n, dtype=int)
            self.last_distance = wp.zeros(n, dtype=float)  # object-target distance at the episode's end (m)
            self.last_yaw_error = wp.zeros(n, dtype=float)  # theta_z there (rad)
            self.disturbed = wp.zeros(n, dtype=int)
            self.disturb_draw = wp.zeros(n, dtype=int)  # per world: the disturbance's draw (episodes)
            self.object_yaw_out = wp.zeros(n, dtype=float)  # written by object_yaw()
        self.robot_geoms = robot_collision_geoms(mjm, self.object_geoms)  # those that can touch the object

        self.robot_fall = Termination(n, cfg.robot_fall, base_qposadr=core.base_qposadr, device=dev)
        self.termination = PlannerTermination(
            n, cfg.termination, object_qposadr=self.object_qposadr, device=dev
        )
        self.reward = PlannerReward(
            n,
            cfg.rewards,
            object_qposadr=self.object_qposadr,
            object_dofadr=self.object_dofadr,
            foot_siteid=foot_sites,
            object_geomid=self.object_geoms,
            action_low=self.command_low,
            action_high=self.command_high,
            terms=reward_terms,
            device=dev,
        )
        self.rewards = self.reward.group_reward
        """(N, ngroup) reward columns, one per group of the table (REWARD_GROUPS: one critic each)."""
        with wp.ScopedDevice(dev):  # the sums of each world's last finished episode, one per term
            self.last_sum = wp.zeros((n, len(self.reward.names)), dtype=float)
        self.obs = PlannerObs(
            n,
            base_qposadr=core.base_qposadr,
            object_qposadr=self.object_qposadr,
            ncontroller_obs=core.obs.nobs,
            device=dev,
        )
        self.priv = PlannerPrivilegedObs(
            n, ngeom=mjm.ngeom, foot_geomid=foot_geoms, object_geomid=self.object_geoms, device=dev
        )
        ccur = replace(cfg.curriculum, seed=seed * 7919 + 11)
        self.curriculum = Curriculum(
            n, ccur, range_lo=np.array(PLANNER_TARGET_LO), range_hi=np.array(PLANNER_TARGET_HI), device=dev
        )
        if not cfg.use_curriculum:
            self.curriculum.level.fill_(ccur.nlevel - 1)
        self._seed_place = seed * 7919 + 13
        with wp.ScopedDevice(dev):
            self.critic = wp.zeros((n, self.obs.nobs + self.priv.npriv), dtype=float)
        self.frozen = FrozenController(controller, core)
        self.fresh = self.frozen.fresh

        t = wp.to_torch
        self.action_in_t = t(self.action_in)
        self.rewards_t = t(self.rewards)
        self.done_t = t(self.done)
        self.time_out_t = t(self.time_out)
        self.fresh_t = self.frozen.fresh_t
        self.target_t = t(self.target)
        self.command_t = t(self.command)
        self.command_raw_t = t(self.command_raw)
        self.reached_t = t(self.reached)
        self.success_time_t = t(self.success_time)
        self.episode_step_t = t(self.episode_step)
        self.object_type_t = t(self.object_type)
        self.object_size_t = t(self.object_size)
        self.object_params_t = t(self.object_params)
        self.last_valid_t = t(self.last_valid)
        self.last_outcome_t = t(self.last_outcome)
        self.last_time_t = t(self.last_time)
        self.last_length_t = t(self.last_length)
        self.last_distance_t = t(self.last_distance)
        self.last_yaw_error_t = t(self.last_yaw_error)
        self.last_sum_t = t(self.last_sum)
        self.critic_t = t(self.critic)
        self.obs_dims = {"policy": self.obs.nobs, "critic": self.obs.nobs + self.priv.npriv}
        self.reward_names = list(self.reward.groups)
        if cfg.disturb_prob > 0.0:
            _ = self.robot_probes  # device arrays: allocated before the step is captured
        self._step_graph = CapturedStep(
            "PlannerEnv.step",
            dev,
            [self._pre, Segment(self.frozen.act, uses_torch=True, warmup=self.frozen.warmup), self._post],
            version=lambda: sim.graph_version,
        )

    @property
    def inner(self) -> LocomotionCore:
        """The locomotion core (its name before the core existed; figure code still reads it)."""
        return self.core

    @property
    def uses_cuda_graphs(self) -> bool:
        """Whether the step runs as CUDA graph(s) (False on the CPU, or after failed captures)."""
        return self._step_graph.uses_graphs and self.core.sim.device != "cpu"

    @property
    def graph_mode(self) -> str:
        """One graph per step ("graph"), Warp graphs around an eager network ("segments") or "eager"."""
        return self._step_graph.mode

    # ---- VecEnv ------------------------------------------------------------------------------------
    def reset(self) -> dict[str, torch.Tensor]:
        """New episodes in every world."""
        with wp.ScopedDevice(self.core.sim.device):
            self.done.fill_(1)
            self._reset_masked(self.done)
            self._observe()
            self.done.zero_()
        if self.cfg.stagger_episodes:  # see PlannerEnvConfig.stagger_episodes
            stagger_first_episodes(
                self.episode_step, self.episode_start, self.max_episode_length, self.cfg.seed
            )
        return self._obs_dict()

    def step(self, actions: torch.Tensor):
        self.action_in_t.copy_(actions)
        self._step_graph()
        self.core.count_step()
        extras: dict[str, Any] = {"time_outs": self.time_out_t.bool(), "nonfinite": self.core.nonfinite_t}
        if self.cfg.log_stats:
            extras["episode"], extras["log"] = episode_stats(self)
        return self._obs_dict(), self.rewards_t, self.done_t.bool(), extras

    # ---- the step, as Warp launches and one network call (captured on the GPU) -----------------------
    def _pre(self) -> None:
        wp.launch(
            planner_command,
            dim=self.num_envs,
            inputs=[
                self.cmd_offset_wp,
                self.cmd_scale_wp,
                self.cmd_low_wp,
                self.cmd_high_wp,
                P_LF_Y,
                P_RF_Y,
                self.min_foot_sep,
                self.action_in,
            ],
            outputs=[self.command_raw, self.command],
        )
        self.core.observe(self.command)
        self.frozen.push_history()

    def _post(self) -> None:
        core, n = self.core, self.num_envs
        d, m = core.sim.d, core.sim.m
        core.apply_action()
        core.simulate()
        core.end_step()
        wp.launch(episode_kernels.episode_step_count, dim=n, outputs=[self.episode_step])
        if self.cfg.disturb_prob > 0.0:  # training disturbances (disturb.py module doc)
            disturb_midway(self, self.cfg.seed)
        core.find_nonfinite()
        self.robot_fall.compute(d.qpos, self.episode_step)
        # A world whose physics blew up ends as a fall (a failure); its rewards are zeroed below.
        wp.launch(row_kernels.or_flags, dim=n, inputs=[core.nonfinite], outputs=[self.robot_fall.done])
        self.termination.compute(d.qpos, self.target, self.episode_step)
        judge_step(self)
        self.priv.compute_contact(d)
        self.reward.compute(m, d, self.target, self.command_raw, self.last_command_raw, self.step_success)
        wp.launch(
            episode_kernels.end_nonfinite,
            dim=n,
            inputs=[core.nonfinite],
            outputs=[self.done, self.time_out, self.rewards, self.reward.episode_sum],
        )
        wp.launch(
            row_kernels.copy_rows,
            dim=(n, self.num_actions),
            inputs=[self.command_raw],
            outputs=[self.last_command_raw],
        )
        record_finished(self)
        if self.cfg.use_curriculum:
            wp.launch(judged_episodes, dim=n, inputs=[self.done, self.episode_start], outputs=[self.judged])
            self.curriculum.update(self.judged, self.success2d)
        self._reset_masked(self.done)
        self._observe()

    def _reset_masked(self, mask: wp.array) -> None:
        n, cfg, d = self.num_envs, self.cfg, self.core.sim.d
        self.core.reset_worlds(mask)
        self.objects.sample(mask)
        self.curriculum.sample(mask)
        half = 0.5 * cfg.workspace_size - cfg.workspace_margin
        wp.launch(
            place_episode,
            dim=n,
            inputs=[
                self._seed_place,
                self.core.base_qposadr,
                self.object_qposadr,
                int(self.curriculum.cfg.nlevel),
                half,
                cfg.target_x_max,
                self.front_reach,
                wp.vec2(*cfg.reach_gap),
                wp.vec2(*cfg.reach_lateral),
                cfg.drop_height,
                self.cmd_default_wp,
                mask,
                self.curriculum.target,
                self.curriculum.target_level,
                self.object_type,
                self.object_size,
            ],
            outputs=[
                d.qpos,
                self.place_rng,
                self.target,
                self.command,
                self.command_raw,
                self.last_command_raw,
                self.episode_step,
                self.episode_start,
                self.reached,
                self.success_time,
                self.fresh,
            ],
        )
        self.reward.reset(mask, d.qpos, self.target)
        if cfg.disturb_prob > 0.0:
            arm_for_training(self, mask)
        wp.launch(
            row_kernels.zero_masked_rows, dim=(n, self.priv.nfoot), inputs=[mask], outputs=[self.priv.contact]
        )

    def observe(self) -> None:
        """Recompute o_t^p and the critic's x_t^p from the current state (after a scripted state change)."""
        with wp.ScopedDevice(self.core.sim.device):
            self._observe()

    def _observe(self) -> None:
        self.core.observe(self.command)
        wp.launch(
            planner_privileged_obs,
            dim=(self.num_envs, self.priv.npriv),
            inputs=[self.object_params, self.priv.contact],
            outputs=[self.priv.priv],
        )
        self.obs.compute(self.core.sim.d.qpos, self.target, self.core.obs.obs)
        wp.launch(
            row_kernels.concat_rows,
            dim=(self.num_envs, self.critic.shape[1]),
            inputs=[self.obs.obs, self.priv.priv],
            outputs=[self.critic],
        )

    def _obs_dict(self) -> dict[str, torch.Tensor]:
        return {"policy": self.obs.obs_torch, "critic": self.critic_t}

    # ---- evaluation helpers -------------------------------------------------------------------------
    def set_end_on_success(self, value: bool) -> None:
        """End episodes at the first success (evaluation) or hold (training); graph-safe."""
        self.end_on_success_flag.fill_(int(bool(value)))

    @cached_property
    def robot_probes(self) -> RobotProbes:
        """Where the Fig. 5 disturbance may land the object: built on its first use, or at construction
        by an env that disturbs its training episodes (before its step is captured)."""
        return RobotProbes.of(self.core.sim.mjm, self.robot_geoms, self.core.sim.device)

    def disturb_midway(self, seed: int = 0, **kwargs) -> None:
        """The Fig. 5 disturbance where not yet applied (helom/envs/planner/disturb.py `disturb_midway`
        says when and how much); call after `step()`, clear `disturbed` to arm it again."""
        disturb_midway(self, seed, **kwargs)

    def object_yaw(self) -> torch.Tensor:
        """(N,) world yaw of the objects (a fresh tensor)."""
        return object_yaw(self)

    # ---- checkpoints, export --------------------------------------------------------------------------
    def state_dict(self) -> dict:
        state = {"core." + k: wp.to_torch(a).clone().cpu() for k, a in self.core.state_arrays().items()}
        state.update({k: wp.to_torch(a).clone().cpu() for k, a in planner_state_arrays(self).items()})
        state["history"] = self.frozen.history_t.clone().cpu()
        return state

    def progress_state(self) -> dict:
        """The curriculum's levels and success statistics ((ngroup, ndim) each): what a light checkpoint
        keeps, so that a run resumed on a bare machine does not climb the levels again."""
        return {k: wp.to_torch(a).clone().cpu() for k, a in curriculum_progress_arrays(self).items()}

    def load_progress_state(self, state: dict) -> None:
        """Restore `progress_state()`; arrays of another shape (a run with other curriculum groups) are
        left as they are, with a warning naming them."""
        arrays = curriculum_progress_arrays(self)
        skipped = [k for k in arrays if k not in state or tuple(state[k].shape) != tuple(arrays[k].shape)]
        for k, a in arrays.items():
            if k not in skipped:
                wp.to_torch(a).copy_(state[k])
        if skipped:
            warnings.warn(
                f"PlannerEnv.load_progress_state: {skipped} missing or of another shape: not restored",
                stacklevel=2,
            )

    def load_state_dict(self, state: dict) -> None:
        """Also reads checkpoints of older code (stats.load_planner_state says which)."""
        load_planner_state(self, state)

    def config_dict(self) -> dict:
        out = asdict(self.cfg)
        out["controller_policy"] = self.controller.source
        out["reward_groups"] = {name: list(terms) for name, terms in self.reward.table.group_terms()}
        return out

    def export_info(self) -> dict:
        """Deployment facts of the Planner policy for its JSON sidecar."""
        return planner_export_info(self)
