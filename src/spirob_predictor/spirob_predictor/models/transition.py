"""The learned one-interval transition: history + command + physics reference -> q_{t+1}.

It owns the normalizer (buffers, saved in the checkpoint) and the joint limits, and combines
the history/condition encoders with one generative head; CVAE and diffusion reuse all of it.
"""
from __future__ import annotations

import torch
from torch import nn

from ..config import ModelConfig
from ..data.normalizer import Normalizer
from .heads import HEADS, GenerativeHead
from .history_encoder import ConditionEncoder, HistoryEncoder


def build_head(cfg: ModelConfig, dim: int) -> GenerativeHead:
    if cfg.type not in HEADS:
        raise ValueError(f"no generative head for model type {cfg.type!r} (known: {sorted(HEADS)})")
    return HEADS[cfg.type](cfg, dim)


def limits_covering(lower: torch.Tensor, upper: torch.Tensor, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The joint limits ``lower``/``upper`` [n] widened to cover every configuration of q [..., n]
    (model.projection_limits "data": the range a soft-limited robot really holds)."""
    q = torch.as_tensor(q, dtype=torch.float32).reshape(-1, lower.shape[0])
    if q.shape[0] == 0 or not torch.isfinite(q).all():
        raise ValueError("joint limits from data need finite configurations, got none or a non-finite one")
    lower, upper = torch.as_tensor(lower, dtype=torch.float32), torch.as_tensor(upper, dtype=torch.float32)
    return torch.minimum(lower, q.min(0).values), torch.maximum(upper, q.max(0).values)


class TransitionModel(nn.Module):
    """Shapes as in history_encoder.py; ``lower``/``upper`` [n] are the joint limits of eq. 12."""

    def __init__(self, cfg: ModelConfig, normalizer: Normalizer, lower: torch.Tensor, upper: torch.Tensor) -> None:
        super().__init__()
        n = lower.shape[0]
        self.cfg = cfg
        self.normalizer = normalizer
        self.register_buffer("lower", torch.as_tensor(lower, dtype=torch.float32).clone())
        self.register_buffer("upper", torch.as_tensor(upper, dtype=torch.float32).clone())
        self.history_encoder = HistoryEncoder(n, cfg.gru_hidden, cfg.gru_layers)
        self.condition_encoder = ConditionEncoder(n, cfg.gru_hidden, cfg.cond_hidden, cfg.cond_dim, cfg.use_physics,
                                                  cfg.cond_layers)
        self.head = build_head(cfg, n)
        latent = int(getattr(cfg, "rollout_latent_dim", 0))
        if latent:
            # small, not zero: at A = 0 the Energy Score's gradient on A has mean zero (a saddle)
            self.latent_in = nn.Linear(latent, cfg.cond_dim, bias=False)
            nn.init.normal_(self.latent_in.weight, std=0.05)

    @property
    def uses_physics(self) -> bool:
        return self.cfg.use_physics

    @property
    def streams_history(self) -> bool:
        """The history code is carried through rollouts (model.history_encoder "stream")."""
        return getattr(self.cfg, "history_encoder", "window") == "stream"

    def condition(self, q_hist, u_hist, u_now, q_phys, history: torch.Tensor | None = None) -> torch.Tensor:
        """c_t [B, C] (eq. 8). ``history``: the history code [B, hidden] where the caller has
        it (a streamed state); else the GRU encodes the window q_hist, u_hist."""
        if history is None:
            history = self.history_encoder(q_hist, u_hist, self.normalizer)
        return self.condition_encoder(history, q_hist[:, -1], u_now, q_phys, self.normalizer)

    @property
    def latent_dim(self) -> int:
        """Width of the per-rollout latent (model.rollout_latent_dim; 0: none)."""
        return self.latent_in.in_features if hasattr(self, "latent_in") else 0

    def draw_latent(self, rows: int, generator: torch.Generator | None = None) -> torch.Tensor | None:
        """One latent w ~ N(0, I) per rollout row [rows, d], or None for a model without one."""
        if not self.latent_dim:
            return None
        return torch.randn(rows, self.latent_dim, generator=generator)

    def latent_shift(self, latent: torch.Tensor | None) -> torch.Tensor | None:
        """A w [rows, C], added to every transition's condition c_t of that rollout."""
        if latent is None:
            return None
        if latent.ndim != 2 or latent.shape[1] != self.latent_dim:
            raise ValueError(f"latent must be [rows, {self.latent_dim}], got {tuple(latent.shape)}")
        return self.latent_in(latent)

    @property
    def from_reference(self) -> bool:
        """Increments are measured from the physics reference (model.increment_base)."""
        return getattr(self.cfg, "increment_base", "state") == "reference"

    def increment_to_z(self, q_next: torch.Tensor, q_t: torch.Tensor, q_phys: torch.Tensor | None) -> torch.Tensor:
        """The head's target: (q_{t+1} - q_t - mu_Delta) / sigma_Delta (eq. 9), or from the
        reference (model.increment_base) (q_{t+1} - q_phys - mu_r) / sigma_r."""
        norm = self.normalizer
        if self.from_reference:
            return (q_next - self._reference(q_phys) - norm.residual_mean) / norm.residual_std
        return norm.delta_to_z(q_next - q_t)

    def z_to_next(self, z: torch.Tensor, q_t: torch.Tensor, q_phys: torch.Tensor | None) -> torch.Tensor:
        """increment_to_z's inverse, projected onto the joint limits (eq. 12)."""
        norm = self.normalizer
        if self.from_reference:
            return self.project(self._reference(q_phys) + norm.residual_mean + norm.residual_std * z)
        return self.project(q_t + norm.z_to_delta(z))

    @staticmethod
    def _reference(q_phys: torch.Tensor | None) -> torch.Tensor:
        if q_phys is None:
            raise ValueError("this model measures increments from the physics reference: q_phys is required")
        return q_phys

    def loss(self, q_hist, u_hist, u_now, q_phys, q_next, generator=None,
             history: torch.Tensor | None = None, truncate: bool = False) -> torch.Tensor:
        """The head's one-step loss on z1 (increment_to_z; eqs. 9-10);
        ``truncate``: a Flow head's source drawn within [-1, 1] (train.fm_source)."""
        z1 = self.increment_to_z(q_next, q_hist[:, -1], q_phys)
        return self.head.loss(z1, self.condition(q_hist, u_hist, u_now, q_phys, history), generator, truncate)

    def project(self, q: torch.Tensor) -> torch.Tensor:
        """Pi of eq. 12: clip every joint to its limits."""
        return torch.maximum(torch.minimum(q, self.upper), self.lower)

    def sample_next(self, q_hist, u_hist, u_now, q_phys, generator=None, steps: int = 40, solver: str = "euler",
                    truncate: bool = False, history: torch.Tensor | None = None,
                    condition: torch.Tensor | None = None, source: torch.Tensor | None = None) -> torch.Tensor:
        """One draw of q_{t+1} [B, n] per row (eqs. 11-12), differentiable. ``condition``: c_t
        where the caller has it (rows that share a history share it). ``source``: the head's
        standard Gaussian source [B, head.source_dim] (the Flow ODE's z0, DDIM's z_T, the CVAE's two
        noises) where the caller draws it (a correlated source), else the head draws its own from
        ``generator``."""
        c = self.condition(q_hist, u_hist, u_now, q_phys, history) if condition is None else condition
        if source is None:
            z = self.head.sample(c, generator, steps, solver, truncate)
        elif source.shape != (c.shape[0], self.head.source_dim):
            raise ValueError(f"a {type(self.head).__name__} source is [{c.shape[0]}, {self.head.source_dim}], "
                             f"got {tuple(source.shape)}")
        else:
            z = self.head.integrate(source, c, steps, solver)
        return self.z_to_next(z, q_hist[:, -1], q_phys)


def count_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters() if p.requires_grad)
