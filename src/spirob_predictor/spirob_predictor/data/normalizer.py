"""Normalization statistics, fitted on the training split only and stored in the checkpoint.

mu_Delta, sigma_Delta of the configuration increments (eq. 9) define the generative target;
q and u statistics scale the history-encoder inputs; s_p and s_v are the geometric loss's
position and velocity scales (eq. 15). mu_r, sigma_r of the residual q_{t+1} - q_phys_{t+1}
define the target of a model that measures increments from the physics reference
(model.increment_base "reference"); elsewhere they stay 0 and 1.
"""
from __future__ import annotations

import torch
from torch import nn


def _positive_std(x: torch.Tensor) -> torch.Tensor:
    """Per-column std with a floor, so a joint that never moved cannot divide by zero."""
    std = x.std(0, unbiased=False)
    floor = torch.clamp(std.max() * 1e-3, min=1e-8)
    return torch.clamp(std, min=floor)


class Normalizer(nn.Module):
    """Buffers: delta_mean/std [n], q_mean/std [n], u_mean/std [2], pos_scale, vel_scale,
    residual_mean/std [n]."""

    def __init__(self, n_joints: int) -> None:
        super().__init__()
        for name, size in (("delta", n_joints), ("q", n_joints), ("u", 2), ("residual", n_joints)):
            self.register_buffer(f"{name}_mean", torch.zeros(size))
            self.register_buffer(f"{name}_std", torch.ones(size))
        self.register_buffer("pos_scale", torch.ones(()))
        self.register_buffer("vel_scale", torch.ones(()))

    @classmethod
    def fit(cls, q: torch.Tensor, delta: torch.Tensor, u: torch.Tensor, positions: torch.Tensor,
            velocities: torch.Tensor, residual: torch.Tensor | None = None) -> "Normalizer":
        """q [N, n], delta [N, n] (q_{t+1} - q_t), u [N, 2], link-centre positions [N, n, 2] and
        their backward-difference velocities [N, n, 2], all from training transitions; ``residual``
        [N, n] (q_{t+1} - q_phys_{t+1}) where the model measures increments from the reference."""
        named = [("q", q), ("delta", delta), ("u", u), ("positions", positions), ("velocities", velocities)]
        for name, x in named + ([("residual", residual)] if residual is not None else []):
            if x.shape[0] < 2 or not torch.isfinite(x).all():
                raise ValueError(f"normalizer: {name} needs >= 2 finite rows, got shape {tuple(x.shape)}")
        norm = cls(q.shape[-1])
        norm.delta_mean.copy_(delta.mean(0))
        norm.delta_std.copy_(_positive_std(delta))
        norm.q_mean.copy_(q.mean(0))
        norm.q_std.copy_(_positive_std(q))
        norm.u_mean.copy_(u.mean(0))
        norm.u_std.copy_(_positive_std(u))
        centred = positions - positions.mean(0)
        norm.pos_scale.copy_(torch.clamp(centred.pow(2).sum(-1).mean().sqrt(), min=1e-6))
        norm.vel_scale.copy_(torch.clamp(velocities.pow(2).sum(-1).mean().sqrt(), min=1e-6))
        if residual is not None:
            norm.residual_mean.copy_(residual.mean(0))
            norm.residual_std.copy_(_positive_std(residual))
        return norm

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs) -> None:
        """Checkpoints from before the residual statistics load with them at 0 and 1 (their
        models measure increments from the state and never read them)."""
        for name in ("residual_mean", "residual_std"):
            state_dict.setdefault(prefix + name, getattr(self, name).detach().clone())
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)

    def delta_to_z(self, delta: torch.Tensor) -> torch.Tensor:
        return (delta - self.delta_mean) / self.delta_std

    def z_to_delta(self, z: torch.Tensor) -> torch.Tensor:
        return self.delta_mean + self.delta_std * z

    def normalize_q(self, q: torch.Tensor) -> torch.Tensor:
        return (q - self.q_mean) / self.q_std

    def normalize_u(self, u: torch.Tensor) -> torch.Tensor:
        return (u - self.u_mean) / self.u_std
