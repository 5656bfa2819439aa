"""The rollout's NaN/Inf guard: checked on the device every step, read once per iteration.

A world whose values go non-finite (its physics blew up, say) must not poison the update, but one
bad world among thousands must not end a run either. Per step, `NonfiniteGuard` marks the rows
(worlds) of the policy's actions, the env's observations and rewards that hold a NaN or Inf,
replaces those values with 0, and ends the marked worlds' episodes (done, no bootstrap), all with
device ops only. Envs that reset such worlds themselves (helom's envs: `extras["nonfinite"]`, the
worlds whose physics state went non-finite and that the env's step already reset) are counted too.
At the end of the iteration the runner reads the counts with its one host sync: the distinct bad
worlds are logged, and more than `stop_fraction` of the worlds stops the run (a widespread
failure: a broken policy, a wrong model), naming the tensors and the first affected worlds.
"""

from __future__ import annotations

import torch

NONFINITE_STOP_FRACTION = 0.05
"""Stop when more than this fraction of the worlds went non-finite within one iteration."""


def nonfinite_rows(t: torch.Tensor) -> torch.Tensor:
    """(N,) bool: rows of `t` (N, ...) that hold a NaN or Inf."""
    return ~torch.isfinite(t.reshape(t.shape[0], -1)).all(-1)


class NonfiniteGuard:
    """Device-side per-iteration bookkeeping of non-finite rows (module doc)."""

    def __init__(self, num_envs: int, device: torch.device, stop_fraction: float = NONFINITE_STOP_FRACTION):
        self.num_envs = num_envs
        self.device = device
        self.stop_fraction = float(stop_fraction)
        self.bad_world = torch.zeros(num_envs, dtype=torch.bool, device=device)
        self.env_reset_rows = torch.zeros((), device=device)
        self.by_tensor: dict[str, torch.Tensor] = {}  # name -> (N,) bool, rows bad at some step
        self.flagged: list[str] = []  # after `check`: the tensors that had non-finite rows

    def _mark(self, name: str, t: torch.Tensor) -> torch.Tensor:
        rows = nonfinite_rows(t)
        seen = self.by_tensor.get(name)
        self.by_tensor[name] = rows.clone() if seen is None else seen | rows
        return rows

    def clean_actions(self, actions: torch.Tensor) -> torch.Tensor:
        """The actions with NaN/Inf replaced by 0 (the env never sees them); marks their worlds."""
        bad = self._mark("actions", actions)
        self.bad_world |= bad
        return torch.nan_to_num(actions, nan=0.0, posinf=0.0, neginf=0.0)

    def clean_step(
        self,
        obs: dict[str, torch.Tensor],
        rewards: torch.Tensor,
        dones: torch.Tensor,
        time_outs: torch.Tensor | None,
        env_nonfinite: torch.Tensor | None,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """Zeroes non-finite values of `obs` (the runner's own buffers, in place) and `rewards`; their
        worlds end their episode (done, not a time-out). Returns (rewards, dones, time_outs)."""
        bad = self._mark("rewards", rewards)
        for k, v in obs.items():
            bad = bad | self._mark(f"obs[{k!r}]", v)
            torch.nan_to_num_(v, nan=0.0, posinf=0.0, neginf=0.0)
        self.bad_world |= bad
        if env_nonfinite is not None:
            reset = env_nonfinite.to(self.device).reshape(-1).bool()
            self.bad_world |= reset
            self.env_reset_rows += reset.sum()
        rewards = torch.nan_to_num(rewards, nan=0.0, posinf=0.0, neginf=0.0)
        dones = dones | bad
        if time_outs is not None:
            time_outs = time_outs & ~bad
        return rewards, dones, time_outs

    def counts(self) -> list[torch.Tensor]:
        """Device scalars for the iteration's one sync: [bad worlds, env-reset rows, per-tensor flags]."""
        flags = [v.any() for v in self.by_tensor.values()]
        return [self.bad_world.sum(), self.env_reset_rows, *flags]

    def check(self, values: list[float], where: str) -> int:
        """`values` = `counts()` read back; raises on a widespread failure, else returns the number of
        bad worlds (`flagged` then names the tensors that had non-finite rows)."""
        n_bad = int(values[0])
        self.flagged = [n for n, f in zip(self.by_tensor, values[2:], strict=True) if f]
        if n_bad > self.stop_fraction * self.num_envs:
            names = list(self.flagged)
            if int(values[1]):
                names.append("the physics state (worlds the env reset)")
            envs = self.bad_world.nonzero().flatten()[:8].tolist()
            raise FloatingPointError(
                f"OnPolicyRunner: non-finite values (NaN/Inf) in {', '.join(names)} in {n_bad} of "
                f"{self.num_envs} worlds at {where} (more than {100 * self.stop_fraction:g} % of the "
                f"worlds); first affected env ids: {envs}"
            )
        return n_bad
