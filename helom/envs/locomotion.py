"""The locomotion core shared by the Controller and the Planner tasks: Daisy in N worlds.

`LocomotionCore` holds what both tasks step the same way: the mujoco_warp simulator, the action
mapping (joint targets from the Controller network's actions), the Controller observation o_t^c,
masked resets (start pose, physics state, previous action, Table IV randomization) and the physics
step. A task composes its step from these public calls:

    core.apply_action()      action_in (N, 18) -> clipped action, joint targets (ctrl)
    core.simulate()          `decimation` physics substeps
    core.end_step()          the previous action <- this step's action (an observation)
    core.reset_worlds(mask)  new episodes where mask != 0
    core.observe(command)    o_t^c from the state, the previous action and a (N, 9) command buffer

Each call is Warp launches only (no host sync, no allocation), so a task can capture its whole
step into one graph (`helom.sim.graph.CapturedStep`). `ControllerEnv` is the core plus the
Controller's Table III rewards, terminations and commands; `PlannerEnv` holds a core and drives it
with its own commands and the frozen Controller network.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import mujoco
import numpy as np
import torch
import warp as wp

from helom.deploy.sidecar import home_foot_positions
from helom.model.daisy import JOINT_NAMES
from helom.model.scene import SceneConfig
from helom.sim.batched import RANDOMIZED_FIELDS, BatchedSim, SimConfig
from kernels import episode as episode_kernels
from kernels import rows as row_kernels
from kernels.commands import COMMAND_LAYOUT, command_default
from kernels.domain_rand import DomainRandConfig, DomainRandomizer
from kernels.observations import ControllerObs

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
class LocomotionConfig:
    """What the locomotion core reads (ControllerEnvConfig extends it with the Controller task)."""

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
    randomization: DomainRandConfig = field(default_factory=DomainRandConfig)
    """Table IV ranges."""
    nconmax: int = 32
    """Contacts allocated per world (robot alone: 6 feet, more when links touch the ground)."""
    njmax: int = 160
    """Constraint rows allocated per world."""
    overflow_check_every: int = 50
    """Check the simulator's buffers every N steps (one host sync)."""


def stagger_first_episodes(
    episode_step: wp.array, episode_start: wp.array, max_steps: int, seed: int
) -> None:
    """Start each world at a seeded random step in [0, max_steps) of its first episode (episode_start
    keeps the offset, so the episode's own time and length still count from 0). Without it every world
    of a fresh env times out on the same step, for ever after: each such step is a spike in the returns
    and the value loss, and the adaptive learning rate collapses there."""
    gen = torch.Generator().manual_seed(int(seed))
    start = torch.randint(0, max_steps, (episode_step.shape[0],), generator=gen, dtype=torch.int32)
    wp.to_torch(episode_step).copy_(start)
    wp.to_torch(episode_start).copy_(start)


