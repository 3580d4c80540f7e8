"""Fit the reference's stiffness, coupling, damping and actuation gains on training transitions.

1. Least squares in torque space, from the nominal values: eq. 7 is linear in the five
   multipliers given finite-difference velocities and accelerations; rows are weighted per
   joint by dt / (M_ii / dt + d_i + dt k_i) (a torque error's effect on one step), with a
   small ridge toward 1 (the nominal values) and non-negativity.
2. A multiplicative coordinate search on the actual one-step error of the integrator in
   link-centre positions, starting from the better of nominal and least squares.
The result is never worse on the fit transitions than the nominal values.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.optimize import nnls

from spirob_description import forward_kinematics

from .reference import PhysicsParams, PhysicsReference


@dataclass
class FitReport:
    params: PhysicsParams
    nominal_rmse_mm: float
    least_squares_rmse_mm: float
    fitted_rmse_mm: float
    transitions: int

    def to_dict(self) -> dict:
        return {"params": self.params.to_dict(), "nominal_rmse_mm": self.nominal_rmse_mm,
                "least_squares_rmse_mm": self.least_squares_rmse_mm, "fitted_rmse_mm": self.fitted_rmse_mm,
                "transitions": self.transitions}


def one_step_rmse_mm(physics: PhysicsReference, q_prev, q_t, u_t, q_next, dt: float) -> float:
    """RMS link-centre error (mm) of q_phys_{t+1} against the recorded q_{t+1}."""
    pred = physics.next_configuration(q_t.double(), q_prev.double(), u_t.double(), dt)
    err = forward_kinematics(pred, physics.robot) - forward_kinematics(q_next.double(), physics.robot)
    return float(err.pow(2).sum(-1).mean().sqrt()) * 1e3


def _least_squares(physics: PhysicsReference, q_prev, q_t, q_next, u_t, dt: float, ridge: float) -> np.ndarray:
    q_prev, q_t, q_next, u_t = (x.double() for x in (q_prev, q_t, q_next, u_t))
    v = (q_next - q_prev) / (2 * dt)
    a = (q_next - 2 * q_t + q_prev) / dt**2
    mass_matrix, bias = physics._inertial_terms(q_t, v)
    y = (mass_matrix @ a[..., None])[..., 0] + bias
    diag, coupling, limit = physics.elastic_parts(q_t)
    tendon = physics.tendon_parts(q_t, u_t)
    columns = torch.stack([diag + limit, coupling, -physics.d_nom * v, tendon[:, 0], tendon[:, 1]], -1)  # [B, n, 5]
    m0 = torch.diagonal(physics.mass_matrix(torch.zeros_like(q_t[:1])), dim1=-2, dim2=-1)[0]
    weight = dt / (m0 / dt + physics.d_nom + dt * physics.k_nom)
    design = (columns * weight[:, None]).reshape(-1, 5).numpy()
    target = (y * weight).reshape(-1).numpy()
    lam = ridge * np.trace(design.T @ design) / 5
    design = np.vstack([design, np.sqrt(lam) * np.eye(5)])
    target = np.concatenate([target, np.sqrt(lam) * np.ones(5)])
    return nnls(design, target)[0]


def fit_physics(physics: PhysicsReference, q_prev: torch.Tensor, q_t: torch.Tensor, q_next: torch.Tensor,
                u_t: torch.Tensor, dt: float, rounds: int = 3, ridge: float = 1e-3) -> FitReport:
    """Fit on transitions (rows of q_prev, q_t, q_next [N, n], u_t [N, 2]); sets physics.params."""
    start = PhysicsParams.from_vector(physics.params.as_vector())

    def error(vector) -> float:
        physics.params = PhysicsParams.from_vector(vector)
        return one_step_rmse_mm(physics, q_prev, q_t, u_t, q_next, dt)

    nominal = start.as_vector()
    nominal_err = error(nominal)
    lsq = np.maximum(_least_squares(physics, q_prev, q_t, q_next, u_t, dt, ridge), 1e-3)
    lsq_err = error(lsq)
    best, best_err = (lsq, lsq_err) if lsq_err < nominal_err else (nominal, nominal_err)
    for r in range(rounds):
        factors = np.array([0.5, 0.8, 1.25, 2.0]) ** (0.5**r)
        for j in range(len(best)):
            for f in factors:
                trial = best.copy()
                trial[j] *= f
                trial_err = error(trial)
                if trial_err < best_err:
                    best, best_err = trial, trial_err
    physics.params = PhysicsParams.from_vector(best)
    return FitReport(physics.params, nominal_err, lsq_err, best_err, int(q_t.shape[0]))
