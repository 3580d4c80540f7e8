"""Nominal structural-dynamics reference q_phys_{t+1} (eqs. 7-8), batched torch, no autograd.

    M_p(q) qdd + C_p(q, qd) qd + K_eff(q) (q - q_ref) + D qd = tau_ten(q, u) = -J_l(q)^T T(u)

      + D_f(q, qd) qd   (friction, see below)

Planar serial chain: link i has mass m_i and inertia I_i about its centre, which lies
``link_center_offsets_m[i]`` along the link from joint i. K_eff is the diagonal joint stiffness
plus the elastic layer's coupling between neighbours (a spring on q_i - q_{i+1}) plus a
stiffening that grows linearly inside ``limit_margin_rad`` of a joint limit. The tip joints are
heavily overdamped (d/I ~ 1e5 1/s), so each substep is linearly implicit in damping and
stiffness, (M + h D + h^2 K) dv = h f, which is stable at any substep length.

Friction (a departure from eq. 7, which has none): the links slide on a table (Coulomb
friction mu m_i g at each link centre against its velocity), the cables rub in their holes
(tendon frictionloss against each tendon's length rate) and the hinges have Coulomb friction.
Without these terms the reference cannot hold a curled robot still at the command that curled
it, and the fit bent the stiffness and gains to 1-5 % of nominal to imitate a slow robot.
Each Coulomb force f is regularised as f v / sqrt(|v|^2 + v0^2), i.e. a velocity-dependent
damping D_f(q, qd) = sum c J^T J with c = f / sqrt(|v|^2 + v0^2) taken at the substep's start
velocity, so it enters the linearly implicit solve like the joint damping (near-stiction at
|v| << v0, stable for the stiff c = f / v0).
Only an input to the learned model (a condition): it runs under ``torch.no_grad``.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields

import numpy as np
import torch

from spirob_description import NominalMechanics, RobotDescription, TendonRouting

from . import fast


@dataclass
class PhysicsParams:
    """Multipliers on the nominal mechanics, fitted on training transitions (1 = nominal).

    Args:
        stiffness_scale: on the diagonal joint stiffness k_i (and the limit stiffening).
        coupling_scale: on the neighbour-coupling stiffness.
        damping_scale: on the joint damping d_i.
        actuation_gain: effective tension per commanded tension, per tendon (T = g * u).
        surface_friction_scale: on the link-table Coulomb friction (mu m_i g).
        internal_friction_scale: on the tendon and hinge Coulomb friction.
    """

    stiffness_scale: float = 1.0
    coupling_scale: float = 1.0
    damping_scale: float = 1.0
    actuation_gain: list[float] = field(default_factory=lambda: [1.0, 1.0])
    surface_friction_scale: float = 1.0
    internal_friction_scale: float = 1.0

    def __post_init__(self) -> None:
        self.actuation_gain = [float(g) for g in self.actuation_gain]
        if len(self.actuation_gain) != 2:
            raise ValueError(f"actuation_gain needs 2 values (one per tendon), got {self.actuation_gain}")
        for f in fields(self):
            values = np.atleast_1d(getattr(self, f.name))
            if not np.all(np.isfinite(values)) or np.any(values < 0):
                raise ValueError(f"physics.{f.name} must be finite and >= 0, got {getattr(self, f.name)}")

    def as_vector(self) -> np.ndarray:
        return np.array([self.stiffness_scale, self.coupling_scale, self.damping_scale, *self.actuation_gain,
                         self.surface_friction_scale, self.internal_friction_scale])

    @classmethod
    def from_vector(cls, v) -> "PhysicsParams":
        v = [float(x) for x in v]
        if len(v) != 7:
            raise ValueError(f"physics params vector needs 7 values, got {len(v)}")
        return cls(v[0], v[1], v[2], [v[3], v[4]], v[5], v[6])

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "PhysicsParams":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"physics params: unknown keys {unknown}; known {sorted(known)}")
        # Checkpoints written before the friction terms existed were fitted without them.
        data = {"surface_friction_scale": 0.0, "internal_friction_scale": 0.0, **data}
        return cls(**data)


def physics_identity(mechanics: NominalMechanics) -> dict:
    """What a trained model's physics condition depends on beyond its config (which only names
    the mechanics file): the nominal mechanics values and the reference's fitted terms."""
    return {"mechanics": mechanics.to_dict(), "terms": [f.name for f in fields(PhysicsParams)]}


