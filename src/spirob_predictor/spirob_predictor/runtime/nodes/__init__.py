"""ROS 2 nodes of spirob_predictor (thin shells; the work is in the core modules).

Parameters and diagnostics are built by the shared spirob_msgs_py.node_support;
`diagnostic_array` is re-exported here for the code that imported it from this package.
"""
from __future__ import annotations

from spirob_msgs_py.node_support import diagnostic_array

__all__ = ["diagnostic_array"]
