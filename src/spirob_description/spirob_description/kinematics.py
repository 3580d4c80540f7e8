"""Forward kinematics P = FK(q): the 23 link centres in the base frame (eq. 1).

One implementation serves numpy (float64) and torch (any dtype/device, autograd), because
both accept the same positional-axis cumsum/stack/cos/sin calls. q has any leading batch
shape [..., n]; the result is [..., n, 2].
"""
from __future__ import annotations

import numpy as np

from .robot import RobotDescription, default_robot


def _namespace(q):
    if isinstance(q, np.ndarray):
        return np
    import torch

    if isinstance(q, torch.Tensor):
        return torch
    raise TypeError(f"q must be a numpy array or torch tensor, got {type(q).__name__}")


def _as_like(values: np.ndarray, q, xp):
    return values if xp is np else xp.as_tensor(values, dtype=q.dtype, device=q.device)


def _chain(q, robot: RobotDescription, along_link: np.ndarray):
    """Points at distance ``along_link[i]`` from joint i on each link i, and the link directions."""
    xp = _namespace(q)
    if q.shape[-1] != robot.n_joints:
        raise ValueError(f"q has {q.shape[-1]} joints, the robot has {robot.n_joints}")
    lengths = _as_like(robot.link_lengths_m, q, xp)
    back = _as_like(robot.link_lengths_m - along_link, q, xp)
    phi = xp.cumsum(q, -1)
    direction = xp.stack([xp.cos(phi), xp.sin(phi)], -1)
    link_ends = xp.cumsum(lengths[..., :, None] * direction, -2)
    return link_ends - back[..., :, None] * direction, direction


def forward_kinematics(q, robot: RobotDescription | None = None):
    """Link-centre positions [..., n, 2] (m) for joint angles q [..., n] (rad)."""
    robot = robot or default_robot()
    return _chain(q, robot, robot.link_center_offsets_m)[0]


def joint_positions(q, robot: RobotDescription | None = None):
    """Positions of joints 1..n and the tip [..., n + 1, 2]: joint i is the start of link i."""
    robot = robot or default_robot()
    xp = _namespace(q)
    starts, direction = _chain(q, robot, np.zeros(robot.n_joints))
    tip = starts[..., -1, :] + _as_like(robot.link_lengths_m[-1:], q, xp) * direction[..., -1, :]
    return xp.concatenate([starts, tip[..., None, :]], -2) if xp is np else xp.cat([starts, tip[..., None, :]], -2)


def marker_positions(q, robot: RobotDescription | None = None):
    """Positions of the markers [..., n_markers, 2], in the order of ``robot.marker_links``."""
    robot = robot or default_robot()
    along = robot.link_center_offsets_m.copy()
    idx = np.asarray(robot.marker_links) - 1
    along[idx] = robot.marker_offsets_m
    return _chain(q, robot, along)[0][..., idx, :]
