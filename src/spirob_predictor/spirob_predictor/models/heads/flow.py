"""Conditional rectified flow (eqs. 10-11): v_theta(z_tau, tau | c), linear path, ODE sampling."""
from __future__ import annotations

import math

import torch
from torch import nn

from .base import GenerativeHead, source_noise


def sinusoidal_embedding(tau: torch.Tensor, dim: int) -> torch.Tensor:
    """[..., dim] features of flow time tau in [0, 1] at log-spaced frequencies."""
    half = dim // 2
    freqs = torch.exp(torch.linspace(0.0, math.log(1000.0), half, dtype=tau.dtype))
    angles = tau[..., None] * freqs * (2 * math.pi)
    return torch.cat([torch.sin(angles), torch.cos(angles)], -1)


class _ResidualBlock(nn.Module):
    def __init__(self, width: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(width)
        self.linear = nn.Linear(width, width)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.linear(nn.functional.silu(self.norm(x)))


class FlowHead(GenerativeHead):
    """Velocity field: an MLP over [z_tau, time embedding, c] with residual blocks.

    The first layer is split into z, time and c parts, so c's projection is computed once
    per transition and the time features once per ODE step, not once per (step, sample).
    """

    @classmethod
    def from_config(cls, cfg, dim: int) -> "FlowHead":
        """The head a ModelConfig describes (cond_dim, head_hidden, head_layers, time_embed_dim)."""
        return cls(dim, cfg.cond_dim, cfg.head_hidden, cfg.head_layers, cfg.time_embed_dim)

    def __init__(self, dim: int, cond_dim: int, hidden: int = 512, layers: int = 4, time_embed_dim: int = 64) -> None:
        super().__init__(dim, cond_dim)
        self.time_embed_dim = time_embed_dim
        self.time_mlp = nn.Sequential(nn.Linear(time_embed_dim, hidden), nn.SiLU(), nn.Linear(hidden, hidden))
        self.z_in = nn.Linear(dim, hidden)
        self.c_in = nn.Linear(cond_dim, hidden, bias=False)
        self.blocks = nn.Sequential(*[_ResidualBlock(hidden) for _ in range(max(layers - 1, 0))])
        self.out_norm = nn.LayerNorm(hidden)
        self.out = nn.Linear(hidden, dim)

    def _time(self, tau: torch.Tensor) -> torch.Tensor:
        return self.time_mlp(sinusoidal_embedding(tau, self.time_embed_dim))

    def _velocity(self, z: torch.Tensor, time_features: torch.Tensor, c_features: torch.Tensor) -> torch.Tensor:
        x = self.blocks(self.z_in(z) + time_features + c_features)
        return self.out(nn.functional.silu(self.out_norm(x)))

    def velocity(self, z: torch.Tensor, tau: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        """v_theta(z [B, D], tau [B], c [B, C]) -> [B, D]."""
        return self._velocity(z, self._time(tau), self.c_in(c))

    def loss(self, z1: torch.Tensor, c: torch.Tensor, generator: torch.Generator | None = None,
             truncate: bool = False) -> torch.Tensor:
        """Eq. 10: (1/D) E || v(z_tau, tau | c) - (z1 - z0) ||^2, independent z0 and tau per row;
        z0 ~ N(0, I), or with ``truncate`` the source ``sample(truncate=True)`` draws from."""
        z0 = source_noise(z1.shape, generator, truncate, z1.dtype)
        tau = torch.rand(z1.shape[0], generator=generator, dtype=z1.dtype)
        z_tau = (1 - tau[:, None]) * z0 + tau[:, None] * z1
        return (self.velocity(z_tau, tau, c) - (z1 - z0)).pow(2).mean()

    def sample(self, c: torch.Tensor, generator: torch.Generator | None = None, steps: int = 40,
               solver: str = "euler", truncate: bool = False) -> torch.Tensor:
        """Integrate eq. 11 from tau = 0 to 1 with ``steps`` Euler or midpoint steps."""
        return self.integrate(source_noise((c.shape[0], self.dim), generator, truncate, c.dtype), c, steps, solver)

    def distillation_loss(self, z0: torch.Tensor, c: torch.Tensor, teacher: "FlowHead", c_teacher: torch.Tensor,
                          steps: int, solver: str, teacher_steps: int = 40) -> torch.Tensor:
        """Few-step distillation: this head's ``steps``-step sampler from z0 [B, D] against the
        frozen ``teacher``'s ``teacher_steps`` Euler steps from the same z0 (its own condition
        c_teacher), mean squared distance. It trains the map the shipped sampler applies, so
        the few-step ensemble inherits the many-step one's distribution (the teacher's coupling
        of source and sample), instead of averaging over the curved paths it cannot follow."""
        with torch.no_grad():
            target = teacher.integrate(z0, c_teacher, teacher_steps, "euler")
        return (self.integrate(z0, c, steps, solver) - target).pow(2).mean()

    def integrate(self, z: torch.Tensor, c: torch.Tensor, steps: int = 40, solver: str = "euler") -> torch.Tensor:
        """The sampler's map from a source draw z [B, D] to z at tau = 1 (differentiable: a
        distilled few-step sampler is trained through it)."""
        if steps < 1 or solver not in ("euler", "midpoint"):
            raise ValueError(f"need steps >= 1 and solver euler|midpoint, got {steps}, {solver!r}")
        c_features = self.c_in(c)
        h = 1.0 / steps
        grid = torch.arange(steps, dtype=c.dtype) * h
        if solver == "euler":
            times = self._time(grid)
            for i in range(steps):
                z = z + h * self._velocity(z, times[i], c_features)
        else:
            times = self._time(torch.cat([grid, grid + 0.5 * h]))
            for i in range(steps):
                half = z + 0.5 * h * self._velocity(z, times[i], c_features)
                z = z + h * self._velocity(half, times[steps + i], c_features)
        return z
