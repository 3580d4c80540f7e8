"""Marker identities: which detection is which of the robot's markers.

While tracking, the markers predicted from the last reconstruction are matched to the
detections by a minimum-cost assignment (Hungarian, scipy) with a gating distance, so two
close tip markers cannot both take one blob and a spurious blob only wins a marker it is
near. Without a trustworthy previous pose (first frame, tracking lost) the chain is acquired
from the base outward: marker 1 sits at a fixed distance from joint 1, and each next marker
is the detection at the expected spacing along the body that turns the least.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linear_sum_assignment

from spirob_description import RobotDescription

NONE = -1
_UNREACHABLE = 1e9


def assign_markers(predicted: np.ndarray, detected: np.ndarray, gate: float) -> tuple[np.ndarray, np.ndarray]:
    """Detection index per predicted marker ([M], NONE if none within ``gate``) and distances.

    predicted [M, 2], detected [K, 2], same units as gate. Each detection serves one marker.
    """
    m = predicted.shape[0]
    index = np.full(m, NONE, dtype=np.intp)
    distance = np.full(m, np.nan)
    if detected.shape[0] == 0 or m == 0:
        return index, distance
    cost = np.linalg.norm(predicted[:, None, :] - detected[None, :, :], axis=-1)
    gated = np.where(cost <= gate, cost, _UNREACHABLE)
    rows, cols = linear_sum_assignment(gated)
    ok = gated[rows, cols] < _UNREACHABLE
    index[rows[ok]] = cols[ok]
    distance[rows[ok]] = cost[rows[ok], cols[ok]]
    return index, distance


def marker_arc_positions(robot: RobotDescription) -> np.ndarray:
    """Distance of each marker along the straight body from joint 1 (m), [M]."""
    link_starts = np.concatenate([[0.0], np.cumsum(robot.link_lengths_m)[:-1]])
    return link_starts[np.asarray(robot.marker_links) - 1] + robot.marker_offsets_m


def acquire_chain(detected_xy: np.ndarray, robot: RobotDescription, tolerance_m: float,
                  max_skip: int = 1) -> np.ndarray:
    """Detection index per marker ([M], NONE where not found) by walking out from the base.

    detected_xy [K, 2] in the base frame (m). A bent body shortens the chord between markers
    (never below about 60 % of their spacing within the joint limits) and turns it by at most
    the limits of the joints in between; among the detections that fit, the least turning
    one wins. Up to ``max_skip`` consecutive markers may be missing (occluded).
    """
    arc = marker_arc_positions(robot)
    links = np.asarray(robot.marker_links)
    limit = float(np.max(np.abs(robot.joint_limits_rad)))
    m = arc.size
    index = np.full(m, NONE, dtype=np.intp)
    free = np.ones(detected_xy.shape[0], dtype=bool)
    anchor, anchor_arc, anchor_link, heading = np.zeros(2), 0.0, 1, 0.0
    k = 0
    while k < m:
        found = False
        for skip in range(max_skip + 1):
            target = k + skip
            if target >= m:
                break
            spacing = arc[target] - anchor_arc
            delta = detected_xy - anchor
            dist = np.linalg.norm(delta, axis=-1)
            turn = np.abs(_wrap(np.arctan2(delta[:, 1], delta[:, 0]) - heading))
            joints_between = links[target] - anchor_link + 1
            max_turn = min(joints_between * limit, math.pi * 0.9)
            fits = free & (dist >= 0.6 * spacing - tolerance_m) & (dist <= spacing + tolerance_m) & (turn <= max_turn)
            if not fits.any():
                continue
            cost = np.where(fits, turn / max_turn + np.abs(dist - spacing) / spacing, np.inf)
            best = int(np.argmin(cost))
            index[target] = best
            free[best] = False
            heading = float(np.arctan2(delta[best, 1], delta[best, 0]))
            anchor, anchor_arc, anchor_link = detected_xy[best], arc[target], links[target]
            k = target + 1
            found = True
            break
        if not found:
            break
    return index


def angles_from_chain(xy: np.ndarray, valid: np.ndarray, robot: RobotDescription) -> np.ndarray:
    """A first guess of q from marker positions, link by link from the base (within limits).

    A link with a valid marker points at it from its joint; a link without one continues
    the previous bend. Good enough to start Levenberg-Marquardt near the right basin.
    """
    n = robot.n_joints
    marker_of_link = {link: i for i, link in enumerate(robot.marker_links) if valid[i]}
    joint = np.zeros(2)
    phi = np.zeros(n)
    for i in range(n):
        prev = phi[i - 1] if i > 0 else 0.0
        bend = phi[i - 1] - phi[i - 2] if i > 1 else 0.0
        m = marker_of_link.get(i + 1)
        if m is not None:
            d = xy[m] - joint
            heading = prev + _wrap(math.atan2(d[1], d[0]) - prev)
        else:
            heading = prev + bend
        q_i = np.clip(heading - prev, robot.lower[i], robot.upper[i])
        phi[i] = prev + q_i
        joint = joint + robot.link_lengths_m[i] * np.array([math.cos(phi[i]), math.sin(phi[i])])
    return np.diff(phi, prepend=0.0)


def _wrap(angle):
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi
