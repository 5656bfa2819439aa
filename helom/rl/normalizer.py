"""Running mean/variance observation normalizer."""

from __future__ import annotations

import torch
from torch import nn


class EmpiricalNormalizer(nn.Module):
    """y = (x - mean) / (std + eps) with mean/var accumulated over all samples seen (Chan's parallel update).

    `eps` is added to the std (not the variance) as in rsl_rl, so a constant input dimension is scaled by
    at most 1/eps instead of blowing up. The affine form lets `export.py` fold the normalizer into the
    first linear layer. Statistics live in buffers (float64 accumulation, float32 use), so `state_dict()`
    captures them exactly.
    """

    def __init__(self, dim: int, eps: float = 1e-2, until: int | None = None) -> None:
        """dim: feature size; eps: std offset; until: stop updating after this many samples (None: never)."""
        super().__init__()
        if dim < 1:
            raise ValueError(f"EmpiricalNormalizer: dim must be >= 1, got {dim}")
        self.dim = dim
        self.eps = eps
        self.until = until
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("var", torch.ones(dim))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.register_buffer("_mean64", torch.zeros(dim, dtype=torch.float64))
        self.register_buffer("_m2", torch.zeros(dim, dtype=torch.float64))

    @property
    def std(self) -> torch.Tensor:
        return self.var.sqrt()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / (self.var.sqrt() + self.eps)

    def scale_and_offset(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(s, m) with forward(x) == (x - m) * s, for folding into a linear layer."""
        return 1.0 / (self.var.sqrt() + self.eps), self.mean.clone()

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Accumulate a batch x of shape (..., dim)."""
        if x.shape[-1] != self.dim:
            raise ValueError(
                f"EmpiricalNormalizer.update: expected last dim {self.dim}, got shape {tuple(x.shape)}"
            )
        self.update_moments(*self.batch_moments(x.reshape(-1, self.dim)))

    @staticmethod
    @torch.no_grad()
    def batch_moments(x: torch.Tensor) -> tuple[int, torch.Tensor, torch.Tensor]:
        """(count, mean, sum of squared deviations) of the rows of x (B, dim), in float64."""
        x = x.to(torch.float64)
        n_b = x.shape[0]
        if n_b == 0:
            zeros = torch.zeros(x.shape[-1], dtype=torch.float64, device=x.device)
            return 0, zeros, zeros.clone()
        mean_b = x.mean(0)
        return n_b, mean_b, ((x - mean_b) ** 2).sum(0)

    @torch.no_grad()
    def update_moments(self, n_b: int | torch.Tensor, mean_b: torch.Tensor, m2_b: torch.Tensor) -> None:
        """Accumulate a batch given by its moments (helom.rl.distributed merges ranks' batches this way)."""
        if self.until is not None and self.count.item() >= self.until:
            return
        if n_b == 0:
            return
        n_a = self.count
        n = n_a + n_b
        delta = mean_b - self._mean64
        self._mean64 += delta * (n_b / n)
        self._m2 += m2_b + delta**2 * (n_a * n_b / n)
        self.count.fill_(n)
        self.mean.copy_(self._mean64.to(self.mean.dtype))
        self.var.copy_((self._m2 / n).to(self.var.dtype))
