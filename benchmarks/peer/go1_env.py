"""mjlab's `Mjlab-Velocity-Flat-Unitree-Go1` task on this project's stack: a helom.rl VecEnv.

The simulator is helom.sim.BatchedSim (mujoco_warp 4.0) on mjlab's exported Go1 scene; the step reuses
kernels/ (termination, the weighted reward sum, startup slide friction and COM randomization, the
quaternion helpers), helom's task kernels (episode counters, the physics-state reset) and adds the
mjlab-specific ones in kernels_step.py / kernels_signals.py. The step follows mjlab's order:

    action -> decimation x (physics substep, foot air/contact timers) -> termination -> rewards
    -> interval push -> masked reset -> one mj_forward (mjlab's, so that sensors and kinematics read by
    the observations are current; `forward_each_step=False` drops it) -> commands -> observations

Everything between "actions in" and "observations out" is Warp; on a GPU the whole step is one CUDA
graph (helom.sim.graph.CapturedStep) and torch only sees zero-copy views that are never rebound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco_warp as mjw
import numpy as np
import torch
import warp as wp

from benchmarks.peer import kernels_signals as KS
from benchmarks.peer import kernels_step as KT
from benchmarks.peer.go1_model import Go1Indices, go1_indices, load_go1
from benchmarks.peer.task_config import Go1TaskConfig
from helom.model.scene import SceneConfig
from helom.sim.batched import BatchedSim, SimConfig
from helom.sim.graph import CapturedStep
from kernels import episode as episode_kernels
from kernels.domain_rand import DomainRandConfig, DomainRandomizer
from kernels.reward_table import reward_sum
from kernels.rewards import Termination, TerminationConfig

NOISE_ORDER = ("base_lin_vel", "base_ang_vel", "projected_gravity", "joint_pos", "joint_vel")
"""ObsNoise fields in the order kernels_signals.observations reads them."""
# Seeds of the random streams, offset from the task's seeds (each stream its own).
_SALT_RESET, _SALT_PUSH, _SALT_OBS, _SALT_STARTUP, _SALT_DR = 11, 23, 37, 41, 53


@dataclass
class Go1EnvConfig:
    """The env's size and device, and the task it runs."""

    num_envs: int = 16
    """Parallel environments (worlds)."""
    device: str = "cpu"
    """'cpu', 'cuda' or 'cuda:N'."""
    seed: int = 0
    """Added to every stream's seed."""
    forward_each_step: bool = True
    """One mj_forward per env step before the observations, as mjlab's step does."""
    stagger_episodes: bool = True
    """At reset(), start each env at a random step of its first episode (rsl_rl's init_at_random_ep_len)."""
    overflow_check_every: int = 50
    """Check the simulator's contact/constraint buffers every N steps (one host sync)."""
    task: Go1TaskConfig = field(default_factory=Go1TaskConfig)
    """mjlab's task settings."""


