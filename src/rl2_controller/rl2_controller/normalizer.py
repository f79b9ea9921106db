"""Running mean/std observation normalizer (rsl_rl `EmpiricalNormalization`).

It lives inside the network module, so it is saved with the weights and baked into the export:
a deployed policy takes raw observations and nobody can normalize twice or forget to.
"""

from __future__ import annotations

import torch
from torch import nn


class EmpiricalNormalizer(nn.Module):
    """y = clip((x - mean) / (std + eps), -clip, clip) with statistics from every `update`.

    Args:
        dim: feature size.
        eps: added to std so constant features (e.g. a zero command) do not blow up.
        clip: bound of the normalized value (keeps rare outliers out of the network).
        raw_from: features from this index on pass through unchanged (None: normalize all).
            The height scan is already on a fixed, bounded scale; normalizing it would scale
            its sensor noise up to the size of the proprioceptive signals (docs/DECISIONS.md).

    """

    def __init__(
        self, dim: int, eps: float = 1e-2, clip: float = 5.0, raw_from: int | None = None
    ) -> None:
        super().__init__()
        self.eps, self.clip = eps, clip
        if raw_from is not None and not 0 <= raw_from <= dim:
            raise ValueError(f"raw_from must be in [0, {dim}], got {raw_from}")
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("var", torch.ones(dim))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        # Not in the state_dict: it follows from the model config, so older checkpoints load.
        raw = torch.zeros(dim, dtype=torch.bool)
        if raw_from is not None:
            raw[raw_from:] = True
        self.register_buffer("raw", raw, persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = (x - self.mean) / (torch.sqrt(self.var) + self.eps)
        return torch.where(self.raw, x, torch.clamp(y, -self.clip, self.clip))

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merge a batch (B, dim) into the running statistics (Chan et al. parallel update)."""
        x = x.reshape(-1, self.mean.shape[0]).to(self.mean.dtype)
        n = x.shape[0]
        if n == 0:
            return
        batch_mean = x.mean(0)
        batch_var = x.var(0, unbiased=False)
        total = self.count + n
        frac = (n / total).to(self.mean.dtype)
        delta = batch_mean - self.mean
        # var_total = (n_a var_a + n_b var_b + delta^2 n_a n_b / n) / n
        self.var.copy_(self.var * (1 - frac) + batch_var * frac + delta**2 * frac * (1 - frac))
        self.mean.add_(delta * frac)
        self.count.copy_(total)


class Identity(nn.Module):
    """Stand-in with the normalizer's interface when normalization is off."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x

    def update(self, x: torch.Tensor) -> None:
        """Nothing to track."""
