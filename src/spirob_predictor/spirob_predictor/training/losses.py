"""Geometric Energy-Score training loss (eqs. 13-16) over K >= 2 rollouts through FK.

Positions P [..., H, n, 2] are link centres. Distances (eq. 14 and its variants):
body = RMS over links and steps, ee = RMS of the last link over steps, terminal = RMS over
links at the final step, all / s_p; motion = RMS over links and steps of the backward-difference
velocity error (the first difference from the observed starting shape), / s_v.
"""
from __future__ import annotations

from typing import Callable

import torch

from ..config import DISTANCES

_EPS = 1e-12  # keeps sqrt differentiable where two rollouts coincide


def _rms(diff: torch.Tensor, dims: tuple[int, ...]) -> torch.Tensor:
    return torch.sqrt(diff.pow(2).sum(-1).mean(dims) + _EPS)


def body_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return _rms(a - b, (-2, -1))


def ee_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return _rms((a - b)[..., -1, :], (-1,))


def terminal_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return _rms((a - b)[..., -1, :, :], (-1,))


def fair_energy_score(pred: torch.Tensor, obs: torch.Tensor,
                      distance: Callable[[torch.Tensor, torch.Tensor], torch.Tensor]) -> torch.Tensor:
    """Eq. 13 for pred [K, B, ...] and obs [B, ...] -> [B]:
    mean_k d(P^k, P) - 1 / (2 K (K - 1)) sum_{k != l} d(P^k, P^l).

    The differentiable training loss. Selection and evaluation score with
    ``evaluation.metrics.energy_score_mm`` (numpy, float64); with ``body_distance`` the two
    agree to 1e-6 mm (test_predictor_losses)."""
    k = pred.shape[0]
    if k < 2:
        raise ValueError(f"the fair Energy Score needs K >= 2 samples, got {k}")
    to_obs = distance(pred, obs[None]).mean(0)
    pair = distance(pred[:, None], pred[None, :])  # [K, K, B]
    off_diagonal = 1.0 - torch.eye(k, dtype=pair.dtype)
    spread = (pair * off_diagonal.reshape(k, k, *([1] * (pair.ndim - 2)))).sum((0, 1))
    return to_obs - spread / (2 * k * (k - 1))


class GeometricLoss:
    """L_geo = sum_r w_r E_{d_r} (eq. 16), averaged over histories.

    Args:
        weights: w_r per distance name (body, ee, terminal, motion).
        pos_scale: s_p (m); vel_scale: s_v (m/s); dt: the recorded interval (s).
    """

    def __init__(self, weights: dict[str, float], pos_scale: float, vel_scale: float, dt: float) -> None:
        unknown = sorted(set(weights) - set(DISTANCES))
        if unknown or pos_scale <= 0 or vel_scale <= 0 or dt <= 0:
            raise ValueError(f"bad geometric loss settings: unknown {unknown}, s_p {pos_scale}, s_v {vel_scale}, dt {dt}")
        self.weights = {r: float(weights.get(r, 0.0)) for r in DISTANCES}
        self.pos_scale, self.vel_scale, self.dt = float(pos_scale), float(vel_scale), float(dt)

    def __call__(self, pred: torch.Tensor, obs: torch.Tensor, start: torch.Tensor,
                 pred_start: torch.Tensor | None = None) -> tuple[torch.Tensor, dict]:
        """pred [K, B, H, n, 2], obs [B, H, n, 2], start [B, n, 2] (observed P_t) -> (scalar, parts).
        ``pred_start`` [K, B, n, 2]: where each rollout itself was at t, when that is not the
        observed P_t (a burned-in rollout, train.rollout_burn_in); its motion starts there."""
        parts: dict[str, torch.Tensor] = {}
        scaled_pred, scaled_obs = pred / self.pos_scale, obs / self.pos_scale
        for name, dist in (("body", body_distance), ("ee", ee_distance), ("terminal", terminal_distance)):
            if self.weights[name] > 0:
                parts[name] = fair_energy_score(scaled_pred, scaled_obs, dist).mean()
        if self.weights["motion"] > 0:
            def velocity(p, p0):
                return torch.diff(torch.cat([p0.expand(*p.shape[:-3], 1, *p.shape[-2:]), p], -3), dim=-3) / (
                    self.dt * self.vel_scale)
            v_pred = velocity(pred, (start[None] if pred_start is None else pred_start)[:, :, None])
            v_obs = velocity(obs, start[:, None])
            parts["motion"] = fair_energy_score(v_pred, v_obs, body_distance).mean()
        total = sum(self.weights[name] * value for name, value in parts.items())
        return total, {name: float(value.detach()) for name, value in parts.items()}
