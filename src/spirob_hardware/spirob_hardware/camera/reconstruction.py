"""Causal joint-angle reconstruction: regularized nonlinear least squares through the FK.

For the valid markers m with measured base-frame positions z_m, minimise over q (23)

    sum_m |P_m(q) - z_m|^2 / sigma^2  +  ws^2 sum_i (q_{i+1} - q_i)^2  +  wt^2 |q - q_prior|^2

within the joint limits. Marker m sits on link k_m, so dP_m/dq_i = e_z x (P_m - J_i) for
i <= k_m (J_i: joint i) and 0 beyond: the Jacobian is one vectorised expression. The solver
is Levenberg-Marquardt with steps projected onto the limits, warm-started from the previous
frame; the smoothness term fills links without markers, the temporal term holds joints that
no visible marker constrains (hidden markers), so any subset of markers gives a solution.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spirob_description import RobotDescription, default_robot, joint_positions, marker_positions

from .config import ReconstructorConfig


@dataclass(frozen=True)
class Reconstruction:
    """q [n] rad; residual_px: RMS marker residual over the valid markers; iterations used."""

    q: np.ndarray
    residual_px: float
    marker_residual_px: np.ndarray  # [M], NaN where invalid
    iterations: int


class JointReconstructor:
    """Fits q to marker positions; ``m_per_px`` expresses residuals in pixels (noise units)."""

    def __init__(self, robot: RobotDescription | None = None, m_per_px: float = 1.1119e-3,
                 config: ReconstructorConfig | None = None) -> None:
        if not m_per_px > 0:
            raise ValueError(f"m_per_px must be positive, got {m_per_px!r}")
        self.robot = robot or default_robot()
        self.config = config or ReconstructorConfig()
        self.m_per_px = float(m_per_px)
        n = self.robot.n_joints
        self.lower, self.upper = self.robot.lower.copy(), self.robot.upper.copy()
        # Marker m depends on joints 1..k_m: mask[m, i] = i < k_m (0-based i).
        links = np.asarray(self.robot.marker_links)
        self._depends = np.arange(n)[None, :] < links[:, None]
        diff = np.zeros((n - 1, n))
        diff[np.arange(n - 1), np.arange(n - 1)] = -1.0
        diff[np.arange(n - 1), np.arange(1, n)] = 1.0
        cfg = self.config
        self._prior_hessian = cfg.smoothness_weight ** 2 * diff.T @ diff
        self._diff = diff

    def marker_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Marker positions [M, 2] (m) and dP/dq [M, 2, n] at q."""
        markers = marker_positions(q, self.robot)
        joints = joint_positions(q, self.robot)[:-1]
        lever = markers[:, None, :] - joints[None, :, :]  # [M, n, 2]
        jac = np.stack([-lever[..., 1], lever[..., 0]], axis=1) * self._depends[:, None, :]
        return markers, jac

    def solve(self, xy: np.ndarray, valid: np.ndarray, q_init: np.ndarray, q_prior: np.ndarray | None = None,
              max_iterations: int | None = None, temporal_weight: float | None = None) -> Reconstruction:
        """Best q for the valid rows of xy [M, 2] (m), starting from q_init.

        q_prior (default q_init) anchors the temporal term; ``temporal_weight`` overrides the
        configured one (0 when acquiring without a trustworthy previous pose).
        """
        cfg = self.config
        n = self.robot.n_joints
        xy = np.asarray(xy, dtype=float)
        valid = np.asarray(valid, dtype=bool)
        if xy.shape != (len(self.robot.marker_links), 2) or valid.shape != xy.shape[:1]:
            raise ValueError(f"xy must be [{len(self.robot.marker_links)}, 2] with a matching valid mask, "
                             f"got {xy.shape} and {valid.shape}")
        if not np.all(np.isfinite(xy[valid])):
            raise ValueError("valid marker positions must be finite")
        q = np.clip(np.asarray(q_init, dtype=float), self.lower, self.upper)
        prior = q.copy() if q_prior is None else np.asarray(q_prior, dtype=float)
        wt2 = (cfg.temporal_weight if temporal_weight is None else temporal_weight) ** 2
        hess_prior = self._prior_hessian + wt2 * np.eye(n)
        scale = 1.0 / (self.m_per_px * cfg.marker_sigma_px)  # metres -> noise units
        target = xy[valid]

        def cost_terms(q_: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
            markers, jac = self.marker_jacobian(q_)
            r = (markers[valid] - target).reshape(-1) * scale
            j = jac[valid].reshape(-1, n) * scale
            dq = q_ - prior
            smooth = cfg.smoothness_weight * (self._diff @ q_)
            cost = r @ r + smooth @ smooth + wt2 * dq @ dq
            grad = j.T @ r + self._prior_hessian @ q_ + wt2 * dq
            return cost, grad, j.T @ j + hess_prior

        cost, grad, hess = cost_terms(q)
        damping = 1e-3
        iterations = 0
        budget = cfg.max_iterations if max_iterations is None else max_iterations
        for iterations in range(1, budget + 1):
            step = np.linalg.solve(hess + damping * (np.diag(np.diag(hess)) + 1e-9 * np.eye(n)), -grad)
            q_new = np.clip(q + step, self.lower, self.upper)
            new_cost, new_grad, new_hess = cost_terms(q_new)
            if new_cost < cost:
                moved = float(np.max(np.abs(q_new - q)))
                q, cost, grad, hess = q_new, new_cost, new_grad, new_hess
                damping = max(damping / 3.0, 1e-7)
                if moved < cfg.tolerance_rad:
                    break
            else:
                damping *= 4.0
                if damping > 1e6:
                    break
        markers = marker_positions(q, self.robot)
        per_marker = np.full(valid.shape, np.nan)
        per_marker[valid] = np.linalg.norm(markers[valid] - target, axis=-1) / self.m_per_px
        rms = float(np.sqrt(np.mean(per_marker[valid] ** 2))) if valid.any() else float("nan")
        return Reconstruction(q, rms, per_marker, iterations)
