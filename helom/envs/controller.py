"""The Controller task (paper III-B): Daisy tracks base-velocity and front-foot commands.

Everything between "actions in" and "observations out" is Warp: the action mapping, the physics
substeps, the generic kernels of `kernels/` (observations, rewards, terminations, commands, domain
randomization) and the task kernels of `helom.envs.kernels`. On a GPU the whole step is captured once
into a CUDA graph; torch talks to it only through zero-copy views that are never rebound.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

import mujoco
import numpy as np
import torch
import warp as wp

from helom.deploy.sidecar import home_foot_positions
from helom.envs import kernels as K
from helom.model.daisy import JOINT_NAMES
from helom.model.scene import SceneConfig
from helom.sim.batched import RANDOMIZED_FIELDS, BatchedSim, SimConfig
from helom.sim.device import cuda_graphs_enabled
from helom.sim.reset import reset_state_kernel
from kernels.commands import CommandConfig, CommandSampler, command_default
from kernels.domain_rand import DomainRandConfig, DomainRandomizer
from kernels.observations import ControllerObs, FootPosBase, PrivilegedObs
from kernels.rewards import (
    REWARD_TERMS,
    ControllerReward,
    ControllerRewardConfig,
    Termination,
    TerminationConfig,
)

FRONT_FEET = ("L1_foot", "L2_foot")  # the two pushing legs (left front, right front)
ALL_FEET = tuple(f"L{n}_foot" for n in range(1, 7))


@dataclass
class ObsScales:
    """Per-group observation scales (legged_gym conventions); the JSON sidecar records them."""

    ang_vel: float = 0.25
    """Base angular velocity (rad/s)."""
    gravity: float = 1.0
    """Projected gravity (unit vector)."""
    joint_pos: float = 1.0
    """Joint position relative to default (rad)."""
    joint_vel: float = 0.05
    """Joint velocity (rad/s)."""
    action: float = 1.0
    """Previous action."""
    command: float = 1.0
    """Command (m/s, rad/s, m)."""

    def vector(self, nj: int, ncmd: int) -> np.ndarray:
        s = [self.ang_vel] * 3 + [self.gravity] * 3 + [self.joint_pos] * nj + [self.joint_vel] * nj
        return np.asarray(s + [self.action] * nj + [self.command] * ncmd, np.float32)


@dataclass
class ControllerEnvConfig:
    num_envs: int = 64
    """Parallel environments (worlds)."""
    device: str = "cpu"
    """'cpu', 'cuda' or 'cuda:N'."""
    seed: int = 0
    """Seed of every Warp random stream of the task (commands, randomization, initial states)."""
    action_scale: float = 0.25
    """Joint target = q_default + action_scale * clip(a) (rad per unit action)."""
    action_clip: float = 10.0
    """Actions are clipped to [-action_clip, action_clip] before scaling."""
    init_yaw_range: float = 3.14159
    """Initial base yaw is U(-range, range) (rad)."""
    init_joint_noise: float = 0.05
    """Initial joint angles are home + U(-noise, noise) (rad)."""
    domain_rand: bool = True
    """Apply Table IV randomization at every reset."""
    obs_scales: ObsScales = field(default_factory=ObsScales)
    """Observation scaling."""
    rewards: ControllerRewardConfig = field(default_factory=ControllerRewardConfig)
    """Table III weights and kernel constants."""
    termination: TerminationConfig = field(default_factory=TerminationConfig)
    """Termination thresholds and episode length."""
    commands: CommandConfig = field(default_factory=CommandConfig)
    """Command ranges (III-C.1) and resampling."""
    randomization: DomainRandConfig = field(default_factory=DomainRandConfig)
    """Table IV ranges."""
    nconmax: int = 32
    """Contacts allocated per world (robot alone: 6 feet, more when links touch the ground)."""
    njmax: int = 160
    """Constraint rows allocated per world."""
    overflow_check_every: int = 50
    """Check the simulator's buffers every N steps (one host sync)."""
    stagger_episodes: bool = True
    """At reset(), start each env at a random step of its first episode, so time-outs don't synchronize."""
    external_commands: bool = False
    """Commands come from outside (the Planner writes `commands.command`); no sampling or resampling."""


