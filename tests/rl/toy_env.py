"""Tiny batched torch env implementing helom.rl.env.VecEnv, for the RL tests.

A 2-D point mass with a hidden per-env damping c must track a commanded planar velocity:
    v' = v + dt (accel_scale * clip(a, -1, 1) - c v),  p' = p + dt v',
    r = exp(-|v' - cmd|^2 / 0.25) - 0.05 |a|^2.
With `observe_velocity=False` the policy sees only [0.2 p, cmd, a_{t-1}], so v must be inferred from the
history of positions (the estimator's job). The critic sees the privileged [policy obs, v, c].
Like a Warp-backed env it returns the same preallocated buffers every step, overwritten in place.
"""

from __future__ import annotations

import torch


class PointMassEnv:
    def __init__(
        self,
        num_envs: int = 64,
        device: str = "cpu",
        seed: int = 0,
        max_episode_length: int = 100,
        observe_velocity: bool = False,
        reward_groups: int = 1,
        nan_at_step: int | None = None,
        dt: float = 0.05,
        nan_worlds: tuple[int, ...] | slice = (1,),
    ) -> None:
        self.num_envs = num_envs
        self.num_actions = 2
        self.device = torch.device(device)
        self.dt = dt
        self.max_episode_length = max_episode_length
        self.observe_velocity = observe_velocity
        self.reward_groups = reward_groups
        self.nan_at_step = nan_at_step
        self.nan_worlds = nan_worlds if isinstance(nan_worlds, slice) else list(nan_worlds)
        self.accel_scale = 4.0
        n_policy = 8 if observe_velocity else 6
        self.obs_dims = {"policy": n_policy, "critic": n_policy + 3, "estimator_target": 3}
        self.gen = torch.Generator(device=self.device)
        self.gen.manual_seed(seed)
        N, dev = num_envs, self.device
        self.p = torch.zeros(N, 2, device=dev)
        self.v = torch.zeros(N, 2, device=dev)
        self.c = torch.zeros(N, 1, device=dev)
        self.cmd = torch.zeros(N, 2, device=dev)
        self.last_a = torch.zeros(N, 2, device=dev)
        self.ep_len = torch.zeros(N, dtype=torch.long, device=dev)
        self.ep_track = torch.zeros(N, device=dev)
        self.global_step = 0
        # Preallocated outputs, returned (not copied) every step.
        self._obs = {k: torch.zeros(N, d, device=dev) for k, d in self.obs_dims.items()}
        self._rew = (
            torch.zeros(N, reward_groups, device=dev) if reward_groups > 1 else torch.zeros(N, device=dev)
        )
        self._done = torch.zeros(N, dtype=torch.bool, device=dev)

    def _rand(self, *shape: int) -> torch.Tensor:
        return torch.rand(*shape, generator=self.gen, device=self.device)

    def _reset_envs(self, mask: torch.Tensor) -> None:
        m = mask.view(-1, 1).float()
        N = self.num_envs
        self.p.mul_(1 - m)
        self.v.mul_(1 - m)
        self.last_a.mul_(1 - m)
        self.c.copy_(m * (0.5 + 1.5 * self._rand(N, 1)) + (1 - m) * self.c)
        self.cmd.copy_(m * (2 * self._rand(N, 2) - 1) + (1 - m) * self.cmd)
        self.ep_len.mul_((~mask).long())
        self.ep_track.mul_(1 - m.squeeze(1))

    def _write_obs(self) -> None:
        parts = [0.2 * self.p]
        if self.observe_velocity:
            parts.append(self.v)
        parts += [self.cmd, self.last_a]
        pol = torch.cat(parts, -1)
        self._obs["policy"].copy_(pol)
        self._obs["critic"].copy_(torch.cat([pol, self.v, self.c], -1))
        self._obs["estimator_target"].copy_(torch.cat([self.v, torch.zeros_like(self.c)], -1))

    def reset(self) -> dict[str, torch.Tensor]:
        self._reset_envs(torch.ones(self.num_envs, dtype=torch.bool, device=self.device))
        # Staggered episode clocks so that resets spread over time.
        self.ep_len.copy_((self._rand(self.num_envs) * self.max_episode_length).long())
        self._write_obs()
        return self._obs

    def step(self, actions: torch.Tensor):
        a = actions.clamp(-1.0, 1.0)
        self.v.add_(self.dt * (self.accel_scale * a - self.c * self.v))
        self.p.add_(self.dt * self.v)
        track = torch.exp(-(self.v - self.cmd).square().sum(-1) / 0.25)
        effort = -0.05 * a.square().sum(-1)
        if self.reward_groups > 1:
            self._rew[:, 0].copy_(track)
            self._rew[:, 1].copy_(effort)
        else:
            self._rew.copy_(track + effort)
        self.last_a.copy_(a)
        self.ep_len += 1
        self.ep_track += track
        # Occasional command change inside an episode.
        change = self._rand(self.num_envs) < 0.02
        self.cmd.copy_(torch.where(change.view(-1, 1), 2 * self._rand(self.num_envs, 2) - 1, self.cmd))
        time_outs = self.ep_len >= self.max_episode_length
        terminated = self.p.abs().amax(-1) > 20.0
        done = time_outs | terminated
        self._done.copy_(done)
        extras = {
            "time_outs": time_outs & ~terminated,
            "episode": {"r_tracking": self.ep_track[done].clone()},
            "log": {"mean_speed": self.v.norm(dim=-1).mean()},
        }
        self._reset_envs(done)
        self._write_obs()
        self.global_step += 1
        if self.nan_at_step is not None and self.global_step == self.nan_at_step:
            self._obs["policy"][self.nan_worlds, 0] = float("nan")
        return self._obs, self._rew, self._done, extras

    def state_dict(self) -> dict:
        return {
            "p": self.p.clone(),
            "v": self.v.clone(),
            "c": self.c.clone(),
            "cmd": self.cmd.clone(),
            "last_a": self.last_a.clone(),
            "ep_len": self.ep_len.clone(),
            "ep_track": self.ep_track.clone(),
            "global_step": self.global_step,
            "gen": self.gen.get_state(),
        }

    def load_state_dict(self, sd: dict) -> None:
        for k in ("p", "v", "c", "cmd", "last_a", "ep_len", "ep_track"):
            getattr(self, k).copy_(sd[k])
        self.global_step = sd["global_step"]
        self.gen.set_state(sd["gen"])
        self._write_obs()

    def export_info(self) -> dict:
        layout = [["position", 2]]
        if self.observe_velocity:
            layout.append(["velocity", 2])
        layout += [["command", 2], ["last_action", 2]]
        return {
            "obs_layout": layout,
            "obs_scales": {"position": 0.2},
            "action_scale": self.accel_scale,
            "control_rate_hz": 1.0 / self.dt,
        }


def shrink(cfg):
    """Small networks and no console output, so that the CPU tests stay fast."""
    cfg.progress_bar = False
    cfg.log_every = 0
    cfg.model.actor_hidden_dims = [64, 64]
    cfg.model.critic_hidden_dims = [64, 64]
    cfg.estimator.encoder_hidden_dims = [64, 32]
    cfg.estimator.decoder_hidden_dims = [32, 64]
    return cfg
