"""Conditional VAE head (the paper's CVAE baseline, after Ivanovic et al. / Trajectron++).

Same target z (normalized increment, eq. 9) and condition c as the Flow; only p(z | c) differs:

    recognition  q_phi(w | z, c) = N(mu_q, diag sigma_q^2)   (training only)
    prior        p_psi(w | c)    = N(mu_p, diag sigma_p^2)   (conditional, learned)
    decoder      p_theta(z | w, c) = N(mu_d, diag sigma_d^2) (heteroscedastic)

Why a *conditional* prior rather than N(0, I): how much unexplained variability a transition
has depends on the condition (a robot at rest under constant tension vs. one mid-curl under a
disturbance), and a learned p(w | c) lets the latent mass follow it; it is also what
Trajectron++ (p_psi(z | x)) and Sohn et al. 2015 use, and it closes the gap between training
(w from q) and sampling (w from the prior) that a fixed N(0, I) leaves to the KL term alone.
Why a heteroscedastic decoder: with the mean alone, every bit of spread must pass through the
latent, which the KL pushes to collapse (under-dispersed ensembles); with a fixed unit
variance the likelihood would be far too broad on the normalized scale.

Training objective (per target dimension, like the Flow's eq. 10):
    [ -log p_theta(z | w, c) + beta(step) * sum_j max(KL_j, free_bits) ] / D,   w ~ q_phi
KL annealing is Trajectron++'s sigmoid schedule beta(step) = beta_start + (beta_max -
beta_start) * sigmoid((step - crossover) / divisor), counted in training calls of ``loss``
(a buffer, so it is saved in the checkpoint and survives a resume). Trajectron++'s crossover
of 400 steps, with a softer divisor (100 instead of 4): beta ~0.02 at the start, ~0.98 after
800 steps, i.e. within the first half of the paper-size config's ~1600 one-step updates,
so the prior is fitted at full weight well before the rollout stage; free bits (Kingma et al.
2016) clamp each latent dimension's batch-mean KL from below so the latent stays in use.
Sampling draws w from the prior and z from the decoder with reparameterised noise, so a draw
is differentiable w.r.t. c (the Energy-Score rollout stage trains through it); ``steps`` and
``solver`` do not apply (one pass), ``truncate`` limits both noises to [-1, 1]. The two noises
together are the head's source (``integrate``), which a rollout can correlate in time.
"""
from __future__ import annotations

import math

import torch
from torch import nn

from .base import GenerativeHead, source_noise
from .flow import _ResidualBlock

_LOG_VAR_RANGE = (-12.0, 4.0)  # keeps exp() finite and the NLL bounded early in training


class ResidualGaussianMLP(nn.Module):
    """x [B, in] -> (mean [B, out], log-variance [B, out]): a linear input layer, ``layers - 1``
    residual blocks of ``hidden`` (the Flow head's block) and a LayerNorm-SiLU-linear output."""

    def __init__(self, in_dim: int, out_dim: int, hidden: int, layers: int) -> None:
        super().__init__()
        self.inp = nn.Linear(in_dim, hidden)
        self.blocks = nn.Sequential(*[_ResidualBlock(hidden) for _ in range(max(layers - 1, 0))])
        self.out_norm = nn.LayerNorm(hidden)
        self.out = nn.Linear(hidden, 2 * out_dim)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mean, log_var = self.out(nn.functional.silu(self.out_norm(self.blocks(self.inp(x))))).chunk(2, -1)
        return mean, log_var.clamp(*_LOG_VAR_RANGE)