class ControllerEnv:
    """Batched Controller task implementing helom.rl.env.VecEnv."""

    def __init__(self, cfg: ControllerEnvConfig, scene: SceneConfig | None = None):
        self.cfg = cfg
        seed = int(cfg.seed)
        # Each random stream gets its own seed so that changing one never shifts another.
        cfg.commands = _with_seed(cfg.commands, seed * 7919 + 1)
        cfg.randomization = _with_seed(cfg.randomization, seed * 7919 + 2)
        scene = scene or SceneConfig(with_object=False)
        self.sim = BatchedSim(
            SimConfig(
                nworld=cfg.num_envs,
                device=cfg.device,
                nconmax=cfg.nconmax,
                njmax=cfg.njmax,
                use_graph=False,
                scene=scene,
            )
        )
        sim, mjm, n = self.sim, self.sim.mjm, cfg.num_envs
        self.num_envs, self.num_actions = n, mjm.nu
        self.device = sim.torch_device
        self.dt = mjm.opt.timestep * sim.cfg.decimation
        self.max_episode_length = cfg.termination.max_episode_steps
        dev = sim.device

        obj = mujoco.mjtObj
        base = sim.name2id(obj.mjOBJ_BODY, "base")
        root = mjm.body_jntadr[base]
        self.base_qposadr, self.base_dofadr = int(mjm.jnt_qposadr[root]), int(mjm.jnt_dofadr[root])
        joints = [sim.name2id(obj.mjOBJ_JOINT, j) for j in JOINT_NAMES]
        self.joint_qposadr = np.array([mjm.jnt_qposadr[j] for j in joints])
        self.joint_dofadr = np.array([mjm.jnt_dofadr[j] for j in joints])
        self.actuator_id = np.array([sim.name2id(obj.mjOBJ_ACTUATOR, j) for j in JOINT_NAMES])
        self.default_joint_pos = mjm.key_ctrl[sim.home_key][self.actuator_id].astype(np.float32)
        foot_sites = [sim.name2id(obj.mjOBJ_SITE, f) for f in ALL_FEET]
        touch = [mjm.sensor_adr[sim.name2id(obj.mjOBJ_SENSOR, f + "_touch")] for f in ALL_FEET]
        # (6, 3) base frame, joints at their home targets (not the sagged keyframe angles); the
        # deployment sidecar computes its default command with the same function
        self.default_foot_pos = home_foot_positions(
            mjm, "root", JOINT_NAMES, self.default_joint_pos, ALL_FEET
        ).astype(np.float32)

        with wp.ScopedDevice(dev):
            self.action_in = wp.zeros((n, self.num_actions), dtype=float)
            self.action = wp.zeros((n, self.num_actions), dtype=float)
            self.last_action = wp.zeros((n, self.num_actions), dtype=float)
            self.episode_step = wp.zeros(n, dtype=int)
            self.episode_start = wp.zeros(n, dtype=int)  # episode_step at the episode's start (stagger)
            self.finished_sum = wp.zeros((n, len(REWARD_TERMS)), dtype=float)
            self.finished_len = wp.zeros(n, dtype=int)
            self.init_counter = wp.zeros(n, dtype=int)
            self.default_joint_pos_wp = wp.array(self.default_joint_pos, dtype=float)
            self.actuator_id_wp = wp.array(self.actuator_id, dtype=int)
            self.joint_qposadr_wp = wp.array(self.joint_qposadr, dtype=int)
            self.home_qpos = wp.array(mjm.key_qpos[sim.home_key], dtype=float)
        self.commands = CommandSampler(
            n, cfg.commands, cmd_default=command_default(self.default_foot_pos[:2]), device=dev
        )
        # Table IV randomizes the robot (and the ground it walks on), never the object of a Planner scene.
        robot_bodies = [b for b in range(1, mjm.nbody) if mjm.body_rootid[b] == base]
        robot_geoms = [
            g for g in range(mjm.ngeom) if mjm.geom_bodyid[g] in robot_bodies or mjm.geom_bodyid[g] == 0
        ]
        self.randomizer = DomainRandomizer(
            sim.m,
            n,
            cfg.randomization,
            com_bodyid=base,
            geom_id=robot_geoms,
            body_id=robot_bodies,
            device=dev,
        )
        self.feet = FootPosBase(n, base_bodyid=base, foot_siteid=foot_sites, device=dev)
        ncmd = self.commands.ncmd
        self.obs = ControllerObs(
            n,
            base_qposadr=self.base_qposadr,
            base_dofadr=self.base_dofadr,
            joint_qposadr=self.joint_qposadr,
            joint_dofadr=self.joint_dofadr,
            default_joint_pos=self.default_joint_pos,
            ncmd=ncmd,
            obs_scale=cfg.obs_scales.vector(len(joints), ncmd),
            device=dev,
        )
        self.priv = PrivilegedObs(
            n,
            base_qposadr=self.base_qposadr,
            base_dofadr=self.base_dofadr,
            foot_touch_adr=touch,
            nparam=self.randomizer.params.shape[1],
            device=dev,
        )
        self.reward = ControllerReward(
            n,
            cfg.rewards,
            base_qposadr=self.base_qposadr,
            base_dofadr=self.base_dofadr,
            joint_qposadr=self.joint_qposadr,
            joint_dofadr=self.joint_dofadr,
            default_joint_pos=self.default_joint_pos,
            tracked_foot=[0, 1],
            lift_touch_adr=touch[:2],
            actuator_id=self.actuator_id,
            device=dev,
        )
        self.termination = Termination(n, cfg.termination, base_qposadr=self.base_qposadr, device=dev)

        # torch side: views created once (never rebound)
        self.action_in_t = wp.to_torch(self.action_in)
        self.finished_sum_t = wp.to_torch(self.finished_sum)
        self.finished_len_t = wp.to_torch(self.finished_len)
        self.obs_dims = {
            "policy": self.obs.nobs,
            "critic": self.obs.nobs + self.priv.npriv,
            "estimator_target": 3,
        }
        self._critic = torch.zeros((n, self.obs_dims["critic"]), device=self.device)
        self._graph = None
        self._use_graph = cuda_graphs_enabled(dev)
        self._steps = 0
        if self._use_graph:
            # torch and Warp share one stream, so torch's writes of actions and reads of observations
            # are ordered with the graph launches without any explicit synchronization.
            torch.cuda.set_stream(wp.stream_to_torch(wp.get_stream(dev)))

    # ---- VecEnv -------------------------------------------------------------------------------------
    def reset(self) -> dict[str, torch.Tensor]:
        with wp.ScopedDevice(self.sim.device):
            mask = self.termination.done
            mask.fill_(1)
            self._reset_worlds(mask)
            # New episodes: the time-limit counter, the command-resample timer and the previous action
            # (an observation) start over, as they do for a world reset inside step().
            self.episode_step.zero_()
            self.episode_start.zero_()
            self.last_action.zero_()
            self.commands.timer.zero_()
            if not self.cfg.external_commands:
                self.commands.resample(mask)
            self._observe()
        # Spread the first episodes over the time limit: otherwise every env times out on the same step,
        # for ever after, and each of those steps is a spike in the returns and the value loss.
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
        with wp.ScopedDevice(self.sim.device):
            if not self._use_graph:
                self._step_kernels()
            else:
                if self._graph is None:
                    self._step_kernels()  # compile everything before capturing
                    with wp.ScopedCapture() as capture:
                        self._step_kernels()
                    self._graph = capture.graph
                else:
                    wp.capture_launch(self._graph)
        self._steps += 1
        if self._steps % self.cfg.overflow_check_every == 0:
            self.sim.check_overflow()
        done = self.termination.done_torch.bool()
        extras = {"time_outs": self.termination.timeout_torch.bool(), "episode_sums": self._episode_log(done)}
        return self._obs_dict(), self.reward.reward_torch, done, extras

    # ---- the step, as Warp launches only (captured on the GPU) ---------------------------------------
    def _step_kernels(self) -> None:
        sim, n, nu = self.sim, self.num_envs, self.num_actions
        wp.launch(
            K.apply_action,
            dim=(n, nu),
            inputs=[
                self.actuator_id_wp,
                self.default_joint_pos_wp,
                self.cfg.action_scale,
                self.cfg.action_clip,
                self.action_in,
            ],
            outputs=[self.action, sim.d.ctrl],
        )
        sim._substeps()
        wp.launch(K.episode_step_count, dim=n, outputs=[self.episode_step])
        d = sim.d
        self.feet.compute(d.xpos, d.xquat, d.site_xpos)
        self.reward.compute(
            d.qpos,
            d.qvel,
            self.feet.foot_pos,
            self.commands.command,
            d.sensordata,
            d.actuator_force,
            self.action,
            self.last_action,
        )
        wp.launch(K.copy_rows, dim=(n, nu), inputs=[self.action], outputs=[self.last_action])
        self.termination.compute(d.qpos, self.episode_step)
        done = self.termination.done
        wp.launch(
            K.finish_episodes,
            dim=n,
            inputs=[done, self.reward.episode_sum],
            outputs=[
                self.episode_step,
                self.episode_start,
                self.finished_sum,
                self.finished_len,
                self.last_action,
            ],
        )
        self._reset_worlds(done)
        if not self.cfg.external_commands:
            self.commands.step(done)
        self._observe()

    def _reset_worlds(self, mask: wp.array) -> None:
        sim = self.sim
        wp.launch(
            K.initial_state,
            dim=self.num_envs,
            inputs=[
                int(self.cfg.seed) * 7919 + 3,
                self.base_qposadr,
                self.joint_qposadr_wp,
                self.cfg.init_yaw_range,
                self.cfg.init_joint_noise,
                self.home_qpos,
                mask,
            ],
            outputs=[self.init_counter, sim.reset_qpos],
        )
        wp.launch(
            reset_state_kernel,
            dim=self.num_envs,
            inputs=[sim.mjm.nq, sim.mjm.nv, sim.mjm.nu, mask, sim.reset_qpos, sim.home_ctrl],
            outputs=[sim.d.qpos, sim.d.qvel, sim.d.ctrl, sim.d.qacc_warmstart],
        )
        if self.cfg.domain_rand:
            self.randomizer.randomize(mask)
        self.reward.reset(mask, sim.d.qvel)

    def observe(self) -> None:
        """Recompute the observations from the current state (e.g. after an external command change)."""
        with wp.ScopedDevice(self.sim.device):
            self._observe()

    def _observe(self) -> None:
        d = self.sim.d
        self.obs.compute(d.qpos, d.qvel, self.last_action, self.commands.command)
        self.priv.compute(d.qpos, d.qvel, d.sensordata, self.randomizer.params)

    def _obs_dict(self) -> dict[str, torch.Tensor]:
        policy = self.obs.obs_torch
        priv = self.priv.priv_torch
        self._critic[:, : policy.shape[1]].copy_(policy)
        self._critic[:, policy.shape[1] :].copy_(priv)
        return {"policy": policy, "critic": self._critic, "estimator_target": priv[:, 0:3]}

    def _episode_log(self, done: torch.Tensor) -> dict[str, tuple[torch.Tensor, torch.Tensor]]:
        """Per-second averages of each reward term over the episodes that ended at this step, as
        (sum, count) device tensors: masked reductions, no host sync (the runner divides once)."""
        mask = done.to(torch.float32)
        seconds = (self.finished_len_t.to(torch.float32) * self.dt).clamp(min=self.dt)
        per_second = self.finished_sum_t * (mask / seconds)[:, None]
        sums, count = per_second.sum(0), mask.sum()
        return {name: (sums[k], count) for k, name in enumerate(REWARD_TERMS)}

    # ---- helpers ------------------------------------------------------------------------------------
    def set_command_ranges(self, low: np.ndarray, high: np.ndarray) -> None:
        """Evaluation ranges (offsets from the default command, (9,) each)."""
        self.commands.set_ranges(low, high)

    def export_info(self) -> dict:
        """Deployment facts for the policy's JSON sidecar (read by helom.deploy)."""
        from helom.deploy.sidecar import build_sidecar_from_model

        return build_sidecar_from_model(
            self.sim.mjm,
            self.obs.obs_scale.numpy(),
            self.cfg.action_scale,
            self.cfg.action_clip,
            control_rate_hz=1.0 / self.dt,
            joint_names=JOINT_NAMES,
            base_joint="root",
            foot_sites=ALL_FEET,
            history_length=11,
        ).env_info()

    def state_dict(self) -> dict:
        arrays = self._state_arrays()
        return {k: wp.to_torch(a).clone().cpu() for k, a in arrays.items()}

    def load_state_dict(self, state: dict) -> None:
        for k, a in self._state_arrays().items():
            if k == "episode_start" and k not in state:  # checkpoints written before it existed
                wp.to_torch(a).zero_()
                continue
            wp.to_torch(a).copy_(state[k])

    def _state_arrays(self) -> dict[str, wp.array]:
        d, m = self.sim.d, self.sim.m
        out = {
            "qpos": d.qpos,
            "qvel": d.qvel,
            "ctrl": d.ctrl,
            "qacc_warmstart": d.qacc_warmstart,
            "last_action": self.last_action,
            "episode_step": self.episode_step,
            "episode_start": self.episode_start,
            "init_counter": self.init_counter,
            "command": self.commands.command,
            "command_timer": self.commands.timer,
            "command_rng": self.commands.rng_counter,
            "dr_params": self.randomizer.params,
            "dr_rng": self.randomizer.rng_counter,
            "prev_qvel": self.reward.prev_qvel,
            "episode_sum": self.reward.episode_sum,
        }
        for name in RANDOMIZED_FIELDS:
            out["model." + name] = getattr(m, name)
        return out

    def config_dict(self) -> dict:
        return asdict(self.cfg)


def _with_seed(cfg, seed: int):
    return replace(cfg, seed=seed)
