"""Nominal structural-dynamics reference q_phys_{t+1} (eqs. 7-8), batched torch, no autograd.

    M_p(q) qdd + C_p(q, qd) qd + K_eff(q) (q - q_ref) + D qd = tau_ten(q, u) = -J_l(q)^T T(u)

Planar serial chain: link i has mass m_i and inertia I_i about its centre, which lies
``link_center_offsets_m[i]`` along the link from joint i. K_eff is the diagonal joint stiffness
plus the elastic layer's coupling between neighbours (a spring on q_i - q_{i+1}) plus a
stiffening that grows linearly inside ``limit_margin_rad`` of a joint limit. The tip joints are
heavily overdamped (d/I ~ 1e5 1/s), so each substep is linearly implicit in damping and
stiffness, (M + h D + h^2 K) dv = h f, which is stable at any substep length.
Only an input to the learned model (a condition): it runs under ``torch.no_grad``.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields

import numpy as np
import torch

from spirob_description import NominalMechanics, RobotDescription, TendonRouting


@dataclass
class PhysicsParams:
    """Multipliers on the nominal mechanics, fitted on training transitions (1 = nominal).

    Args:
        stiffness_scale: on the diagonal joint stiffness k_i (and the limit stiffening).
        coupling_scale: on the neighbour-coupling stiffness.
        damping_scale: on the joint damping d_i.
        actuation_gain: effective tension per commanded tension, per tendon (T = g * u).
    """

    stiffness_scale: float = 1.0
    coupling_scale: float = 1.0
    damping_scale: float = 1.0
    actuation_gain: list[float] = field(default_factory=lambda: [1.0, 1.0])

    def __post_init__(self) -> None:
        self.actuation_gain = [float(g) for g in self.actuation_gain]
        if len(self.actuation_gain) != 2:
            raise ValueError(f"actuation_gain needs 2 values (one per tendon), got {self.actuation_gain}")
        for f in fields(self):
            values = np.atleast_1d(getattr(self, f.name))
            if not np.all(np.isfinite(values)) or np.any(values < 0):
                raise ValueError(f"physics.{f.name} must be finite and >= 0, got {getattr(self, f.name)}")

    def as_vector(self) -> np.ndarray:
        return np.array([self.stiffness_scale, self.coupling_scale, self.damping_scale, *self.actuation_gain])

    @classmethod
    def from_vector(cls, v) -> "PhysicsParams":
        v = [float(x) for x in v]
        return cls(v[0], v[1], v[2], [v[3], v[4]])

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "PhysicsParams":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"physics params: unknown keys {unknown}; known {sorted(known)}")
        return cls(**data)


class PhysicsReference:
    """The nominal model of one robot; all methods take batches [..., n] (any leading shape)."""

    def __init__(self, robot: RobotDescription, mechanics: NominalMechanics | None = None,
                 params: PhysicsParams | None = None, substeps: int = 4, armature_kgm2: float = 0.0) -> None:
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        if not (np.isfinite(armature_kgm2) and armature_kgm2 >= 0):
            raise ValueError(f"armature_kgm2 must be finite and >= 0, got {armature_kgm2}")
        self.armature = float(armature_kgm2)
        self.robot = robot
        self.mechanics = mechanics or NominalMechanics.load()
        self.params = params or PhysicsParams()
        self.substeps = int(substeps)
        self.routing = TendonRouting(robot)
        mech, dt64 = self.mechanics, torch.float64
        self.n = robot.n_joints

        def t(x):
            return torch.as_tensor(np.asarray(x, dtype=float), dtype=dt64)

        self.mass = t(robot.link_masses_kg)
        self.inertia = t(robot.link_inertias_kgm2)
        self.length = t(robot.link_lengths_m)
        self.centre = t(robot.link_center_offsets_m)
        self.k_nom = t(mech.joint_stiffness(robot))
        self.kc_nom = t(mech.coupling_stiffness(robot))
        self.d_nom = t(mech.joint_damping(robot))
        self.q_ref = t(mech.q_ref(robot))
        self.lower = t(robot.lower)
        self.upper = t(robot.upper)
        self.margin = float(mech.limit_margin_rad)
        self.limit_gain = float(mech.limit_stiffness_gain)
        idx = torch.arange(self.n)
        self._below = (idx[None, :] <= idx[:, None]).to(dt64)  # [i, k]: joint k moves link i
        # sum_{i >= max(k, l)} I_i.
        self._mass_flat = self.mass.repeat_interleave(2)  # matches the (i, x) flattening
        # Rotational part of M plus any rotor-like inertia on each hinge (armature).
        self._m_rot = (torch.einsum("i,ik,il->kl", self.inertia, self._below, self._below)
                       + self.armature * torch.eye(self.n, dtype=dt64))

    # --- terms of eq. 7 --------------------------------------------------------------
    def _points(self, q: torch.Tensor):
        phi = torch.cumsum(q, -1)
        direction = torch.stack([torch.cos(phi), torch.sin(phi)], -1)  # [..., n, 2]
        seg = self.length[:, None] * direction
        joints = torch.cumsum(seg, -2) - seg  # start of link i = joint i
        centres = joints + self.centre[:, None] * direction
        return direction, joints, centres

    def _lever(self, q: torch.Tensor):
        """Flattened levers [..., k, (i, x)] with D[i, k] = p_i - r_k for k <= i else 0
        (J_v[i, k] = perp(D[i, k])), plus the link directions."""
        direction, joints, centres = self._points(q)
        lever = (centres[..., :, None, :] - joints[..., None, :, :]) * self._below[..., None]
        return lever.transpose(-3, -2).reshape(*q.shape[:-1], self.n, 2 * self.n), direction

    def _inertial_terms(self, q: torch.Tensor, qd: torch.Tensor):
        """M_p(q) [..., n, n] and C_p(q, qd) qd [..., n], sharing one lever computation.
        The bias is sum_i m_i J_vi^T a_i, a_i the centre acceleration at qdd = 0."""
        flat, direction = self._lever(q)
        weighted = flat * self._mass_flat
        mass_matrix = weighted @ flat.transpose(-1, -2) + self._m_rot
        w2 = torch.cumsum(qd, -1) ** 2
        seg_acc = -(self.length * w2)[..., None] * direction
        acc = torch.cumsum(seg_acc, -2) - seg_acc - (self.centre * w2)[..., None] * direction
        # perp(D) . a = D_x a_y - D_y a_x
        rotated = torch.stack([acc[..., 1], -acc[..., 0]], -1).reshape(*q.shape[:-1], 2 * self.n, 1)
        bias = (weighted @ rotated)[..., 0]
        return mass_matrix, bias

    def mass_matrix(self, q: torch.Tensor) -> torch.Tensor:
        return self._inertial_terms(q, torch.zeros_like(q))[0]

    def bias_torque(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        return self._inertial_terms(q, qd)[1]

    def elastic_parts(self, q: torch.Tensor):
        """(diagonal, coupling, limit) restoring torques at unit scales; each [..., n]."""
        e = q - self.q_ref
        diag = -self.k_nom * e
        spring = self.kc_nom * (e[..., :-1] - e[..., 1:])  # force on joint i from pair (i, i+1)
        zero = torch.zeros_like(e[..., :1])
        coupling = torch.cat([-spring, zero], -1) + torch.cat([zero, spring], -1)
        over = torch.relu(q - (self.upper - self.margin)) - torch.relu((self.lower + self.margin) - q)
        limit = -self.limit_gain * self.k_nom * over
        return diag, coupling, limit

    def tendon_parts(self, q: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """Per-tendon torques -J_l^T T at unit gain, [..., 2, n]; tensions are pull-only."""
        jac = self.routing.jacobian(q)  # [..., 2, n]
        return -jac * torch.clamp(u, min=0.0)[..., :, None]

    def _stiffness_matrix(self, q: torch.Tensor) -> torch.Tensor:
        p = self.params
        near = ((q > self.upper - self.margin) | (q < self.lower + self.margin)).to(q.dtype)
        k_diag = p.stiffness_scale * self.k_nom * (1.0 + self.limit_gain * near)
        kc = p.coupling_scale * self.kc_nom
        diag = k_diag + torch.cat([kc, kc.new_zeros(1)]) + torch.cat([kc.new_zeros(1), kc])
        out = torch.diag_embed(diag)
        off = torch.diag_embed(-kc.expand(*q.shape[:-1], -1), offset=1)
        return out + off + off.transpose(-1, -2)

    def applied_torque(self, q: torch.Tensor, qd: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """Elastic, damping and tendon torques (everything of eq. 7 but the inertial terms)."""
        p = self.params
        diag, coupling, limit = self.elastic_parts(q)
        gain = torch.as_tensor(p.actuation_gain, dtype=q.dtype)
        tendon = (self.tendon_parts(q, u) * gain[:, None]).sum(-2)
        return (p.stiffness_scale * (diag + limit) + p.coupling_scale * coupling
                - p.damping_scale * self.d_nom * qd + tendon)

    # --- integration -----------------------------------------------------------------
    @torch.no_grad()
    def integrate(self, q: torch.Tensor, qd: torch.Tensor, u: torch.Tensor, dt: float):
        """Advance (q, qd) by dt under constant command u [..., 2]; returns (q, qd) float64."""
        q, qd, u = (x.detach().to(torch.float64) for x in (q, qd, u))
        h = dt / self.substeps
        damping = torch.diag_embed(self.params.damping_scale * self.d_nom).expand(*q.shape[:-1], -1, -1)
        for _ in range(self.substeps):
            mass_matrix, bias = self._inertial_terms(q, qd)
            a = mass_matrix + h * damping + h * h * self._stiffness_matrix(q)
            dv = torch.linalg.solve(a, h * (self.applied_torque(q, qd, u) - bias))
            qd = qd + dv
            q_new = q + h * qd
            clipped = torch.clamp(q_new, self.lower, self.upper)
            # A joint at its limit stops: no velocity further into the limit.
            outward = ((clipped != q_new) & (qd * (q_new - clipped) > 0))
            qd = torch.where(outward, torch.zeros_like(qd), qd)
            q = clipped
        return q, qd

    @torch.no_grad()
    def next_configuration(self, q_t: torch.Tensor, q_prev: torch.Tensor, u_t: torch.Tensor,
                           dt: float) -> torch.Tensor:
        """q_phys_{t+1} from the joint-limited q_t, the backward-difference velocity
        (q_t - q_prev) / dt and u_t; same dtype as q_t."""
        q_lim = torch.clamp(q_t.detach().to(torch.float64), self.lower, self.upper)
        qd = (q_t.detach().to(torch.float64) - q_prev.detach().to(torch.float64)) / dt
        return self.integrate(q_lim, qd, u_t, dt)[0].to(q_t.dtype)
