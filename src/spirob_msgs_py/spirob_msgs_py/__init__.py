"""Topic names, QoS profiles and numpy codecs for SpiRob's standard ROS 2 messages and bags.

Importing the package imports neither rclpy nor ROS: message classes load on first use.
"""
from .bags import (BagArrays, BagError, BagWriter, bag_writer, message_definition, read_bag_arrays,
                   write_execution_bag)
from .codecs import (RCLPY, ROSBAGS, CodecError, CommandPlan, Ensemble, JointSample, Markers,
                     decode_command_plan, decode_ensemble, decode_joint_state, decode_markers,
                     decode_tendon_command, encode_command_plan, encode_ensemble, encode_joint_state,
                     encode_markers, encode_tendon_command, seconds_to_nanoseconds, seconds_to_stamp,
                     stamp_to_nanoseconds, stamp_to_seconds)
from .qos import command_qos, ensemble_qos, latched_qos, sensor_qos
from . import topics

__all__ = [
    "BagArrays", "BagError", "BagWriter", "bag_writer", "message_definition", "read_bag_arrays",
    "write_execution_bag", "RCLPY", "ROSBAGS", "CodecError", "CommandPlan", "Ensemble", "JointSample",
    "Markers", "decode_command_plan", "decode_ensemble", "decode_joint_state", "decode_markers",
    "decode_tendon_command", "encode_command_plan", "encode_ensemble", "encode_joint_state",
    "encode_markers", "encode_tendon_command", "seconds_to_nanoseconds", "seconds_to_stamp",
    "stamp_to_nanoseconds", "stamp_to_seconds", "command_qos", "ensemble_qos", "latched_qos",
    "sensor_qos", "topics",
]
