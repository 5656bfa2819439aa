"""DreamWaQ context-aided estimator (CENet; Nahrendra et al., ICRA 2023), as used by the HeLoM Controller.

A beta-VAE whose encoder reads the history o_{t-H+1..t} (H = 11 for the paper's o_{t-10:t}) of normalized
controller observations and gives
  v_t (3): explicit estimate of the base linear velocity in the base frame, regressed with MSE to the truth;
  z_t (16): latent context (terrain/contact properties), posterior N(mu, exp(logvar)) with a KL to N(0, I).
The decoder reconstructs the next normalized observation o_{t+1} from [v_t, z_t] (z_t sampled with the
reparameterization trick). The estimator has its own optimizer and is trained jointly with PPO on the same
rollouts; the actor consumes [o_t, v_t, mu_t] with v_t and mu_t detached, the latent mean being used in
rollouts and at deployment alike so that both see the same input distribution.
"""

from __future__ import annotations

import torch
from torch import nn

from .config import EstimatorConfig
from .models import build_mlp


class DreamWaQEstimator(nn.Module):
    """Encoder (history -> v_t, mu_t, logvar_t) and decoder ([v_t, z_t] -> o_{t+1})."""

    def __init__(self, cfg: EstimatorConfig, obs_dim: int) -> None:
        """cfg: sizes and loss weights; obs_dim: size of one controller observation frame."""
        super().__init__()
        self.obs_dim = obs_dim
        self.history_length = cfg.history_length
        self.velocity_dim = cfg.velocity_dim
        self.latent_dim = cfg.latent_dim
        self.kl_weight = cfg.kl_weight
        out = cfg.velocity_dim + 2 * cfg.latent_dim
        self.encoder = build_mlp(cfg.history_length * obs_dim, out, cfg.encoder_hidden_dims, cfg.activation)
        self.decoder = build_mlp(
            cfg.velocity_dim + cfg.latent_dim, obs_dim, cfg.decoder_hidden_dims, cfg.activation
        )

    @property
    def output_dim(self) -> int:
        """Size of the actor's extra input [v_t, z_t]."""
        return self.velocity_dim + self.latent_dim

    def encode(self, history: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """history (B, H, D) normalized, oldest first -> (v, mu, logvar)."""
        if history.shape[-2:] != (self.history_length, self.obs_dim):
            raise ValueError(
                f"DreamWaQEstimator: history must be (B, {self.history_length}, {self.obs_dim}), "
                f"got {tuple(history.shape)}"
            )
        h = self.encoder(history.flatten(-2))
        v = h[..., : self.velocity_dim]
        mu = h[..., self.velocity_dim : self.velocity_dim + self.latent_dim]
        # Clamped so that exp(logvar) stays finite early in training.
        logvar = h[..., self.velocity_dim + self.latent_dim :].clamp(-10.0, 10.0)
        return v, mu, logvar

    def forward(self, history: torch.Tensor) -> torch.Tensor:
        """Actor's extra input [v_t, mu_t] (deterministic)."""
        v, mu, _ = self.encode(history)
        return torch.cat([v, mu], dim=-1)

    def loss(
        self,
        history: torch.Tensor,
        next_obs: torch.Tensor,
        velocity_target: torch.Tensor,
        valid_next: torch.Tensor,
    ) -> dict[str, torch.Tensor]:
        """DreamWaQ loss L_est = L_vel + L_recon + beta * L_kl (per-element means).

        history (B, H, D) and next_obs (B, D) normalized; velocity_target (B, velocity_dim);
        valid_next (B,) bool: o_{t+1} belongs to the same episode (False after a done), masks L_recon.
        """
        v, mu, logvar = self.encode(history)
        z = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar)
        recon = self.decoder(torch.cat([v, z], dim=-1))
        L_vel = (v - velocity_target).square().mean()
        w = valid_next.to(recon.dtype)
        L_recon = ((recon - next_obs).square().mean(-1) * w).sum() / w.sum().clamp(min=1.0)
        L_kl = (-0.5 * (1.0 + logvar - mu.square() - logvar.exp())).mean()
        total = L_vel + L_recon + self.kl_weight * L_kl
        return {"estimator": total, "estimator_vel": L_vel, "estimator_recon": L_recon, "estimator_kl": L_kl}
