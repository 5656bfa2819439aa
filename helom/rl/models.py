"""MLP actor-critic: Gaussian actor pi_theta and one or several critics V_phi_i on privileged observations.

Controller (paper Sec. III-B): one critic V_phi on the privileged state; the actor input is
[o_t^c, v_t, z_t] with v_t, z_t from the DreamWaQ estimator (`extra_dim = 3 + 16`).
Planner (paper Sec. III-A, III-C-2): several critics V_phi_i, all reading the privileged state
s_t^p = [o_t^p, x_t^p]; critic i regresses the discounted return of reward column i (the env returns
rewards of shape (N, K), one column per reward group, e.g. foot-object interaction, goal-directed object
motion, regularization), and the policy gradient uses the weighted sum of the per-critic normalized
advantages (multi-critic PPO). What each critic estimates is written in its `CriticConfig.description`.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from .config import CriticConfig, ModelConfig
from .normalizer import EmpiricalNormalizer

_ACTIVATIONS = {
    "elu": nn.ELU,
    "relu": nn.ReLU,
    "selu": nn.SELU,
    "tanh": nn.Tanh,
    "leaky_relu": nn.LeakyReLU,
    "gelu": nn.GELU,
    "silu": nn.SiLU,
}


def build_mlp(in_dim: int, out_dim: int, hidden_dims: list[int], activation: str) -> nn.Sequential:
    """Linear-act-...-Linear; the first module is always the input nn.Linear (export folds into it)."""
    if activation not in _ACTIVATIONS:
        raise ValueError(f"activation must be one of {sorted(_ACTIVATIONS)}, got {activation!r}")
    layers: list[nn.Module] = []
    dims = [in_dim, *hidden_dims]
    for a, b in zip(dims[:-1], dims[1:], strict=True):
        layers += [nn.Linear(a, b), _ACTIVATIONS[activation]()]
    layers.append(nn.Linear(dims[-1], out_dim))
    return nn.Sequential(*layers)


class GaussianActor(nn.Module):
    """pi_theta(a | s) = N(mu_theta(s), diag(exp(log_std))^2) with a state-independent learnable log-std."""

    def __init__(
        self, in_dim: int, num_actions: int, hidden_dims: list[int], activation: str, init_noise_std: float
    ) -> None:
        super().__init__()
        self.mean_net = build_mlp(in_dim, num_actions, hidden_dims, activation)
        self.log_std = nn.Parameter(torch.full((num_actions,), math.log(init_noise_std)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Action mean mu_theta(x)."""
        return self.mean_net(x)

    @property
    def std(self) -> torch.Tensor:
        return self.log_std.exp()


class Critic(nn.Module):
    """V_phi_i(s): scalar value of one reward group; `spec.description` says which."""

    def __init__(self, spec: CriticConfig, in_dim: int, hidden_dims: list[int], activation: str) -> None:
        super().__init__()
        self.spec = spec
        self.net = build_mlp(in_dim, 1, hidden_dims, activation)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x).squeeze(-1)


def gaussian_log_prob(actions: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """Sum over action dims of log N(a; mean, exp(log_std)^2)."""
    var = torch.exp(2.0 * log_std)
    return (-((actions - mean) ** 2) / (2.0 * var) - log_std - 0.5 * math.log(2.0 * math.pi)).sum(-1)


def gaussian_entropy(log_std: torch.Tensor, batch_shape: torch.Size) -> torch.Tensor:
    """Entropy of the diagonal Gaussian, summed over action dims, broadcast to `batch_shape`."""
    ent = (0.5 + 0.5 * math.log(2.0 * math.pi) + log_std).sum()
    return ent.expand(batch_shape)


def gaussian_kl(
    mean0: torch.Tensor, std0: torch.Tensor, mean1: torch.Tensor, std1: torch.Tensor
) -> torch.Tensor:
    """KL(N0 || N1) of diagonal Gaussians, summed over the last dim."""
    return (
        torch.log(std1 / std0) + (std0.square() + (mean0 - mean1).square()) / (2.0 * std1.square()) - 0.5
    ).sum(-1)


class ActorCritic(nn.Module):
    """Gaussian actor + critics V_phi_i + the running observation normalizers they read through.

    actor input  = [normalize(obs[actor_obs_key]), extra]  (extra: estimator outputs, or empty)
    critic i input = normalize(obs[critics[i].obs_key])
    """

    def __init__(
        self,
        cfg: ModelConfig,
        obs_dims: dict[str, int],
        num_actions: int,
        extra_dim: int = 0,
    ) -> None:
        """cfg: networks; obs_dims: the env's obs key -> size; extra_dim: size of the actor's extra input."""
        super().__init__()
        for key in [cfg.actor_obs_key, *(c.obs_key for c in cfg.critics)]:
            if key not in obs_dims:
                raise KeyError(f"ModelConfig names obs key {key!r}, but the env provides {sorted(obs_dims)}")
        self.actor_obs_key = cfg.actor_obs_key
        self.critic_specs = list(cfg.critics)
        self.critic_names = [c.name for c in cfg.critics]
        self.critic_obs_keys = [c.obs_key for c in cfg.critics]
        self.actor_obs_dim = obs_dims[cfg.actor_obs_key]
        self.extra_dim = extra_dim
        self.num_actions = num_actions
        self.normalize_obs = cfg.normalize_obs
        # One normalizer per distinct obs key: critics sharing a key share statistics.
        norm_keys = list(dict.fromkeys([cfg.actor_obs_key, *self.critic_obs_keys]))
        self.normalizers = nn.ModuleDict(
            {k: EmpiricalNormalizer(obs_dims[k]) if cfg.normalize_obs else nn.Identity() for k in norm_keys}
        )
        self.actor = GaussianActor(
            self.actor_obs_dim + extra_dim,
            num_actions,
            cfg.actor_hidden_dims,
            cfg.activation,
            cfg.init_noise_std,
        )
        self.critics = nn.ModuleList(
            [Critic(c, obs_dims[c.obs_key], cfg.critic_hidden_dims, cfg.activation) for c in cfg.critics]
        )

    @property
    def num_critics(self) -> int:
        return len(self.critics)

    @property
    def obs_keys(self) -> list[str]:
        """Observation keys this model reads."""
        return list(self.normalizers.keys())

    def normalize(self, key: str, x: torch.Tensor) -> torch.Tensor:
        return self.normalizers[key](x)

    def actor_input(self, actor_obs: torch.Tensor, extra: torch.Tensor | None) -> torch.Tensor:
        x = self.normalize(self.actor_obs_key, actor_obs)
        if self.extra_dim:
            if extra is None:
                raise ValueError(
                    f"ActorCritic: actor expects {self.extra_dim} extra inputs (estimator), got None"
                )
            x = torch.cat([x, extra], dim=-1)
        return x

    def action_mean(self, actor_obs: torch.Tensor, extra: torch.Tensor | None = None) -> torch.Tensor:
        """mu_theta for raw actor observations (normalized inside)."""
        return self.actor(self.actor_input(actor_obs, extra))

    def values(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """All critics on raw observations: (B, K)."""
        return torch.stack(
            [c(self.normalize(k, obs[k])) for c, k in zip(self.critics, self.critic_obs_keys, strict=True)],
            -1,
        )

    @torch.no_grad()
    def update_normalizers(self, obs: dict[str, torch.Tensor]) -> None:
        if not self.normalize_obs:
            return
        for k, norm in self.normalizers.items():
            norm.update(obs[k])
