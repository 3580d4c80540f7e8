"""QoS profiles of the SpiRob topics, so every publisher and subscriber agree.

rclpy is imported inside the functions: importing this module costs nothing and needs no ROS.
All profiles are RELIABLE: a reliable publisher matches both reliable and best-effort
subscribers, and on loopback reliability costs little (ros2-python-stack.md) while the
predictor needs gap-free histories and large PointCloud2 messages get lost best-effort.
"""
from __future__ import annotations

from typing import Any


def _profile(depth: int, transient_local: bool = False) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if depth < 1:
        raise ValueError(f"QoS depth must be >= 1, got {depth}")
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE,
    )


def sensor_qos(depth: int = 100) -> Any:
    """Joint states, tendon state, markers, images: deep enough to absorb a 1 kHz burst."""
    return _profile(depth)


def command_qos(depth: int = 10) -> Any:
    """Tendon commands and plans: every command counts, only recent ones matter."""
    return _profile(depth)


def ensemble_qos(depth: int = 2) -> Any:
    """Prediction ensembles: large (MB) messages, reliable, only the newest is useful."""
    return _profile(depth)


def latched_qos(depth: int = 1) -> Any:
    """Late joiners get the last message (descriptions, plans, static visualisation)."""
    return _profile(depth, transient_local=True)
