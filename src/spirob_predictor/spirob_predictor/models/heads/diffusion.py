"""Conditional diffusion head (the paper's diffusion baseline, Ho et al. 2020; DDIM sampling).

Same target z (eq. 9), condition c and network as the Flow: the Flow head's MLP over
[z, time embedding, c] is reused unchanged as the noise predictor eps_theta(z_t, t / T | c), so
the two models have identical parameter counts and only the objective and sampler differ.

- Schedule: cosine (Nichol & Dhariwal 2021), alpha_bar(t) = f(t) / f(0),
  f(t) = cos^2(((t / T) + s) / (1 + s) * pi / 2), s = 0.008, betas clipped at 0.999;
  T = ``timesteps`` (100) training steps, t = 1..T.
- Training (DDPM): z_t = sqrt(ab_t) z + sqrt(1 - ab_t) eps with t uniform in 1..T; the network
  predicts ``prediction`` = "epsilon" (the paper's baseline, Ho et al.), loss
  (1 / D) E || eps_theta(z_t, t | c) - eps ||^2, or "v" (Salimans & Ho 2022),
  v = sqrt(ab_t) eps - sqrt(1 - ab_t) z, loss (1 / D) E || v_theta - v ||^2. Both give x0 and
  eps at every t; v's x0 = sqrt(ab_t) z_t - sqrt(1 - ab_t) v_theta does not divide by
  sqrt(ab_t), so the network's error is not amplified near t = T (see the clipping below).
- Sampling: deterministic DDIM (eta = 0) on ``steps`` (40) evenly spaced timesteps from T to 0,
  from a Gaussian (optionally truncated to [-1, 1]) source. Every step is differentiable, so
  Energy-Score rollout training passes through the sampler. ``solver`` does not apply.
- Clean-sample clipping (the ``clip_sample`` of DDPM/DDIM implementations, e.g. Diffusion
  Policy's clip to the normalized data range): at t = T the cosine schedule's sqrt(ab_T) is
  ~5e-4, so x0 = (z_T - sqrt(1 - ab_T) eps) / sqrt(ab_T) turns an epsilon error of 0.08 (what a
  small network reaches) into an x0 error of ~160. Each DDIM step therefore clips x0 per
  dimension to the range of the training targets seen by ``loss`` (running min/max buffers,
  widened by ``clip_margin`` of the range; +-``clip_x0`` before any training) and recomputes
  epsilon from the clipped x0. On a toy conditional Gaussian (true std 0.3, 1500 steps of
  training) this brings the 40-step sample std from 0.47 (clip at +-10) to 0.33.
"""
from __future__ import annotations

import math

import torch

from ...config import DIFFUSION_PREDICTIONS
from .base import source_noise
from .flow import FlowHead


def cosine_alpha_bar(timesteps: int, s: float = 0.008, max_beta: float = 0.999) -> torch.Tensor:
    """alpha_bar [T + 1] for t = 0..T (alpha_bar[0] = 1), float64, from clipped cosine betas."""
    t = torch.arange(timesteps + 1, dtype=torch.float64) / timesteps
    f = torch.cos((t + s) / (1 + s) * math.pi / 2) ** 2
    betas = torch.clamp(1 - f[1:] / f[:-1], max=max_beta)
    return torch.cat([torch.ones(1, dtype=torch.float64), torch.cumprod(1 - betas, 0)])