class CVAEHead(GenerativeHead):
    """Args:
        dim, cond_dim: target and condition widths.
        hidden, layers: width and depth of each of the three networks (recognition, prior, decoder).
        latent_dim: size of the Gaussian latent w.
        free_bits: nats per latent dimension below which the KL is not penalised.
        beta_start, beta_max, kl_crossover, kl_divisor: the sigmoid KL-annealing schedule (steps).
    """

    @classmethod
    def from_config(cls, cfg, dim: int) -> "CVAEHead":
        """The head a ModelConfig describes (cond_dim, head_hidden, head_layers)."""
        return cls(dim, cfg.cond_dim, cfg.head_hidden, cfg.head_layers)

    def __init__(self, dim: int, cond_dim: int, hidden: int = 384, layers: int = 3, latent_dim: int = 16,
                 free_bits: float = 0.05, beta_start: float = 1e-4, beta_max: float = 1.0, kl_crossover: int = 400,
                 kl_divisor: float = 100.0) -> None:
        super().__init__(dim, cond_dim)
        if latent_dim < 1 or free_bits < 0 or not 0 <= beta_start <= beta_max or kl_divisor <= 0:
            raise ValueError(f"bad CVAE settings: latent_dim {latent_dim}, free_bits {free_bits}, beta "
                             f"{beta_start}..{beta_max}, kl_divisor {kl_divisor}")
        self.latent_dim = latent_dim
        self.free_bits = float(free_bits)
        self.beta_start, self.beta_max = float(beta_start), float(beta_max)
        self.kl_crossover, self.kl_divisor = float(kl_crossover), float(kl_divisor)
        self.recognition = ResidualGaussianMLP(dim + cond_dim, latent_dim, hidden, layers)
        self.prior = ResidualGaussianMLP(cond_dim, latent_dim, hidden, layers)
        self.decoder = ResidualGaussianMLP(latent_dim + cond_dim, dim, hidden, layers)
        self.register_buffer("train_steps", torch.zeros((), dtype=torch.long))

    def beta(self, step: int | None = None) -> float:
        """KL weight after ``step`` training calls (default: the current count)."""
        step = int(self.train_steps) if step is None else step
        return self.beta_start + (self.beta_max - self.beta_start) / (
            1.0 + math.exp(-(step - self.kl_crossover) / self.kl_divisor))

    def terms(self, z1: torch.Tensor, c: torch.Tensor, generator: torch.Generator | None = None
              ) -> tuple[torch.Tensor, torch.Tensor]:
        """(NLL [B] of z1 under the decoder with w ~ q, KL [B, latent] of q from the prior), in nats."""
        mu_q, lv_q = self.recognition(torch.cat([z1, c], -1))
        mu_p, lv_p = self.prior(c)
        w = mu_q + torch.exp(0.5 * lv_q) * torch.randn(mu_q.shape, generator=generator, dtype=mu_q.dtype)
        mu_d, lv_d = self.decoder(torch.cat([w, c], -1))
        nll = 0.5 * ((z1 - mu_d).pow(2) * torch.exp(-lv_d) + lv_d + math.log(2 * math.pi)).sum(-1)
        kl = 0.5 * (lv_p - lv_q + (torch.exp(lv_q) + (mu_q - mu_p).pow(2)) * torch.exp(-lv_p) - 1.0)
        return nll, kl

    def loss(self, z1: torch.Tensor, c: torch.Tensor, generator: torch.Generator | None = None,
             truncate: bool = False) -> torch.Tensor:
        """Negative annealed ELBO with free bits, per target dimension; counts training steps."""
        self._no_truncated_source(truncate)
        nll, kl = self.terms(z1, c, generator)
        kl_penalised = torch.clamp(kl.mean(0), min=self.free_bits).sum()
        beta = self.beta()
        if self.training and torch.is_grad_enabled():
            self.train_steps += 1
        return (nll.mean() + beta * kl_penalised) / self.dim

    def sample(self, c: torch.Tensor, generator: torch.Generator | None = None, steps: int = 40,
               solver: str = "euler", truncate: bool = False) -> torch.Tensor:
        """w ~ p(w | c), z ~ p(z | w, c); one pass (``steps``, ``solver`` unused): ``integrate`` of
        the latent's noise, then the decoder's, drawn in that order."""
        rows = c.shape[0]
        noise = torch.cat([source_noise((rows, self.latent_dim), generator, truncate, c.dtype),
                           source_noise((rows, self.dim), generator, truncate, c.dtype)], -1)
        return self.integrate(noise, c)

    @property
    def source_dim(self) -> int:
        """The latent's noise and the decoder's together: all of a draw's randomness."""
        return self.latent_dim + self.dim

    def integrate(self, z: torch.Tensor, c: torch.Tensor, steps: int = 40, solver: str = "euler") -> torch.Tensor:
        """``sample`` from the given noises z = [e_w, e_z] [B, latent_dim + D] (``steps``, ``solver``
        unused): w = mu_p + sigma_p e_w, then mu_d + sigma_d e_z."""
        mu_p, lv_p = self.prior(c)
        w = mu_p + torch.exp(0.5 * lv_p) * z[:, :self.latent_dim]
        mu_d, lv_d = self.decoder(torch.cat([w, c], -1))
        return mu_d + torch.exp(0.5 * lv_d) * z[:, self.latent_dim:]
