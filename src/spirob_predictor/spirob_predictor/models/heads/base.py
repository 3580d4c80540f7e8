"""The generative head interface: everything of a predictor except how z is drawn given c.

Flow, CVAE and diffusion differ only here. z is the normalized increment of eq. 9, [B, D]
with D = 23; c is the condition of eq. 8, [B, C].
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod

import torch
from torch import nn


def source_noise(shape: tuple[int, ...], generator: torch.Generator | None, truncate: bool,
                 dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """Standard Gaussian draws; with ``truncate``, each coordinate rejection-sampled into [-1, 1]
    (redrawn until inside: about 0.32 of the entries need a new draw per round)."""
    z = torch.randn(shape, generator=generator, dtype=dtype)
    if truncate:
        outside = z.abs() > 1.0
        while bool(outside.any()):
            redraw = torch.randn(int(outside.sum()), generator=generator, dtype=dtype)
            z[outside] = redraw
            outside = z.abs() > 1.0
    return z


def correlated_draw(previous: torch.Tensor | None, draw: torch.Tensor, rho: float) -> torch.Tensor:
    """One step of the AR(1) source (SamplingConfig.source_correlation): the transition's
    independent standard ``draw`` made rho-correlated with the ``previous`` transition's source,
    rho z_{j-1} + sqrt(1 - rho^2) e_j, still N(0, I); the first transition (``previous`` None)
    or rho = 0 takes ``draw`` itself."""
    if previous is None or not rho:
        return draw
    return torch.add(draw * math.sqrt(1.0 - rho * rho), previous, alpha=rho)


def correlate_in_time(noise: torch.Tensor, rho: float) -> torch.Tensor:
    """Independent standard draws [H, ...], one per transition along dim 0, as the AR(1) source
    of ``correlated_draw`` (the same float32 operations, in place: a few ms for the node's
    64 x 300 ensemble): the lag-j correlation is rho^j. rho = 0 returns ``noise`` itself."""
    if not rho:
        return noise
    z = noise * math.sqrt(1.0 - rho * rho)
    z[0] = noise[0]
    for j in range(1, noise.shape[0]):
        z[j].add_(z[j - 1], alpha=rho)
    return z


class GenerativeHead(nn.Module, ABC):
    """p(z | c). ``loss`` trains it; ``sample`` draws differentiably (gradients reach c)."""

    def __init__(self, dim: int, cond_dim: int) -> None:
        super().__init__()
        self.dim = dim
        self.cond_dim = cond_dim

    @abstractmethod
    def loss(self, z1: torch.Tensor, c: torch.Tensor, generator: torch.Generator | None = None,
             truncate: bool = False) -> torch.Tensor:
        """Scalar training loss for targets z1 [B, D] under conditions c [B, C]; ``truncate``: the
        training source drawn within [-1, 1] as ``sample(truncate=True)`` draws it (train.fm_source),
        for heads that carry a source onto the data (Flow); the others refuse it."""

    def _no_truncated_source(self, truncate: bool) -> None:
        if truncate:
            raise ValueError(f"a {type(self).__name__} trains on no source that could be truncated "
                             "(train.fm_source: sampling is for Flow heads)")

    @abstractmethod
    def sample(self, c: torch.Tensor, generator: torch.Generator | None = None, steps: int = 40,
               solver: str = "euler", truncate: bool = False) -> torch.Tensor:
        """One draw z [B, D] per condition row; ``steps``/``solver`` are the sampler's
        (ignored by heads that draw in one pass), ``truncate`` limits the source to [-1, 1]."""

    @property
    def source_dim(self) -> int:
        """Width of the standard Gaussian source a draw is a deterministic map of (``integrate``)."""
        return self.dim

    @abstractmethod
    def integrate(self, z: torch.Tensor, c: torch.Tensor, steps: int = 40, solver: str = "euler") -> torch.Tensor:
        """The draw z [B, D] that the source [B, source_dim] maps to under c; ``sample`` is this map
        of its own standard draws. A caller that draws the source itself can correlate it across a
        rollout's transitions (SamplingConfig.source_correlation)."""