class DiffusionHead(FlowHead):
    """Args: as FlowHead (the network), plus ``timesteps`` T, ``clip_x0``, ``clip_margin`` and
    ``prediction`` (see the module doc)."""

    @classmethod
    def from_config(cls, cfg, dim: int) -> "DiffusionHead":
        """FlowHead's sizes, and model.diffusion_prediction."""
        return cls(dim, cfg.cond_dim, cfg.head_hidden, cfg.head_layers, cfg.time_embed_dim,
                   prediction=cfg.diffusion_prediction)

    def __init__(self, dim: int, cond_dim: int, hidden: int = 512, layers: int = 4, time_embed_dim: int = 64,
                 timesteps: int = 100, clip_x0: float = 10.0, clip_margin: float = 0.1,
                 prediction: str = "epsilon") -> None:
        super().__init__(dim, cond_dim, hidden, layers, time_embed_dim)
        if timesteps < 2 or clip_x0 <= 0 or clip_margin < 0 or prediction not in DIFFUSION_PREDICTIONS:
            raise ValueError(f"diffusion needs timesteps >= 2, clip_x0 > 0, clip_margin >= 0, prediction in "
                             f"{DIFFUSION_PREDICTIONS}; got {timesteps}, {clip_x0}, {clip_margin}, {prediction!r}")
        self.prediction = prediction
        self.timesteps = int(timesteps)
        self.clip_x0, self.clip_margin = float(clip_x0), float(clip_margin)
        # Not a buffer: a pure function of T, so checkpoints stay independent of it.
        self._alpha_bar = cosine_alpha_bar(self.timesteps).float()
        self.register_buffer("target_min", torch.full((dim,), math.inf))
        self.register_buffer("target_max", torch.full((dim,), -math.inf))

    def clip_range(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-dimension [low, high] for the clean-sample estimate."""
        if not bool(torch.isfinite(self.target_min).all()):
            return -torch.full((self.dim,), self.clip_x0), torch.full((self.dim,), self.clip_x0)
        pad = self.clip_margin * (self.target_max - self.target_min)
        return self.target_min - pad, self.target_max + pad

    def predict(self, z_t: torch.Tensor, t: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        """The network's eps_theta or v_theta (``prediction``) at z_t [B, D], integer t [B] in 1..T,
        c [B, C] -> [B, D]."""
        return self.velocity(z_t, t.to(z_t.dtype) / self.timesteps, c)

    def _x0(self, z_t: torch.Tensor, out: torch.Tensor, ab: torch.Tensor) -> torch.Tensor:
        """The clean-sample estimate from the network's output at alpha_bar ``ab``."""
        if self.prediction == "v":
            return ab.sqrt() * z_t - (1 - ab).sqrt() * out
        return (z_t - (1 - ab).sqrt() * out) / ab.sqrt()

    def loss(self, z1: torch.Tensor, c: torch.Tensor, generator: torch.Generator | None = None,
             truncate: bool = False) -> torch.Tensor:
        """DDPM loss (1 / D) E || out_theta(z_t, t | c) - target ||^2, target eps or v
        (``prediction``); in training mode it also widens the running target range used to
        clip x0. Its noise eps is the forward process's, not a source (``truncate`` refused)."""
        self._no_truncated_source(truncate)
        if self.training and torch.is_grad_enabled():
            with torch.no_grad():
                self.target_min.copy_(torch.minimum(self.target_min, z1.min(0).values))
                self.target_max.copy_(torch.maximum(self.target_max, z1.max(0).values))
        t = torch.randint(1, self.timesteps + 1, (z1.shape[0],), generator=generator)
        eps = torch.randn(z1.shape, generator=generator, dtype=z1.dtype)
        ab = self._alpha_bar.to(z1.dtype)[t][:, None]
        z_t = ab.sqrt() * z1 + (1 - ab).sqrt() * eps
        target = eps if self.prediction == "epsilon" else ab.sqrt() * eps - (1 - ab).sqrt() * z1
        return (self.predict(z_t, t, c) - target).pow(2).mean()

    def schedule(self, steps: int) -> list[int]:
        """The DDIM timesteps T = t_0 > t_1 > ... > t_steps = 0, evenly spaced."""
        if not 1 <= steps <= self.timesteps:
            raise ValueError(f"DDIM steps must be in 1..{self.timesteps} (the training timesteps), got {steps}")
        return torch.linspace(self.timesteps, 0, steps + 1, dtype=torch.float64).round().long().tolist()

    def sample(self, c: torch.Tensor, generator: torch.Generator | None = None, steps: int = 40,
               solver: str = "euler", truncate: bool = False) -> torch.Tensor:
        """Deterministic DDIM (eta = 0) with ``steps`` network evaluations."""
        return self.integrate(source_noise((c.shape[0], self.dim), generator, truncate, c.dtype), c, steps, solver)

    def integrate(self, z: torch.Tensor, c: torch.Tensor, steps: int = 40, solver: str = "euler") -> torch.Tensor:
        """DDIM (eta = 0) from the given z_T [B, D]: a deterministic map of the source, as the Flow
        head's ODE is, so a caller can draw the source itself (a correlated source, SamplingConfig).
        ``solver`` is unused (DDIM is its own update)."""
        grid = self.schedule(steps)
        ab = self._alpha_bar.to(c.dtype)
        low, high = (x.to(c.dtype) for x in self.clip_range())
        c_features = self.c_in(c)
        times = self._time(torch.tensor(grid[:-1], dtype=c.dtype) / self.timesteps)
        for i, (t, t_next) in enumerate(zip(grid[:-1], grid[1:])):
            x0 = self._x0(z, self._velocity(z, times[i], c_features), ab[t]).clamp(low, high)
            eps = (z - ab[t].sqrt() * x0) / (1 - ab[t]).sqrt()  # consistent with the clipped x0
            z = ab[t_next].sqrt() * x0 + (1 - ab[t_next]).sqrt() * eps
        return z
