"""The Controller task (paper III-B): Daisy tracks base-velocity and front-foot commands.

`ControllerEnv` is the locomotion core (`helom.envs.locomotion`: simulator, action mapping, o_t^c,
masked resets) plus the Controller's own parts: the Table III rewards, the terminations, the
command sampler and the privileged critic observation. Everything between "actions in" and
"observations out" is Warp; on a GPU the whole step is captured once into a CUDA graph
(`helom.sim.graph`), and torch talks to it only through zero-copy views that are never rebound.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace

import numpy as np
import torch
import warp as wp

from helom.envs.locomotion import (
    ALL_FEET,
    FRONT_FEET,
    LocomotionConfig,
    LocomotionCore,
    ObsScales,
    stagger_first_episodes,
)
from helom.model.scene import SceneConfig
from helom.sim.graph import CapturedStep
from kernels import episode as episode_kernels
from kernels.commands import CommandConfig, CommandSampler
from kernels.observations import FootPosBase, PrivilegedObs
from kernels.reward_table import RewardTerm
from kernels.rewards import (
    CONTROLLER_TERMS,
    ControllerReward,
    ControllerRewardConfig,
    Termination,
    TerminationConfig,
)

__all__ = ["ALL_FEET", "FRONT_FEET", "ControllerEnv", "ControllerEnvConfig", "ObsScales"]


@dataclass
class ControllerEnvConfig(LocomotionConfig):
    """The locomotion core's fields (LocomotionConfig) and the Controller task's."""

    rewards: ControllerRewardConfig = field(default_factory=ControllerRewardConfig)
    """Table III weights and kernel constants."""
    termination: TerminationConfig = field(default_factory=TerminationConfig)
    """Termination thresholds and episode length."""
    commands: CommandConfig = field(default_factory=CommandConfig)
    """Command ranges (III-C.1) and resampling."""
    stagger_episodes: bool = True
    """At reset(), start each env at a random step of its first episode, so time-outs don't synchronize."""
    external_commands: bool = False
    """Commands come from outside (a caller writes `commands.command`); no sampling or resampling."""


