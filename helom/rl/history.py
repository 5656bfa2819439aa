"""On-device ring buffer of the last H observations of every env (the estimator's o_{t-H+1..t})."""

from __future__ import annotations

import torch


class ObservationHistory:
    """(N, H, D) ring buffer; `get()` returns frames oldest first, so `get()[:, -1]` is the newest.

    Rows of envs that are done are refilled with their new (reset) observation in every slot, so the
    estimator never mixes two episodes. Everything stays on the device: no host sync per step.
    """

    def __init__(self, num_envs: int, history_length: int, obs_dim: int, device: torch.device | str) -> None:
        if history_length < 1:
            raise ValueError(f"ObservationHistory: history_length must be >= 1, got {history_length}")
        self.num_envs = num_envs
        self.history_length = history_length
        self.obs_dim = obs_dim
        self.device = torch.device(device)
        self._buf = torch.zeros(num_envs, history_length, obs_dim, device=self.device)
        self._head = history_length - 1  # slot of the newest frame
        ar = torch.arange(history_length, device=self.device)
        # _orders[h] lists the slots oldest -> newest when the newest frame is in slot h.
        self._orders = torch.stack([(ar + h + 1) % history_length for h in range(history_length)])

    def _check(self, obs: torch.Tensor) -> None:
        if obs.shape != (self.num_envs, self.obs_dim):
            raise ValueError(
                f"ObservationHistory: expected obs of shape ({self.num_envs}, {self.obs_dim}), "
                f"got {tuple(obs.shape)}"
            )

    def reset(self, obs: torch.Tensor) -> None:
        """Fill every slot of every env with obs (N, D)."""
        self._check(obs)
        self._buf.copy_(obs.unsqueeze(1).expand_as(self._buf))

    def push(self, obs: torch.Tensor, dones: torch.Tensor | None = None) -> None:
        """Append obs (N, D); rows with dones (N,) True restart from obs."""
        self._check(obs)
        self._head = (self._head + 1) % self.history_length
        self._buf[:, self._head].copy_(obs)
        if dones is not None:
            d = dones.view(-1, 1, 1).bool()
            self._buf.copy_(torch.where(d, obs.unsqueeze(1), self._buf))

    def get(self) -> torch.Tensor:
        """(N, H, D), oldest first (a copy)."""
        return self._buf[:, self._orders[self._head]]

    def state_dict(self) -> dict:
        return {"buffer": self.get().clone(), "history_length": self.history_length, "obs_dim": self.obs_dim}

    def load_state_dict(self, state: dict) -> None:
        buf = state["buffer"]
        if tuple(buf.shape) != tuple(self._buf.shape):
            raise ValueError(
                f"ObservationHistory.load_state_dict: buffer shape {tuple(buf.shape)}, "
                f"expected {tuple(self._buf.shape)}"
            )
        self._buf.copy_(buf.to(self.device))
        self._head = self.history_length - 1
