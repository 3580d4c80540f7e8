"""ROS 2 nodes of spirob_predictor (thin shells; the work is in the core modules).

`diagnostic_array` is the one place these nodes build their `diagnostics` message.
"""
from __future__ import annotations

from typing import Any, Mapping


def diagnostic_array(node: Any, name: str, level: bytes, message: str, values: Mapping[str, Any]) -> Any:
    """DiagnosticArray with one status `<node name>: <name>` stamped with the node's clock.

    `level` is a DiagnosticStatus constant (OK, WARN, ERROR, STALE: bytes in rclpy)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from std_msgs.msg import Header

    status = DiagnosticStatus(level=level,
                              name=f"{node.get_name()}: {name}", message=message, hardware_id="spirob",
                              values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()])
    return DiagnosticArray(header=Header(stamp=node.get_clock().now().to_msg()), status=[status])