class Go1VelocityEnv:
    """Batched Go1 velocity tracking implementing helom.rl.env.VecEnv (obs keys 'policy', 'critic')."""

    def __init__(self, cfg: Go1EnvConfig):
        self.cfg = cfg
        task = cfg.task
        mjm = load_go1()
        self.sim = sim = BatchedSim(
            SimConfig(
                nworld=cfg.num_envs,
                device=cfg.device,
                decimation=task.decimation,
                nconmax=task.nconmax,
                njmax=task.njmax,
                use_graph=False,
                scene=SceneConfig(with_object=False),
            ),
            mjm=mjm,
        )
        self.idx: Go1Indices = go1_indices(mjm, task)
        n, dev, idx = cfg.num_envs, sim.device, self.idx
        self.num_envs, self.num_actions = n, len(idx.joint_qposadr)
        self.device = sim.torch_device
        self.physics_dt = float(mjm.opt.timestep)
        self.dt = self.physics_dt * task.decimation
        self.max_episode_length = task.max_episode_length
        self.obs_dims = {"policy": KS.NACTOR, "critic": KS.NCRITIC}
        self._steps = 0
        self._stage = -1

        def arr(x, dtype=float):
            return wp.array(np.asarray(x), dtype=dtype, device=dev)

        with wp.ScopedDevice(dev):
            self.k = {
                "actuator_id": arr(idx.actuator_id, int),
                "default_joint_pos": arr(idx.default_joint_pos),
                "action_scale": arr(idx.action_scale),
                "joint_qposadr": arr(idx.joint_qposadr, int),
                "joint_dofadr": arr(idx.joint_dofadr, int),
                "soft_lo": arr(idx.soft_limits[:, 0]),
                "soft_hi": arr(idx.soft_limits[:, 1]),
                "is_calf": arr(idx.is_calf, int),
                "foot_siteid": arr(idx.foot_siteid, int),
                "foot_bodyid": arr(idx.foot_bodyid, int),
                "foot_geomid": arr(idx.foot_geomid, int),
                "foot_found_adr": arr(idx.foot_found_adr, int),
                "foot_force_adr": arr(idx.foot_force_adr, int),
                "home_qpos": arr(mjm.key_qpos[sim.home_key]),
                "pose_std": arr(
                    [
                        *task.rewards.pose_std_standing,
                        *task.rewards.pose_std_walking,
                        *task.rewards.pose_std_running,
                    ]
                ),
                "noise": arr([getattr(task.noise, f) for f in NOISE_ORDER]),
                "weights": arr([getattr(task.rewards, "w_" + t) for t in KS.REWARD_TERMS]),
                "term_dt": arr(np.full(len(KS.REWARD_TERMS), self.dt)),
                "term_group": arr(np.zeros(len(KS.REWARD_TERMS), np.int32), int),
                "command_ranges": wp.zeros(6, dtype=float),
            }
            z = lambda *shape, dtype=float: wp.zeros(shape, dtype=dtype)  # noqa: E731
            nj, nf, nt = self.num_actions, len(idx.foot_siteid), len(KS.REWARD_TERMS)
            self.action_in, self.action, self.last_action = z(n, nj), z(n, nj), z(n, nj)
            self.encoder_bias = z(n, nj)
            self.air, self.contact, self.peak = z(n, nf), z(n, nf), z(n, nf)
            self.terms, self.reward, self.episode_sum = z(n, nt), z(n), z(n, nt)
            self.group_reward = z(n, 1)  # reward_sum's per-group column (one group: the total)
            self.finished_sum, self.finished_len = z(n, nt), z(n, dtype=int)
            self.episode_step, self.episode_start = z(n, dtype=int), z(n, dtype=int)
            self.push_time, self.cmd_time, self.heading_target = z(n), z(n), z(n)
            self.cmd_flags, self.command = z(n, dtype=int), z(n, 3)
            self.rng = {k: z(n, dtype=int) for k in ("reset", "push", "obs", "cmd")}
            self.actor, self.critic = z(n, KS.NACTOR), z(n, KS.NCRITIC)
        self._set_command_stage(0)

        self.termination = Termination(
            n,
            TerminationConfig(
                min_base_height=-1.0e30,  # the flat task ends on tilt and time only
                max_gravity_xy=math.sin(task.fell_over_angle),
                max_episode_steps=task.max_episode_length,
            ),
            base_qposadr=idx.base_qposadr,
            device=dev,
        )
        self._startup_randomization()

        # torch side: views created once (never rebound)
        self.action_in_t = wp.to_torch(self.action_in)
        self.actor_t, self.critic_t = wp.to_torch(self.actor), wp.to_torch(self.critic)
        self.reward_t = wp.to_torch(self.reward)
        self.finished_sum_t, self.finished_len_t = (
            wp.to_torch(self.finished_sum),
            wp.to_torch(self.finished_len),
        )
        if dev != "cpu":
            # torch and Warp on one stream: actions in and observations out need no explicit sync
            torch.cuda.set_stream(wp.stream_to_torch(wp.get_stream(dev)))
        self._step_graph = CapturedStep("Go1VelocityEnv.step", dev, [self._step_kernels])

    @property
    def graph_mode(self) -> str:
        """How the step runs: "graph" (one captured graph) or "eager" (helom.sim.graph)."""
        return self._step_graph.mode

    @property
    def uses_cuda_graphs(self) -> bool:
        return self._step_graph.uses_graphs and self.sim.device != "cpu"

    # ---- startup --------------------------------------------------------------------------------------
    def _startup_randomization(self) -> None:
        """mjlab's startup events: foot friction (slide via kernels/domain_rand.py; torsional and rolling
        here), trunk COM offset, encoder bias. Mass, inertia and gains keep their values (scale 1)."""
        ev, idx, n = self.cfg.task.events, self.idx, self.num_envs
        seed = int(ev.seed) * 7919 + int(self.cfg.seed)
        c = ev.com_offset
        dr = DomainRandomizer(
            self.sim.m,
            n,
            DomainRandConfig(
                friction=ev.foot_friction,
                com_x=(-c[0], c[0]),
                com_y=(-c[1], c[1]),
                com_z=(-c[2], c[2]),
                mass_scale=(1.0, 1.0),
                inertia_scale=(1.0, 1.0),
                kp_kd_scale=(1.0, 1.0),
                seed=seed + _SALT_DR,
            ),
            com_bodyid=idx.base_bodyid,
            geom_id=idx.foot_geomid,
            body_id=[idx.base_bodyid],
            device=self.sim.device,
        )
        with wp.ScopedDevice(self.sim.device):
            dr.randomize(wp.ones(n, dtype=int))
            wp.launch(
                KT.startup_randomization,
                dim=n,
                inputs=[
                    seed + _SALT_STARTUP,
                    self.k["foot_geomid"],
                    *ev.foot_spin_friction,
                    *ev.foot_roll_friction,
                    ev.encoder_bias,
                ],
                outputs=[self.sim.m.geom_friction, self.encoder_bias],
            )
        self.randomizer = dr

    def _set_command_stage(self, stage: int) -> None:
        """Command ranges of curriculum stage `stage` (host write into a buffer the graph reads)."""
        s, c = self.cfg.task.curriculum[stage], self.cfg.task.commands
        r = np.array([*s.lin_vel_x, *c.lin_vel_y, *s.ang_vel_z], np.float32)
        self.k["command_ranges"].assign(r)
        self._stage = stage

    # ---- VecEnv -----------------------------------------------------------------------------------------
    def reset(self) -> dict[str, torch.Tensor]:
        with wp.ScopedDevice(self.sim.device):
            mask = self.termination.done
            mask.fill_(1)
            self.episode_step.zero_()
            self.episode_start.zero_()
            self._reset_masked(mask)
            mjw.forward(self.sim.m, self.sim.d)
            self._commands(mask)
            self._observe()
        if self.cfg.stagger_episodes:
            gen = torch.Generator().manual_seed(int(self.cfg.seed))
            start = torch.randint(
                0, self.max_episode_length, (self.num_envs,), generator=gen, dtype=torch.int32
            )
            wp.to_torch(self.episode_step).copy_(start)
            wp.to_torch(self.episode_start).copy_(start)
        return self._obs_dict()

    def step(self, actions: torch.Tensor):
        self.action_in_t.copy_(actions)
        self._step_graph()
        self._steps += 1
        stages = self.cfg.task.curriculum
        nxt = self._stage + 1
        if nxt < len(stages) and self._steps >= stages[nxt].step:
            self._set_command_stage(nxt)
        if self._steps % self.cfg.overflow_check_every == 0:
            self.sim.check_overflow()
        done = self.termination.done_torch.bool()
        extras = {"time_outs": self.termination.timeout_torch.bool(), "episode_sums": self._episode_log(done)}
        return self._obs_dict(), self.reward_t, done, extras

    # ---- the step, as Warp launches only (captured on the GPU) -------------------------------------------
    def _step_kernels(self) -> None:
        sim, k, idx, n = self.sim, self.k, self.idx, self.num_envs
        d, task = sim.d, self.cfg.task
        wp.launch(
            KT.apply_action,
            dim=(n, self.num_actions),
            inputs=[k["actuator_id"], k["default_joint_pos"], k["action_scale"], self.action_in],
            outputs=[self.action, self.last_action, d.ctrl],
        )
        for _ in range(task.decimation):
            mjw.step(sim.m, d)
            wp.launch(
                KT.air_time,
                dim=(n, len(idx.foot_siteid)),
                inputs=[self.physics_dt, k["foot_found_adr"], d.sensordata],
                outputs=[self.air, self.contact],
            )
        wp.launch(episode_kernels.episode_step_count, dim=n, outputs=[self.episode_step])
        self.termination.compute(d.qpos, self.episode_step)
        done = self.termination.done
        self._rewards()
        ev = task.events
        wp.launch(
            KT.push,
            dim=n,
            inputs=[
                int(ev.seed) * 7919 + int(self.cfg.seed) + _SALT_PUSH,
                self.dt,
                idx.base_qposadr,
                idx.base_dofadr,
                *ev.push_interval_s,
                wp.vec3(*ev.push_lin),
                wp.vec3(*ev.push_ang),
                d.qpos,
            ],
            outputs=[self.rng["push"], self.push_time, d.qvel],
        )
        wp.launch(
            episode_kernels.finish_episodes,
            dim=n,
            inputs=[done, self.episode_sum],
            outputs=[self.episode_step, self.episode_start, self.finished_sum, self.finished_len],
        )
        self._reset_masked(done)
        if self.cfg.forward_each_step:
            mjw.forward(sim.m, d)
        self._commands(done)
        self._observe()

    def _rewards(self) -> None:
        k, idx, r, d = self.k, self.idx, self.cfg.task.rewards, self.sim.d
        wp.launch(
            KS.rewards,
            dim=self.num_envs,
            inputs=[
                idx.base_qposadr,
                idx.base_dofadr,
                idx.base_bodyid,
                k["joint_qposadr"],
                k["default_joint_pos"],
                k["soft_lo"],
                k["soft_hi"],
                k["is_calf"],
                k["foot_siteid"],
                k["foot_bodyid"],
                k["foot_found_adr"],
                k["foot_force_adr"],
                r.std2_track_linear_velocity,
                r.std2_track_angular_velocity,
                r.std2_upright,
                k["pose_std"],
                r.walking_threshold,
                r.running_threshold,
                r.target_height,
                r.command_threshold,
                self.dt,
                d.qpos,
                d.qvel,
                d.cvel,
                d.subtree_com,
                d.site_xpos,
                d.sensordata,
                self.command,
                self.action,
                self.last_action,
                self.contact,
            ],
            outputs=[self.peak, self.terms],
        )
        wp.launch(
            reward_sum,
            dim=self.num_envs,
            inputs=[k["weights"], k["term_dt"], k["term_group"], 0, self.terms],
            outputs=[self.reward, self.group_reward, self.episode_sum],
        )

    def _reset_masked(self, mask: wp.array) -> None:
        sim, k, idx, ev, n = self.sim, self.k, self.idx, self.cfg.task.events, self.num_envs
        wp.launch(
            KT.reset_task,
            dim=n,
            inputs=[
                int(ev.seed) * 7919 + int(self.cfg.seed) + _SALT_RESET,
                idx.base_qposadr,
                k["joint_qposadr"],
                k["home_qpos"],
                ev.reset_xy,
                *ev.reset_z,
                ev.reset_yaw,
                *ev.push_interval_s,
                mask,
            ],
            outputs=[
                self.rng["reset"],
                sim.reset_qpos,
                self.action,
                self.last_action,
                self.air,
                self.contact,
                self.peak,
                self.episode_sum,
                self.push_time,
            ],
        )
        wp.launch(
            episode_kernels.reset_state_kernel,
            dim=n,
            inputs=[sim.mjm.nq, sim.mjm.nv, sim.mjm.nu, mask, sim.reset_qpos, sim.home_ctrl],
            outputs=[sim.d.qpos, sim.d.qvel, sim.d.ctrl, sim.d.qacc_warmstart],
        )

    def _commands(self, reset_mask: wp.array) -> None:
        c, k = self.cfg.task.commands, self.k
        wp.launch(
            KT.command_step,
            dim=self.num_envs,
            inputs=[
                int(c.seed) * 7919 + int(self.cfg.seed),
                self.dt,
                self.idx.base_qposadr,
                *c.resampling_time,
                k["command_ranges"],
                *c.heading,
                c.rel_standing_envs,
                c.rel_heading_envs,
                c.rel_forward_envs,
                c.heading_control_stiffness,
                self.sim.d.qpos,
                reset_mask,
            ],
            outputs=[self.rng["cmd"], self.cmd_time, self.heading_target, self.cmd_flags, self.command],
        )

    def _observe(self) -> None:
        k, idx, d = self.k, self.idx, self.sim.d
        wp.launch(
            KS.observations,
            dim=self.num_envs,
            inputs=[
                int(self.cfg.task.events.seed) * 7919 + int(self.cfg.seed) + _SALT_OBS,
                idx.base_qposadr,
                k["joint_qposadr"],
                k["joint_dofadr"],
                k["default_joint_pos"],
                idx.imu_lin_vel_adr,
                idx.imu_ang_vel_adr,
                k["foot_siteid"],
                k["foot_found_adr"],
                k["foot_force_adr"],
                k["noise"],
                d.qpos,
                d.qvel,
                d.site_xpos,
                d.sensordata,
                self.encoder_bias,
                self.action,
                self.command,
                self.air,
            ],
            outputs=[self.rng["obs"], self.actor, self.critic],
        )

    # ---- host side ----------------------------------------------------------------------------------------
    def _obs_dict(self) -> dict[str, torch.Tensor]:
        return {"policy": self.actor_t, "critic": self.critic_t}

    def _episode_log(self, done: torch.Tensor) -> dict[str, tuple[torch.Tensor, torch.Tensor]]:
        """Per-second averages of each weighted reward term over the episodes that ended at this step, as
        (sum, count) device tensors (masked reductions, no host sync)."""
        mask = done.to(torch.float32)
        seconds = (self.finished_len_t.to(torch.float32) * self.dt).clamp(min=self.dt)
        per_second = self.finished_sum_t * (mask / seconds)[:, None]
        sums, count = per_second.sum(0), mask.sum()
        return {name: (sums[i], count) for i, name in enumerate(KS.REWARD_TERMS)}
