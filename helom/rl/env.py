"""The vectorized-environment interface the runner programs against (structural: no base class needed)."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import torch


@runtime_checkable
class VecEnv(Protocol):
    """N synchronized environments stepped with one batched action tensor.

    Observations (`reset()` / `step()`) are a dict of (N, obs_dims[key]) float tensors on `device`:
      "policy"            o_t^c (69 for the Controller): what the actor sees;
      "critic"            privileged state for the critic(s);
      "estimator_target"  (N, 3) true base linear velocity in the base frame (envs with an estimator only);
    a Planner env uses keys of its own, named in `ModelConfig`.
    After a done, `step()` has already reset that env: its returned observation is the new episode's first.

    rewards: (N,) float, or (N, K) with one column per critic V_phi_i when K critics are configured.
    dones: (N,) bool, True where the episode ended at this step (termination or time-out).
    extras (all optional):
      "time_outs": (N,) bool, episode cut by the time limit (bootstrapped, not treated as terminal);
      "episode":   dict name -> tensor of the sums of the episodes that ended at this step (any shape,
                   its mean is logged as Episode/<name>; empty tensors are skipped);
      "episode_sums": dict name -> (sum, count) 0-dim tensors over the episodes that ended at this step;
                   summed on the device over the rollout, Episode/<name> = sum / count (None when no
                   episode ended): the sync-free alternative to "episode" for GPU envs;
      "log":       dict name -> float or tensor (mean logged as Log/<name>).

    Returned tensors may be zero-copy views of simulator (Warp) buffers that the next `step()` overwrites:
    the runner copies what it keeps. Optional methods, used when present:
      state_dict() -> dict / load_state_dict(dict): the env's full state (sim state, RNG, counters,
        curricula) so that a checkpoint resumes exactly; load_state_dict gets the tensors on the CPU
        (RNG states must stay there) and copies the others into its own buffers;
      export_info() -> dict: the deployment facts for the policy's JSON sidecar (see export.write_sidecar).
    """

    num_envs: int
    """N, number of parallel environments."""
    num_actions: int
    """Action size (18 joint targets for the Controller, 9 commands for the Planner)."""
    obs_dims: dict[str, int]
    """Observation key -> feature size."""
    device: torch.device
    """Device of every tensor the env takes and returns."""
    dt: float
    """Control period in seconds (one `step()`)."""
    max_episode_length: int
    """Episode time limit in steps."""

    def reset(self) -> dict[str, torch.Tensor]:
        """Reset all envs and return their observations."""
        ...

    def step(
        self, actions: torch.Tensor
    ) -> tuple[dict[str, torch.Tensor], torch.Tensor, torch.Tensor, dict[str, Any]]:
        """Apply actions (N, num_actions); return (obs, rewards, dones, extras)."""
        ...


def check_env(env: Any, required_obs_keys: list[str]) -> None:
    """Raise naming what is missing or wrong when `env` does not follow `VecEnv` for these obs keys."""
    name = type(env).__name__
    for attr in (
        "num_envs",
        "num_actions",
        "obs_dims",
        "device",
        "dt",
        "max_episode_length",
        "reset",
        "step",
    ):
        if not hasattr(env, attr):
            raise TypeError(f"{name} does not implement helom.rl.env.VecEnv: missing attribute {attr!r}")
    missing = [k for k in required_obs_keys if k not in env.obs_dims]
    if missing:
        raise KeyError(
            f"{name}.obs_dims lacks key(s) {missing} needed by the config; it has {sorted(env.obs_dims)}"
        )


def check_obs(obs: dict[str, torch.Tensor], obs_dims: dict[str, int], num_envs: int, keys: list[str]) -> None:
    """Raise naming the key when an observation is missing or has the wrong shape."""
    for k in keys:
        if k not in obs:
            raise KeyError(f"env observation dict lacks key {k!r}; it has {sorted(obs)}")
        shape = tuple(obs[k].shape)
        if shape != (num_envs, obs_dims[k]):
            raise ValueError(f"env observation {k!r} has shape {shape}, expected ({num_envs}, {obs_dims[k]})")
