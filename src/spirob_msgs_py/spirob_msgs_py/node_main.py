"""The entry-point form every SpiRob node shares (ros2/demos, Jazzy).

A node whose constructor rejects its parameters (a bad value, a missing file, a checkpoint
that does not load) prints one clear line and exits with code 2 instead of a traceback; a
running node spins until SIGINT or an external shutdown and then cleans up.
"""
from __future__ import annotations

import sys
from typing import Callable, TypeVar

NodeT = TypeVar("NodeT")

#: What a constructor raises for bad configuration (ParameterException is added at run time).
CONFIG_ERRORS: tuple[type[BaseException], ...] = (ValueError, TypeError, KeyError, OSError)


def build_node(name: str, factory: Callable[[], NodeT]) -> NodeT | None:
    """Build a node (rclpy already initialised); on bad configuration print one line, shut
    rclpy down and return None, so the caller exits with code 2."""
    import rclpy
    from rclpy.exceptions import ParameterException

    try:
        return factory()
    except (*CONFIG_ERRORS, ParameterException) as err:
        message = err.args[0] if isinstance(err, KeyError) and err.args else err
        print(f"{name}: {message}", file=sys.stderr)
        rclpy.try_shutdown()
        return None


def spin_node(name: str, factory: Callable[[], NodeT], args=None,
              cleanup: Callable[[NodeT], None] | None = None) -> int:
    """Init rclpy, build the node with ``factory``, spin it; 0 on a clean stop, 2 on bad config."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=args)
    node = build_node(name, factory)
    if node is None:
        return 2
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if cleanup is not None:
            cleanup(node)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
