"""Drive a batched env with an exported (TorchScript) policy: the observation history it needs,
reset on done, under inference mode. Used by evaluation scripts and by the Planner (frozen Controller)."""

from __future__ import annotations

from pathlib import Path

import torch

from helom.deploy.sidecar import load_sidecar_json
from helom.envs.roles import require_obs_dim, require_role
from helom.rl.history import ObservationHistory


class PolicyDriver:
    """`act(obs)` -> actions for N envs from `policy.pt`, keeping the (N, H, D) history itself."""

    def __init__(
        self,
        policy_path: str | Path,
        num_envs: int,
        obs_dim: int,
        device: torch.device | str,
        role: str | None = None,
    ):
        """role: "controller" or "planner" to check the sidecar declares that stage (SidecarError
        naming the file and field otherwise); the sidecar's obs_dim must be the env's `obs_dim`."""
        policy_path = Path(policy_path)
        if not policy_path.is_file():
            raise FileNotFoundError(f"{policy_path}: exported policy not found (expected a TorchScript .pt)")
        sidecar = policy_path.with_suffix(".json")
        if not sidecar.is_file():
            raise FileNotFoundError(f"{sidecar}: the policy's JSON sidecar is missing")
        self.info = load_sidecar_json(sidecar)
        if role is not None:
            require_role(self.info, str(sidecar), role)
        require_obs_dim(self.info, str(sidecar), obs_dim)
        self.policy = torch.jit.load(str(policy_path), map_location=device).eval()
        self.history_length = int(self._history_length(self.info))
        self.history = ObservationHistory(num_envs, self.history_length, obs_dim, device)
        self._started = False

    @staticmethod
    def _history_length(info: dict) -> int:
        """H from the sidecar's declared history input (batch, H, D); 1 for policies without history."""
        try:
            return int(info["policy"]["inputs"]["history"][1])
        except (KeyError, IndexError, TypeError) as e:
            raise ValueError(f"policy sidecar lacks policy.inputs.history = [batch, H, D]: {e}") from e

    def reset(self, obs: torch.Tensor) -> None:
        self.history.reset(obs)
        self._started = True

    @torch.inference_mode()
    def act(self, obs: torch.Tensor, dones: torch.Tensor | None = None) -> torch.Tensor:
        """Actions for the current observation; `dones` (from the previous step) restarts histories."""
        if not self._started:
            self.reset(obs)
        else:
            self.history.push(obs, dones)
        return self.policy(obs, self.history.get())
