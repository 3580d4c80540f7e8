"""Fit the reference's stiffness, coupling, damping and actuation gains on training transitions.

1. Least squares in torque space, from the nominal values: eq. 7 (with the friction terms) is
   linear in the seven multipliers given finite-difference velocities and accelerations; rows
   are weighted per joint by dt / (M_ii / dt + d_i + dt k_i) (a torque error's effect on one
   step), with a small ridge toward 1 (the nominal values) and bounds.
2. A multiplicative coordinate search on the error of open-loop rollouts of the integrator
   over short recorded windows (link-centre positions, every step), starting from the better
   of nominal and least squares. One-step error alone hardly sees the static balance
   (stiffness against actuation gain), which decides where a longer rollout ends up.
The result is never worse on the fit windows than the nominal values. Every multiplier stays
within BOUNDS of nominal: a transition fit left free traded stiffness against gain and damping
down to 1-5 % of nominal, a reference that no longer resembled the robot.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.optimize import lsq_linear

from spirob_description import forward_kinematics

from .reference import PhysicsParams, PhysicsReference

BOUNDS = (0.1, 10.0)  # multipliers on the nominal mechanics the fit may choose


@dataclass
class FitReport:
    """Errors are RMS link-centre errors (mm) of open-loop rollouts over the fit windows."""

    params: PhysicsParams
    nominal_rmse_mm: float
    least_squares_rmse_mm: float
    fitted_rmse_mm: float
    windows: int
    window_steps: int

    def to_dict(self) -> dict:
        return {"params": self.params.to_dict(), "nominal_rmse_mm": self.nominal_rmse_mm,
                "least_squares_rmse_mm": self.least_squares_rmse_mm, "fitted_rmse_mm": self.fitted_rmse_mm,
                "windows": self.windows, "window_steps": self.window_steps}


def _least_squares(physics: PhysicsReference, q_prev, q_t, q_next, u_t, dt: float, ridge: float) -> np.ndarray:
    q_prev, q_t, q_next, u_t = (x.double() for x in (q_prev, q_t, q_next, u_t))
    v = (q_next - q_prev) / (2 * dt)
    a = (q_next - 2 * q_t + q_prev) / dt**2
    mass_matrix, bias = physics._inertial_terms(q_t, v)
    y = (mass_matrix @ a[..., None])[..., 0] + bias
    diag, coupling, limit = physics.elastic_parts(q_t)
    tendon = physics.tendon_parts(q_t, u_t)
    friction = [-(d @ v[..., None])[..., 0] for d in (physics.surface_friction_damping(q_t, v),
                                                       physics.internal_friction_damping(q_t, v))]
    columns = torch.stack([diag + limit, coupling, -physics.d_nom * v, tendon[:, 0], tendon[:, 1], *friction],
                          -1)  # [B, n, 7]
    m0 = torch.diagonal(physics.mass_matrix(torch.zeros_like(q_t[:1])), dim1=-2, dim2=-1)[0]
    weight = dt / (m0 / dt + physics.d_nom + dt * physics.k_nom)
    m = columns.shape[-1]
    design = (columns * weight[:, None]).reshape(-1, m).numpy()
    target = (y * weight).reshape(-1).numpy()
    lam = ridge * np.trace(design.T @ design) / m
    design = np.vstack([design, np.sqrt(lam) * np.eye(m)])
    target = np.concatenate([target, np.sqrt(lam) * np.ones(m)])
    return lsq_linear(design, target, bounds=BOUNDS).x


def rollout_rmse_mm(physics: PhysicsReference, q: torch.Tensor, u: torch.Tensor, dt: float) -> float:
    """Open-loop rollouts from recorded windows q [N, W + 2, n] (the first two rows are the
    history q_{t-1}, q_t), commands u [N, W, 2] (u_t ..): RMS link-centre error (mm) over the
    W predicted steps; each step uses the backward-difference velocity, as the reference does."""
    q = q.double()
    q_prev, q_t = q[:, 0], q[:, 1]
    errors = []
    for j in range(u.shape[1]):
        q_next = physics.next_configuration(q_t, q_prev, u[:, j].double(), dt)
        errors.append(forward_kinematics(q_next, physics.robot) - forward_kinematics(q[:, j + 2], physics.robot))
        q_prev, q_t = q_t, q_next
    return float(torch.stack(errors).pow(2).sum(-1).mean().sqrt()) * 1e3


def fit_physics(physics: PhysicsReference, q: torch.Tensor, u: torch.Tensor, dt: float, rounds: int = 3,
                ridge: float = 1e-3) -> FitReport:
    """Fit on recorded windows q [N, W + 2, n], u [N, W, 2] (see ``rollout_rmse_mm``);
    sets physics.params and reports the rollout errors (mm) before and after."""
    if q.ndim != 3 or u.shape != (q.shape[0], q.shape[1] - 2, 2) or q.shape[1] < 3:
        raise ValueError(f"need windows q [N, W + 2, n] and u [N, W, 2], got {tuple(q.shape)}, {tuple(u.shape)}")
    start = PhysicsParams.from_vector(physics.params.as_vector())

    def error(vector) -> float:
        physics.params = PhysicsParams.from_vector(vector)
        return rollout_rmse_mm(physics, q, u, dt)

    triples = [q[:, j:j + 3] for j in range(u.shape[1])]
    q_prev, q_t, q_next = (torch.cat([w[:, k] for w in triples]) for k in range(3))
    u_t = u.transpose(0, 1).reshape(-1, 2)
    nominal = start.as_vector()
    nominal_err = error(nominal)
    lsq = np.clip(_least_squares(physics, q_prev, q_t, q_next, u_t, dt, ridge), *BOUNDS)
    lsq_err = error(lsq)
    best, best_err = (lsq, lsq_err) if lsq_err < nominal_err else (nominal, nominal_err)
    for r in range(rounds):
        factors = np.array([0.5, 0.8, 1.25, 2.0]) ** (0.5**r)
        for j in range(len(best)):
            for f in factors:
                trial = best.copy()
                trial[j] = np.clip(trial[j] * f, *BOUNDS)
                if trial[j] == best[j]:  # pinned at a bound: the same rollout again
                    continue
                trial_err = error(trial)
                if trial_err < best_err:
                    best, best_err = trial, trial_err
    physics.params = PhysicsParams.from_vector(best)
    return FitReport(physics.params, nominal_err, lsq_err, best_err, int(q.shape[0]), int(u.shape[1]))