class PhysicsReference:
    """The nominal model of one robot; all methods take batches [..., n] (any leading shape)."""

    GRAVITY = 9.81

    def __init__(self, robot: RobotDescription, mechanics: NominalMechanics | None = None,
                 params: PhysicsParams | None = None, substeps: int = 4, armature_kgm2: float = 0.0,
                 friction_velocity_m_s: float = 1e-3) -> None:
        if not (np.isfinite(friction_velocity_m_s) and friction_velocity_m_s > 0):
            raise ValueError(f"friction_velocity_m_s must be finite and > 0, got {friction_velocity_m_s}")
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        if not (np.isfinite(armature_kgm2) and armature_kgm2 >= 0):
            raise ValueError(f"armature_kgm2 must be finite and >= 0, got {armature_kgm2}")
        self.armature = float(armature_kgm2)
        self.fast = True  # the compiled kernel where available (integrate's reference=True: torch)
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
        # Coulomb friction: force at each link centre, along each tendon, about each hinge;
        # regularisation speeds v0 (hinges: v0 over the base link's length).
        self.surface_force = self.mass * float(mech.surface_friction) * self.GRAVITY
        self.tendon_force = torch.full((2,), float(mech.tendon_frictionloss_n), dtype=dt64)
        self.joint_friction = t(mech.joint_frictionloss(robot))
        self.v0 = float(friction_velocity_m_s)
        self.w0 = self.v0 / float(robot.link_lengths_m[0])
        self.margin = float(mech.limit_margin_rad)
        self.limit_gain = float(mech.limit_stiffness_gain)
        idx = torch.arange(self.n)
        self._below = (idx[None, :] <= idx[:, None]).to(dt64)  # [i, k]: joint k moves link i
        # x @ _suffix sums x_i over i >= m (the links joint m carries).
        self._suffix = self._below.clone()
        self._upper = idx[:, None] <= idx[None, :]  # [k, l]: k <= l
        # Rotational part of M (sum_{i >= max(k, l)} I_i) plus any rotor-like inertia on each
        # hinge (armature).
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

    def _inertial_terms(self, q: torch.Tensor, qd: torch.Tensor, points=None):
        """M_p(q) [..., n, n] and C_p(q, qd) qd [..., n] from suffix sums over the chain.

        With centres c_i, joints r_k and J_v[i, k] = perp(c_i - r_k) for k <= i:
        M_kl = sum_{i >= max(k, l)} m_i (c_i - r_k).(c_i - r_l) + rotational part
             = S2[l] - S1[l].r_k - S1[l].r_l + S0[l] r_k.r_l   for k <= l,
        S0, S1, S2 the suffix sums of m_i, m_i c_i, m_i |c_i|^2. The bias sum_i m_i J_vi^T a_i
        (a_i the centre acceleration at qdd = 0) is sum_{i >= k} m_i c_i x a_i - r_k x sum_{i >= k} m_i a_i.
        Elementwise [..., n, n] work instead of batched [n, 2n] @ [2n, n] products.
        ``points``: ``_points(q)`` where the caller has it already.
        """
        direction, joints, centres = self._points(q) if points is None else points
        w2 = torch.cumsum(qd, -1) ** 2
        seg_acc = -(self.length * w2)[..., None] * direction
        acc = torch.cumsum(seg_acc, -2) - seg_acc - (self.centre * w2)[..., None] * direction
        mc = self.mass[:, None] * centres
        ma = self.mass[:, None] * acc
        features = torch.stack([mc[..., 0] * acc[..., 1] - mc[..., 1] * acc[..., 0], ma[..., 0], ma[..., 1]], -2)
        t1, t2x, t2y = (features @ self._suffix).unbind(-2)  # each [..., n], index m
        rx, ry = joints[..., 0], joints[..., 1]
        mass_matrix = self._centre_gram(self.mass, joints, centres) + self._m_rot
        bias = t1 - (rx * t2y - ry * t2x)
        return mass_matrix, bias

    def _centre_gram(self, weight: torch.Tensor, joints: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
        """G_kl = sum_{i >= max(k, l)} w_i (c_i - r_k).(c_i - r_l), [..., n, n], for weights w
        [n] or [..., n]: sum_i w_i J_vi^T J_vi, the mass matrix's translational part for w = m
        and the surface-friction damping for w = c. With S0, S1, S2 the suffix sums of w_i,
        w_i c_i, w_i |c_i|^2, for k <= l: G_kl = S2[l] - S1[l].r_l + r_k.(S0[l] r_l - S1[l])."""
        wc = weight[..., None] * centres
        features = torch.stack([wc[..., 0], wc[..., 1], (wc * centres).sum(-1), weight.expand_as(wc[..., 0])], -2)
        s1x, s1y, s2, s0 = (features @ self._suffix).unbind(-2)
        rx, ry = joints[..., 0], joints[..., 1]
        gx, gy = s0 * rx - s1x, s0 * ry - s1y
        upper = ((s2 - s1x * rx - s1y * ry)[..., None, :] + rx[..., :, None] * gx[..., None, :]
                 + ry[..., :, None] * gy[..., None, :])
        return torch.where(self._upper, upper, upper.transpose(-1, -2))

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

    def tendon_parts(self, q: torch.Tensor, u: torch.Tensor, jac: torch.Tensor | None = None) -> torch.Tensor:
        """Per-tendon torques -J_l^T T at unit gain, [..., 2, n]; tensions are pull-only.
        ``jac``: the tendon Jacobian at q where the caller has it already."""
        jac = self.routing.jacobian(q) if jac is None else jac  # [..., 2, n]
        return -jac * torch.clamp(u, min=0.0)[..., :, None]

    def surface_friction_damping(self, q: torch.Tensor, qd: torch.Tensor, scale: float = 1.0,
                                 points=None) -> torch.Tensor:
        """The link-table part of D_f [..., n, n], ``scale`` x nominal. Link centre i moves with
        v_i = sum_{k <= i} perp(c_i - r_k) qd_k, and perp keeps dot products, so
        sum_i c_i J_i^T J_i = sum_i c_i (c_i - r_k).(c_i - r_l) (``_centre_gram``)."""
        _, joints, centres = self._points(q) if points is None else points
        # perp(v_i) = c_i sum_{k <= i} qd_k - sum_{k <= i} r_k qd_k; |v_i| = |perp(v_i)|
        v = centres * torch.cumsum(qd, -1)[..., None] - torch.cumsum(joints * qd[..., None], -2)
        c = scale * self.surface_force / torch.sqrt((v * v).sum(-1) + self.v0**2)
        return self._centre_gram(c, joints, centres)

    def internal_friction_damping(self, q: torch.Tensor, qd: torch.Tensor, scale: float = 1.0,
                                  jac: torch.Tensor | None = None) -> torch.Tensor:
        """The cable-hole and hinge part of D_f [..., n, n], ``scale`` x nominal."""
        jac = self.routing.jacobian(q) if jac is None else jac  # [..., 2, n]
        rate = (jac * qd[..., None, :]).sum(-1)
        c = scale * self.tendon_force / torch.sqrt(rate * rate + self.v0**2)
        cj = scale * self.joint_friction / torch.sqrt(qd * qd + self.w0**2)
        return torch.einsum("...ak,...al,...a->...kl", jac, jac, c) + torch.diag_embed(cj)

    def friction_damping(self, q: torch.Tensor, qd: torch.Tensor, points=None,
                         jac: torch.Tensor | None = None) -> torch.Tensor:
        """D_f(q, qd) [..., n, n] at the current params: friction torque = -D_f qd (see the
        module docstring); a part whose scale is 0 is not computed."""
        p = self.params
        out = torch.zeros(q.shape + (self.n,), dtype=q.dtype)
        if p.surface_friction_scale > 0:
            out = out + self.surface_friction_damping(q, qd, p.surface_friction_scale, points)
        if p.internal_friction_scale > 0:
            out = out + self.internal_friction_damping(q, qd, p.internal_friction_scale, jac)
        return out

    def friction_torque(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """Regularised Coulomb friction torques at the current params, [..., n]."""
        return -(self.friction_damping(q, qd) @ qd[..., None])[..., 0]

    def _linear_terms(self, h: float):
        """Constants of a substep of length h at the current params, computed once per call:
        h D + h^2 K (damping, diagonal and coupling stiffness; the limit stiffening is added
        where a joint is near a limit), the elastic matrix K (torque -K (q - q_ref) away from
        the limits), the limit stiffening per joint, the damping and the actuation gain."""
        p, dt64 = self.params, torch.float64
        kc = p.coupling_scale * self.kc_nom
        zero = kc.new_zeros(1)
        k_diag = p.stiffness_scale * self.k_nom
        elastic = (torch.diag(k_diag + torch.cat([kc, zero]) + torch.cat([zero, kc]))
                   - torch.diag(kc, 1) - torch.diag(kc, -1))
        damping = p.damping_scale * self.d_nom
        constant = h * torch.diag(damping) + h * h * elastic
        gain = torch.as_tensor(p.actuation_gain, dtype=dt64)
        return constant, elastic, self.limit_gain * k_diag, damping, gain

    def _applied(self, q, qd, u, terms, jac: torch.Tensor | None = None) -> torch.Tensor:
        _, elastic, limit_k, damping, gain = terms
        over = torch.relu(q - (self.upper - self.margin)) - torch.relu((self.lower + self.margin) - q)
        tendon = (self.tendon_parts(q, u, jac) * gain.to(q.dtype)[:, None]).sum(-2)
        return -(q - self.q_ref) @ elastic.to(q.dtype) - limit_k * over - damping * qd + tendon

    # --- integration -----------------------------------------------------------------
    def _kernel_constants(self) -> np.ndarray:
        """The compiled kernel's constants at the current params (chain_kernel.c's layout),
        rebuilt only when the params change (the fit swaps them)."""
        key = tuple(self.params.as_vector())
        if getattr(self, "_consts_key", None) != key:
            p, n = self.params, self.n
            kc = np.zeros(n)
            kc[:-1] = p.coupling_scale * self.kc_nom.numpy()
            k_diag = p.stiffness_scale * self.k_nom.numpy()
            vectors = [self.mass.numpy(), self.inertia.numpy(), self.length.numpy(), self.centre.numpy(), k_diag, kc,
                       p.damping_scale * self.d_nom.numpy(), self.limit_gain * k_diag,
                       p.surface_friction_scale * self.surface_force.numpy(),
                       p.internal_friction_scale * self.joint_friction.numpy(), self.q_ref.numpy(),
                       self.lower.numpy(), self.upper.numpy(), np.asarray(self.routing.setback, float),
                       np.asarray(self.routing.offset[0], float), np.asarray(self.routing.offset[1], float)]
            scalars = [*p.actuation_gain, *(p.internal_friction_scale * self.tendon_force.numpy()), self.v0, self.w0,
                       self.margin, self.armature]
            self._consts = np.ascontiguousarray(np.concatenate([np.asarray(v, float).reshape(n) for v in vectors]
                                                               + [np.asarray(scalars, float)]))
            self._consts_key = key
        return self._consts

    @torch.no_grad()
    def integrate(self, q: torch.Tensor, qd: torch.Tensor, u: torch.Tensor, dt: float, reference: bool = False):
        """Advance (q, qd) by dt under constant command u [..., 2]; returns (q, qd) float64.

        By default the compiled O(n) kernel (physics/fast.py) runs every substep of every state
        in one call; ``reference=True`` (or ``self.fast = False``, or no C compiler) takes the
        torch path below, which forms the substep matrix M + h D + h^2 K_eff (symmetric positive
        definite) and solves it by Cholesky, with LU as the fallback should a factorisation fail.
        The two agree to ~1e-12 rad (test_predictor_physics.py)."""
        q, qd, u = (x.detach().to(torch.float64) for x in (q, qd, u))
        h = dt / self.substeps
        if not reference and self.fast and fast.chain_kernel() is not None:
            shape = q.shape
            u = torch.broadcast_to(u, shape[:-1] + (2,))
            qn = np.array(q.reshape(-1, self.n).numpy(), dtype=np.float64, order="C")
            qdn = np.array(qd.expand(shape).reshape(-1, self.n).numpy(), dtype=np.float64, order="C")
            un = np.ascontiguousarray(u.reshape(-1, 2).numpy(), dtype=np.float64)
            fast.integrate(self._kernel_constants(), self.substeps, h, qn, qdn, un)
            return torch.from_numpy(qn).reshape(shape), torch.from_numpy(qdn).reshape(shape)
        terms = self._linear_terms(h)
        constant, limit_h2 = terms[0], h * h * terms[2]
        upper_near, lower_near = self.upper - self.margin, self.lower + self.margin
        for _ in range(self.substeps):
            # The chain's points and the tendon Jacobian, once per substep for every term.
            points, jac = self._points(q), self.routing.jacobian(q)
            mass_matrix, bias = self._inertial_terms(q, qd, points)
            friction = self.friction_damping(q, qd, points, jac)
            a = mass_matrix + constant + h * friction
            near = ((q > upper_near) | (q < lower_near)).to(q.dtype)
            a.diagonal(dim1=-2, dim2=-1).add_(limit_h2 * near)
            rhs = (h * (self._applied(q, qd, u, terms, jac) - bias) - h * (friction @ qd[..., None])[..., 0])[..., None]
            chol, info = torch.linalg.cholesky_ex(a)
            if bool(info.any()):
                dv = torch.linalg.solve(a, rhs)[..., 0]
            else:
                dv = torch.cholesky_solve(rhs, chol)[..., 0]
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
        (q_t - q_prev) / dt and u_t; same dtype as q_t. float32 rows take the kernel in one call
        (the predictor's per-transition path); anything else goes through ``integrate``."""
        if (self.fast and q_t.dtype == torch.float32 and q_prev.dtype == torch.float32 and q_t.shape == q_prev.shape
                and q_t.shape[-1] == self.n and fast.chain_kernel() is not None):
            shape = q_t.shape
            rows = q_t.detach().reshape(-1, self.n).contiguous()
            prev = q_prev.detach().reshape(-1, self.n).contiguous()
            u = torch.broadcast_to(u_t.detach().to(torch.float32), shape[:-1] + (2,)).reshape(-1, 2).contiguous()
            out = torch.empty_like(rows)
            fast.next_configuration(self._kernel_constants(), self.substeps, dt, rows, prev, u, out)
            return out.reshape(shape)
        q_lim = torch.clamp(q_t.detach().to(torch.float64), self.lower, self.upper)
        qd = (q_t.detach().to(torch.float64) - q_prev.detach().to(torch.float64)) / dt
        return self.integrate(q_lim, qd, u_t, dt)[0].to(q_t.dtype)