class ControllerEnv(LocomotionCore):
    """Batched Controller task implementing helom.rl.env.VecEnv.

    `reward_terms`: the reward table (kernels.rewards.CONTROLLER_TERMS, Table III); the rewards, the
    episode sums and the logged names all follow it.
    """

    def __init__(
        self,
        cfg: ControllerEnvConfig,
        scene: SceneConfig | None = None,
        *,
        reward_terms: Sequence[RewardTerm] = CONTROLLER_TERMS,
    ):
        # Each random stream gets its own seed so that changing one never shifts another.
        cfg.commands = replace(cfg.commands, seed=int(cfg.seed) * 7919 + 1)
        super().__init__(cfg, scene, randomize_ground=True)
        self.cfg: ControllerEnvConfig = cfg
        sim, n, dev = self.sim, cfg.num_envs, self.sim.device
        self.max_episode_length = cfg.termination.max_episode_steps

        with wp.ScopedDevice(dev):
            self.episode_step = wp.zeros(n, dtype=int)
            self.episode_start = wp.zeros(n, dtype=int)  # episode_step at the episode's start (stagger)
            self.finished_len = wp.zeros(n, dtype=int)
        self.commands = CommandSampler(n, cfg.commands, cmd_default=self.default_command[None], device=dev)
        self.feet = FootPosBase(n, base_bodyid=self.base_bodyid, foot_siteid=self.foot_siteid, device=dev)
        self.priv = PrivilegedObs(
            n,
            base_qposadr=self.base_qposadr,
            base_dofadr=self.base_dofadr,
            foot_touch_adr=self.foot_touch_adr,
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
            lift_touch_adr=self.foot_touch_adr[:2],
            actuator_id=self.actuator_id,
            terms=reward_terms,
            device=dev,
        )
        with wp.ScopedDevice(dev):  # the sums of each world's last finished episode, one per term
            self.finished_sum = wp.zeros((n, len(self.reward.names)), dtype=float)
        self.termination = Termination(n, cfg.termination, base_qposadr=self.base_qposadr, device=dev)

        # torch side: views created once (never rebound)
        self.finished_sum_t = wp.to_torch(self.finished_sum)
        self.finished_len_t = wp.to_torch(self.finished_len)
        self.obs_dims = {
            "policy": self.obs.nobs,
            "critic": self.obs.nobs + self.priv.npriv,
            "estimator_target": 3,
        }
        self._critic = torch.zeros((n, self.obs_dims["critic"]), device=self.device)
        self._reward_rows = self.reward.reward.reshape((n, 1))  # (N, 1) view for the non-finite guard
        self._step_graph = CapturedStep(
            "ControllerEnv.step", dev, [self._step_kernels], version=lambda: sim.graph_version
        )

    @property
    def uses_cuda_graphs(self) -> bool:
        """Whether the step runs as a CUDA graph (False on the CPU, or after a failed capture)."""
        return self._step_graph.uses_graphs and self.sim.device != "cpu"

    @property
    def graph_mode(self) -> str:
        """How the step runs: "graph" (captured) or "eager" (helom.sim.graph)."""
        return self._step_graph.mode

    # ---- VecEnv -------------------------------------------------------------------------------------
    def reset(self) -> dict[str, torch.Tensor]:
        with wp.ScopedDevice(self.sim.device):
            mask = self.termination.done
            mask.fill_(1)
            self._reset_masked(mask)
            # New episodes: the time-limit counter and the command-resample timer start over, as they
            # do for a world reset inside step() (the core cleared the previous action).
            self.episode_step.zero_()
            self.episode_start.zero_()
            self.commands.timer.zero_()
            if not self.cfg.external_commands:
                self.commands.resample(mask)
            self._observe(self.commands.command)
        if self.cfg.stagger_episodes:
            stagger_first_episodes(
                self.episode_step, self.episode_start, self.max_episode_length, self.cfg.seed
            )
        return self._obs_dict()

    def step(self, actions: torch.Tensor):
        self.action_in_t.copy_(actions)
        self._step_graph()
        self.count_step()
        done = self.termination.done_torch.bool()
        extras = {
            "time_outs": self.termination.timeout_torch.bool(),
            "episode_sums": self._episode_log(done),
            "nonfinite": self.nonfinite_t,
        }
        return self._obs_dict(), self.reward.reward_torch, done, extras

    # ---- the step, as Warp launches only (captured on the GPU) ---------------------------------------
    def _step_kernels(self) -> None:
        n, d = self.num_envs, self.sim.d
        self.apply_action()
        self.simulate()
        wp.launch(episode_kernels.episode_step_count, dim=n, outputs=[self.episode_step])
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
        self.end_step()
        self.termination.compute(d.qpos, self.episode_step)
        done = self.termination.done
        self.find_nonfinite()
        wp.launch(
            episode_kernels.end_nonfinite,
            dim=n,
            inputs=[self.nonfinite],
            outputs=[done, self.termination.timeout, self._reward_rows, self.reward.episode_sum],
        )
        wp.launch(
            episode_kernels.finish_episodes,
            dim=n,
            inputs=[done, self.reward.episode_sum],
            outputs=[self.episode_step, self.episode_start, self.finished_sum, self.finished_len],
        )
        self._reset_masked(done)
        if not self.cfg.external_commands:
            self.commands.step(done)
        self._observe(self.commands.command)

    def _reset_masked(self, mask: wp.array) -> None:
        self.reset_worlds(mask)
        self.reward.reset(mask, self.sim.d.qvel)

    def observe(self, command: wp.array | None = None) -> None:
        """Recompute o_t^c and the privileged observation from the current state, with the task's own
        commands unless `command` (N, 9) is given (e.g. after an external command change)."""
        with wp.ScopedDevice(self.sim.device):
            self._observe(self.commands.command if command is None else command)

    def _observe(self, command: wp.array) -> None:
        d = self.sim.d
        super().observe(command)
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
        return {name: (s, count) for name, s in self.reward.table.named(sums).items()}

    # ---- helpers ------------------------------------------------------------------------------------
    def set_command_ranges(self, low: np.ndarray, high: np.ndarray) -> None:
        """Evaluation ranges (offsets from the default command, (9,) each)."""
        self.commands.set_ranges(low, high)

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
        out = self.state_arrays()
        out.update(
            {
                "episode_step": self.episode_step,
                "episode_start": self.episode_start,
                "command": self.commands.command,
                "command_timer": self.commands.timer,
                "command_rng": self.commands.rng_counter,
                "prev_qvel": self.reward.prev_qvel,
                "episode_sum": self.reward.episode_sum,
            }
        )
        return out

    def config_dict(self) -> dict:
        return asdict(self.cfg)
