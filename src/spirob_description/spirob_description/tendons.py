"""Routing of the two cables through every unit: sites, lengths l(q) and the Jacobian J_l(q).

Each cable runs from the winch exit on the base unit through two holes per unit (one behind
each face, ``hole_setbacks_m`` from it, ``hole_offsets_m`` from the axis) to a knot on the tip
face. Tendon 1 lies on the +y side, tendon 2 on the -y side. Inside a rigid unit the cable
length is constant, so only the segment crossing joint i depends on q, and on q_i alone:
L_k(q) = L_k(0) + sum_i [l_{k,i}(q_i) - l_{k,i}(0)]. Pulling tendon 1 shortens it, which
drives q > 0 (curl toward +y): J_l[0, i] < 0 and tau = -J_l^T T > 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import _as_like, _namespace
from .robot import TENDON_NAMES, RobotDescription, default_robot

SIDES = np.array([1.0, -1.0])  # tendon 1 on +y, tendon 2 on -y


@dataclass
class TendonRouting:
    """Cable geometry of one robot. Lengths in metres; arrays over (tendon k, joint i)."""

    robot: RobotDescription

    def __init__(self, robot: RobotDescription | None = None) -> None:
        self.robot = robot or default_robot()
        r = self.robot
        self.names = TENDON_NAMES
        # Crossing segment at joint i: from (-d_i, y_ki) on the body before to (d_i, y_ki) on link i.
        self.setback = r.hole_setbacks_m[:-1]  # (n,)
        self.offset = SIDES[:, None] * r.hole_offsets_m[None, :-1]  # (2, n)
        self._sites = self._build_sites()
        self.fixed_length = np.array([self._fixed_length(k) for k in range(2)])

    def _build_sites(self) -> list[list[tuple[int, np.ndarray]]]:
        """Per tendon, the ordered sites as (body, local xy): body 0 is the base (frame origin at
        joint 1), body i the link i frame (origin at joint i, x along the link)."""
        r = self.robot
        out = []
        for k, side in enumerate(SIDES):
            h = side * r.hole_offsets_m
            sites = [(0, np.array([-r.base_length_m, side * r.hole_offsets_m[0]])),
                     (0, np.array([-r.hole_setbacks_m[0], h[0]]))]
            for i in range(r.n_joints):
                sites.append((i + 1, np.array([r.hole_setbacks_m[i], h[i]])))
                sites.append((i + 1, np.array([r.link_lengths_m[i] - r.hole_setbacks_m[i + 1], h[i + 1]])))
            out.append(sites)
        return out

    def sites(self, tendon: int) -> list[tuple[int, np.ndarray]]:
        return self._sites[tendon]

    def _fixed_length(self, k: int) -> float:
        sites = self._sites[k]
        total = np.linalg.norm(sites[1][1] - sites[0][1])
        for j in range(2, len(sites), 2):
            total += np.linalg.norm(sites[j + 1][1] - sites[j][1])
        return float(total)

    def _crossing(self, q):
        """Relative vector of each crossing segment, [..., 2, n, 2] (components x, y), plus its
        derivative with respect to q_i."""
        xp = _namespace(q)
        d = _as_like(self.setback, q, xp)
        y = _as_like(self.offset, q, xp)  # (2, n)
        c, s = xp.cos(q)[..., None, :], xp.sin(q)[..., None, :]
        x_rel = d * c - y * s + d
        y_rel = d * s + y * c - y
        dx = -d * s - y * c
        dy = d * c - y * s
        return x_rel, y_rel, dx, dy

    def lengths(self, q):
        """Tendon lengths [..., 2] (m)."""
        xp = _namespace(q)
        x_rel, y_rel, _, _ = self._crossing(q)
        seg = xp.sqrt(x_rel**2 + y_rel**2)
        return seg.sum(-1) + _as_like(self.fixed_length, q, xp)

    def jacobian(self, q):
        """Analytic dL/dq [..., 2, n]: entry (k, i) is minus tendon k's moment arm about joint i."""
        xp = _namespace(q)
        x_rel, y_rel, dx, dy = self._crossing(q)
        seg = xp.sqrt(x_rel**2 + y_rel**2)
        return (x_rel * dx + y_rel * dy) / seg

    def joint_torques(self, q, tensions):
        """tau = -J_l(q)^T T [..., n] for tensions [..., 2] (N), eq. (7)."""
        jac = self.jacobian(q)
        return -(jac * tensions[..., :, None]).sum(-2)