class LocomotionCore:
    """Daisy in `cfg.num_envs` worlds of `scene` (module doc for the step API).

    `randomize_ground`: Table IV friction also applies to the ground (the Controller task); the
    Planner gives the ground its friction from the object table instead.
    """

    def __init__(
        self, cfg: LocomotionConfig, scene: SceneConfig | None = None, *, randomize_ground: bool = True
    ):
        seed = int(cfg.seed)
        # Each random stream gets its own seed so that changing one never shifts another.
        cfg.randomization = replace(cfg.randomization, seed=seed * 7919 + 2)
        self._init_seed = seed * 7919 + 3
        self.sim = BatchedSim(
            SimConfig(
                nworld=cfg.num_envs,
                device=cfg.device,
                nconmax=cfg.nconmax,
                njmax=cfg.njmax,
                use_graph=False,
                scene=scene or SceneConfig(with_object=False),
            )
        )
        self.cfg = cfg
        sim, mjm, n = self.sim, self.sim.mjm, cfg.num_envs
        self.num_envs, self.num_actions = n, mjm.nu
        self.device = sim.torch_device
        self.dt = mjm.opt.timestep * sim.cfg.decimation
        dev = sim.device

        obj = mujoco.mjtObj
        self.base_bodyid = base = sim.name2id(obj.mjOBJ_BODY, "base")
        root = mjm.body_jntadr[base]
        self.base_qposadr, self.base_dofadr = int(mjm.jnt_qposadr[root]), int(mjm.jnt_dofadr[root])
        joints = [sim.name2id(obj.mjOBJ_JOINT, j) for j in JOINT_NAMES]
        self.joint_qposadr = np.array([mjm.jnt_qposadr[j] for j in joints])
        self.joint_dofadr = np.array([mjm.jnt_dofadr[j] for j in joints])
        self.actuator_id = np.array([sim.name2id(obj.mjOBJ_ACTUATOR, j) for j in JOINT_NAMES])
        self.default_joint_pos = mjm.key_ctrl[sim.home_key][self.actuator_id].astype(np.float32)
        self.foot_siteid = [sim.name2id(obj.mjOBJ_SITE, f) for f in ALL_FEET]
        self.foot_touch_adr = [mjm.sensor_adr[sim.name2id(obj.mjOBJ_SENSOR, f + "_touch")] for f in ALL_FEET]
        # (6, 3) base frame, joints at their home targets (not the sagged keyframe angles); the
        # deployment sidecar computes its default command with the same function
        self.default_foot_pos = home_foot_positions(
            mjm, "root", JOINT_NAMES, self.default_joint_pos, ALL_FEET
        ).astype(np.float32)
        self.default_command = command_default(self.default_foot_pos[:2])[0]
        """(9,) u_cmd at rest: zero velocity, front feet at their default base-frame positions."""

        with wp.ScopedDevice(dev):
            self.action_in = wp.zeros((n, self.num_actions), dtype=float)
            self.action = wp.zeros((n, self.num_actions), dtype=float)
            self.last_action = wp.zeros((n, self.num_actions), dtype=float)
            self.init_counter = wp.zeros(n, dtype=int)
            self.nonfinite = wp.zeros(n, dtype=int)
            self.nonfinite_total = wp.zeros(1, dtype=int)
            self.default_joint_pos_wp = wp.array(self.default_joint_pos, dtype=float)
            self.actuator_id_wp = wp.array(self.actuator_id, dtype=int)
            self.joint_qposadr_wp = wp.array(self.joint_qposadr, dtype=int)
            self.home_qpos = wp.array(mjm.key_qpos[sim.home_key], dtype=float)
        # Table IV randomizes the robot (and, for the Controller, the ground it walks on), never an object.
        self.robot_bodies = [b for b in range(1, mjm.nbody) if mjm.body_rootid[b] == base]
        robot_geoms = [
            g
            for g in range(mjm.ngeom)
            if mjm.geom_bodyid[g] in self.robot_bodies or (randomize_ground and mjm.geom_bodyid[g] == 0)
        ]
        self.randomizer = DomainRandomizer(
            sim.m,
            n,
            cfg.randomization,
            com_bodyid=base,
            geom_id=robot_geoms,
            body_id=self.robot_bodies,
            device=dev,
        )
        ncmd = len(COMMAND_LAYOUT)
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
        # torch side: views created once (never rebound)
        self.action_in_t = wp.to_torch(self.action_in)
        self.nonfinite_t = wp.to_torch(self.nonfinite)
        self.nonfinite_total_t = wp.to_torch(self.nonfinite_total)
        self._steps = 0
        if sim.device != "cpu":
            # torch and Warp share one stream, so torch's writes of actions and reads of observations
            # are ordered with the Warp launches without any explicit synchronization.
            torch.cuda.set_stream(wp.stream_to_torch(wp.get_stream(dev)))

    # ---- the step, as Warp launches only (captured by the task) --------------------------------------
    def apply_action(self) -> None:
        """Joint targets from `action_in`: ctrl = q_default + scale * clip(a); `action` = the clipped a."""
        wp.launch(
            episode_kernels.apply_action,
            dim=(self.num_envs, self.num_actions),
            inputs=[
                self.actuator_id_wp,
                self.default_joint_pos_wp,
                self.cfg.action_scale,
                self.cfg.action_clip,
                self.action_in,
            ],
            outputs=[self.action, self.sim.d.ctrl],
        )

    def simulate(self) -> None:
        """The physics substeps of one control step."""
        self.sim.substeps()

    def find_nonfinite(self) -> None:
        """`nonfinite[w]` = 1 where the physics state went NaN/Inf this step (counted in nonfinite_total).

        The task then ends those episodes (`kernels.end_nonfinite`) so that the reset restarts them."""
        wp.launch(
            episode_kernels.find_nonfinite,
            dim=self.num_envs,
            inputs=[self.sim.d.qpos, self.sim.d.qvel],
            outputs=[self.nonfinite, self.nonfinite_total],
        )

    def end_step(self) -> None:
        """The previous action (observed next step) becomes this step's clipped action."""
        wp.launch(
            row_kernels.copy_rows,
            dim=(self.num_envs, self.num_actions),
            inputs=[self.action],
            outputs=[self.last_action],
        )

    def reset_worlds(self, mask: wp.array) -> None:
        """New episodes where mask != 0: start pose (home, random yaw, joint noise), zero velocities and
        previous action, home joint targets, and Table IV randomization (when `domain_rand`)."""
        sim, cfg = self.sim, self.cfg
        wp.launch(
            episode_kernels.initial_state,
            dim=self.num_envs,
            inputs=[
                self._init_seed,
                self.base_qposadr,
                self.joint_qposadr_wp,
                cfg.init_yaw_range,
                cfg.init_joint_noise,
                self.home_qpos,
                mask,
            ],
            outputs=[self.init_counter, sim.reset_qpos, self.last_action],
        )
        wp.launch(
            episode_kernels.reset_state_kernel,
            dim=self.num_envs,
            inputs=[sim.mjm.nq, sim.mjm.nv, sim.mjm.nu, mask, sim.reset_qpos, sim.home_ctrl],
            outputs=[sim.d.qpos, sim.d.qvel, sim.d.ctrl, sim.d.qacc_warmstart],
        )
        if cfg.domain_rand:
            self.randomizer.randomize(mask)

    def observe(self, command: wp.array) -> None:
        """o_t^c (`obs.obs`) from the current state, the previous action and `command` (N, 9)."""
        d = self.sim.d
        self.obs.compute(d.qpos, d.qvel, self.last_action, command)

    # ---- host side ----------------------------------------------------------------------------------
    def count_step(self) -> None:
        """Call once per env step (outside any graph): checks the simulator's buffers every
        `overflow_check_every` steps (one host sync)."""
        self._steps += 1
        if self._steps % self.cfg.overflow_check_every == 0:
            self.sim.check_overflow()

    def state_arrays(self) -> dict[str, wp.array]:
        """The core's state for checkpoints (keys as ControllerEnv has always saved them)."""
        d, m = self.sim.d, self.sim.m
        out = {
            "qpos": d.qpos,
            "qvel": d.qvel,
            "ctrl": d.ctrl,
            "qacc_warmstart": d.qacc_warmstart,
            "last_action": self.last_action,
            "init_counter": self.init_counter,
            "dr_params": self.randomizer.params,
            "dr_rng": self.randomizer.rng_counter,
        }
        for name in RANDOMIZED_FIELDS:
            out["model." + name] = getattr(m, name)
        return out

    def export_info(self) -> dict:
        """Deployment facts of a policy driving this core (the JSON sidecar read by helom.deploy)."""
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
