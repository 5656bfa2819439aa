"""Rollout storage: preallocated on-device buffers, GAE(lambda) returns, mini-batch generator.

Observations are kept for T + 1 steps so that `obs[k][t + 1]` is the next observation o_{t+1} of step t
(needed by the estimator's decoder and by L2C2's virtual state). After a done at step t, slot t + 1 holds
the first observation of the new episode, so consumers mask with `dones[t]`.
Every tensor handed in is copied (`copy_`) into the buffers: the env may return views that it overwrites.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import torch


def compute_gae(
    rewards: torch.Tensor,
    values: torch.Tensor,
    dones: torch.Tensor,
    last_values: torch.Tensor,
    gamma: float,
    lam: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """GAE(lambda) (Schulman et al. 2016).

    rewards, values: (T, N, ...) ; dones: (T, N) bool, done after step t ; last_values: (N, ...) = V(s_T).
    delta_t = r_t + gamma (1 - d_t) V(s_{t+1}) - V(s_t);  A_t = delta_t + gamma lambda (1 - d_t) A_{t+1}.
    Returns (returns, advantages) with returns = advantages + values.
    """
    T = rewards.shape[0]
    advantages = torch.zeros_like(rewards)
    not_done = (~dones.bool()).to(rewards.dtype)
    while not_done.dim() < rewards.dim():
        not_done = not_done.unsqueeze(-1)
    adv = torch.zeros_like(last_values)
    for t in reversed(range(T)):
        next_values = last_values if t == T - 1 else values[t + 1]
        delta = rewards[t] + gamma * not_done[t] * next_values - values[t]
        adv = delta + gamma * lam * not_done[t] * adv
        advantages[t] = adv
    return advantages + values, advantages


@dataclass
class Batch:
    """One mini-batch (B samples, K critics, A actions)."""

    obs: dict[str, torch.Tensor]
    """Raw observations o_t per key, (B, D_k)."""
    next_obs: dict[str, torch.Tensor]
    """Raw next observations o_{t+1} per key (invalid where `dones`)."""
    actions: torch.Tensor
    """(B, A) sampled actions."""
    values: torch.Tensor
    """(B, K) critic values at rollout time."""
    returns: torch.Tensor
    """(B, K) GAE returns."""
    advantages: torch.Tensor
    """(B, K) per-critic advantages (normalized over the rollout unless per-mini-batch normalization)."""
    old_log_prob: torch.Tensor
    """(B,) log pi_old(a|s)."""
    old_mean: torch.Tensor
    """(B, A) action mean at rollout time."""
    old_std: torch.Tensor
    """(B, A) action std at rollout time."""
    dones: torch.Tensor
    """(B,) bool, episode ended at this step (next_obs belongs to a new episode)."""
    actor_extra: torch.Tensor | None
    """(B, E) estimator output [v_t, z_t] the actor consumed at rollout time."""
    history: torch.Tensor | None
    """(B, H, D) raw observation history o_{t-H+1..t}."""


class RolloutStorage:
    def __init__(
        self,
        num_envs: int,
        num_steps: int,
        obs_dims: dict[str, int],
        num_actions: int,
        num_critics: int,
        device: torch.device | str,
        extra_dim: int = 0,
        history_shape: tuple[int, int] | None = None,
    ) -> None:
        """obs_dims: the keys to store and their sizes; history_shape: (H, D) when the estimator is on."""
        self.num_envs = num_envs
        self.num_steps = num_steps
        self.num_critics = num_critics
        self.device = torch.device(device)
        T, N, dev = num_steps, num_envs, self.device
        self.obs = {k: torch.zeros(T + 1, N, d, device=dev) for k, d in obs_dims.items()}
        self.actions = torch.zeros(T, N, num_actions, device=dev)
        self.log_prob = torch.zeros(T, N, device=dev)
        self.mean = torch.zeros(T, N, num_actions, device=dev)
        self.std = torch.zeros(T, N, num_actions, device=dev)
        self.values = torch.zeros(T, N, num_critics, device=dev)
        self.rewards = torch.zeros(T, N, num_critics, device=dev)
        self.dones = torch.zeros(T, N, dtype=torch.bool, device=dev)
        self.returns = torch.zeros(T, N, num_critics, device=dev)
        self.advantages = torch.zeros(T, N, num_critics, device=dev)
        self.actor_extra = torch.zeros(T, N, extra_dim, device=dev) if extra_dim else None
        self.history = torch.zeros(T, N, *history_shape, device=dev) if history_shape is not None else None
        self.step = 0

    def nan_to_num_(self) -> None:
        """Replace NaN/Inf in every float buffer by 0, in place (a few non-finite rows, before an update)."""
        bufs = [*self.obs.values(), self.actions, self.log_prob, self.mean, self.std, self.values]
        bufs += [self.rewards, self.returns, self.advantages, self.actor_extra, self.history]
        for b in bufs:
            if b is not None:
                torch.nan_to_num_(b, nan=0.0, posinf=0.0, neginf=0.0)

    @property
    def full(self) -> bool:
        return self.step == self.num_steps

    def clear(self) -> None:
        self.step = 0

    def add_policy_step(
        self,
        obs: dict[str, torch.Tensor],
        actions: torch.Tensor,
        log_prob: torch.Tensor,
        mean: torch.Tensor,
        std: torch.Tensor,
        values: torch.Tensor,
        actor_extra: torch.Tensor | None = None,
        history: torch.Tensor | None = None,
    ) -> None:
        """Record what the policy saw and did at the current step (before env.step)."""
        if self.step >= self.num_steps:
            raise OverflowError("RolloutStorage: rollout is full; call clear() before adding steps")
        t = self.step
        for k, buf in self.obs.items():
            buf[t].copy_(obs[k])
        self.actions[t].copy_(actions)
        self.log_prob[t].copy_(log_prob)
        self.mean[t].copy_(mean)
        self.std[t].copy_(std.expand_as(mean))
        self.values[t].copy_(values)
        if self.actor_extra is not None:
            self.actor_extra[t].copy_(actor_extra)
        if self.history is not None:
            self.history[t].copy_(history)

    def add_env_step(self, rewards: torch.Tensor, dones: torch.Tensor) -> None:
        """Record the env's answer to the current step and advance. rewards: (N, K), dones: (N,)."""
        t = self.step
        self.rewards[t].copy_(rewards)
        self.dones[t].copy_(dones)
        self.step += 1

    def set_last_obs(self, obs: dict[str, torch.Tensor]) -> None:
        for k, buf in self.obs.items():
            buf[self.num_steps].copy_(obs[k])

    def compute_returns(
        self, last_values: torch.Tensor, gamma: float, lam: float, normalize_advantages: bool = True
    ) -> None:
        """GAE per critic; with normalize_advantages, each critic's advantages get zero mean, unit std."""
        returns, adv = compute_gae(self.rewards, self.values, self.dones, last_values, gamma, lam)
        if normalize_advantages:
            adv = normalize_per_critic(adv)
        self.returns.copy_(returns)
        self.advantages.copy_(adv)

    def mini_batch_generator(self, num_mini_batches: int, num_epochs: int) -> Iterator[Batch]:
        """Shuffled flat mini-batches, a fresh permutation per epoch (global torch RNG: resume is exact)."""
        for idx in self.mini_batch_indices(num_mini_batches, num_epochs):
            yield self.batch_at(idx)

    def mini_batch_indices(self, num_mini_batches: int, num_epochs: int) -> Iterator[torch.Tensor]:
        """The flat sample indices of each mini-batch (`batch_at`), all of one size: a permutation of the
        T * N samples per epoch, split into num_mini_batches (a remainder of the split is left out)."""
        B = self.num_steps * self.num_envs
        mb = B // num_mini_batches
        if mb < 1:
            raise ValueError(
                f"RolloutStorage: {B} samples cannot be split into {num_mini_batches} mini-batches"
            )
        for _ in range(num_epochs):
            perm = torch.randperm(B, device=self.device)
            for i in range(num_mini_batches):
                yield perm[i * mb : (i + 1) * mb]

    def batch_at(self, idx: torch.Tensor) -> Batch:
        """The samples `idx` of the flattened (T * N) rollout, gathered from the buffers (no host work:
        a CUDA graph of the update captures it with `idx` a static tensor)."""
        T, N = self.num_steps, self.num_envs
        B = T * N

        def at(x: torch.Tensor) -> torch.Tensor:
            return x.reshape(B, *x.shape[2:])[idx]

        return Batch(
            obs={k: at(v[:T]) for k, v in self.obs.items()},
            next_obs={k: at(v[1:]) for k, v in self.obs.items()},
            actions=at(self.actions),
            values=at(self.values),
            returns=at(self.returns),
            advantages=at(self.advantages),
            old_log_prob=at(self.log_prob),
            old_mean=at(self.mean),
            old_std=at(self.std),
            dones=at(self.dones),
            actor_extra=at(self.actor_extra) if self.actor_extra is not None else None,
            history=at(self.history) if self.history is not None else None,
        )


def normalize_per_critic(adv: torch.Tensor) -> torch.Tensor:
    """Zero-mean unit-std per critic (last dim) over all leading dims."""
    flat = adv.reshape(-1, adv.shape[-1])
    return (adv - flat.mean(0)) / (flat.std(0) + 1e-8)
