"""Topic names and message type names of the SpiRob wire (ARCHITECTURE.md, "Topics").

Nodes use the relative names inside their namespace (default `/spirob`); bags store absolute
names, so recorded topics are `absolute(name)`.
"""
from __future__ import annotations

NAMESPACE = "/spirob"

# Relative topic names.
JOINT_STATES = "joint_states"
TENDON_COMMAND = "tendon_command"
TENDON_COMMAND_PLAN = "tendon_command_plan"
TENDON_COMMAND_APPLIED = "tendon_command_applied"
TENDON_STATE = "tendon_state"
MARKERS = "markers"
CAMERA_IMAGE = "camera/image_raw"
PREDICTION_ENSEMBLE = "prediction/ensemble"
PREDICTION_ENSEMBLE_CLOUD = "prediction/ensemble_cloud"  # optional RViz view, low rate
PREDICTION_MARKERS = "prediction/markers"
#: Absolute: diagnostic_aggregator and rqt_robot_monitor read /diagnostics whatever the namespace.
DIAGNOSTICS = "/diagnostics"

# Message type names as ROS 2 (and rosbags) spell them.
JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
JOINT_TRAJECTORY_TYPE = "trajectory_msgs/msg/JointTrajectory"
POINT_CLOUD2_TYPE = "sensor_msgs/msg/PointCloud2"
FLOAT32_MULTI_ARRAY_TYPE = "std_msgs/msg/Float32MultiArray"
IMAGE_TYPE = "sensor_msgs/msg/Image"
MARKER_ARRAY_TYPE = "visualization_msgs/msg/MarkerArray"
DIAGNOSTIC_ARRAY_TYPE = "diagnostic_msgs/msg/DiagnosticArray"

# Relative topic name -> message type name.
TOPIC_TYPES: dict[str, str] = {
    JOINT_STATES: JOINT_STATE_TYPE,
    TENDON_COMMAND: JOINT_STATE_TYPE,
    TENDON_COMMAND_PLAN: JOINT_TRAJECTORY_TYPE,
    TENDON_COMMAND_APPLIED: JOINT_STATE_TYPE,
    TENDON_STATE: JOINT_STATE_TYPE,
    MARKERS: POINT_CLOUD2_TYPE,
    CAMERA_IMAGE: IMAGE_TYPE,
    PREDICTION_ENSEMBLE: FLOAT32_MULTI_ARRAY_TYPE,
    PREDICTION_ENSEMBLE_CLOUD: POINT_CLOUD2_TYPE,
    PREDICTION_MARKERS: MARKER_ARRAY_TYPE,
    DIAGNOSTICS: DIAGNOSTIC_ARRAY_TYPE,
}


def absolute(name: str, ns: str = NAMESPACE) -> str:
    """Resolve a relative topic name in namespace `ns` (absolute names pass through)."""
    if not name or name.endswith("/"):
        raise ValueError(f"topic name must be non-empty and not end with '/', got {name!r}")
    if name.startswith("/"):
        return name
    ns = ns.strip("/")
    return f"/{ns}/{name}" if ns else f"/{name}"


# Topics of an execution bag (absolute, as recorded).
BAG_JOINT_STATES = absolute(JOINT_STATES)
BAG_TENDON_COMMAND = absolute(TENDON_COMMAND)
BAG_TENDON_COMMAND_APPLIED = absolute(TENDON_COMMAND_APPLIED)
