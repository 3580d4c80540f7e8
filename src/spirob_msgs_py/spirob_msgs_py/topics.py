"""Topic names and message type names of the SpiRob wire (relative names: the namespace comes from outside).

Nodes use relative names and never pick their namespace: a plain `ros2 run` puts them in `/`,
the launch files in their `namespace` argument (default `spirob`), `--ros-args -r __ns:=/x`
anywhere. Bags store the absolute names the recorder saw (`/spirob/joint_states` from the
launch files, `/joint_states` from nodes started in `/`); readers find a topic by its
relative name with `find_bag_topic`, so bags of either kind read alike.
"""
from __future__ import annotations

from typing import Iterable

#: The launch files' default namespace (and that of the recorded sample bags); no node uses it.
NAMESPACE = "/spirob"

# Relative topic names.
JOINT_STATES = "joint_states"
TENDON_COMMAND = "tendon_command"
TENDON_COMMAND_PLAN = "tendon_command_plan"
TENDON_COMMAND_APPLIED = "tendon_command_applied"
TENDON_STATE = "tendon_state"
MARKERS = "markers"
# The simulator's ground truth: its own names, never shared with the J60 driver's tendon_state
# or camera_node's markers (and joint_states, remapped here when a camera runs beside the sim).
SIM_JOINT_STATES = "sim/joint_states"
SIM_TENDON_STATE = "sim/tendon_state"
SIM_MARKERS = "sim/markers"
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
    SIM_JOINT_STATES: JOINT_STATE_TYPE,
    SIM_TENDON_STATE: JOINT_STATE_TYPE,
    SIM_MARKERS: POINT_CLOUD2_TYPE,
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


def relative(name: str, ns: str = NAMESPACE) -> str:
    """The name inside namespace `ns` (`/spirob/joint_states` -> `joint_states`); other names
    lose only their leading '/'."""
    prefix = absolute("x", ns)[:-1]
    return name[len(prefix):] if name.startswith(prefix) else name.lstrip("/")


def find_bag_topic(available: Iterable[str], name: str) -> str | None:
    """The bag topic meaning `name`: the exact name if recorded, else the topic whose name ends
    in `name`'s relative part in the shallowest namespace (`/joint_states` before
    `/sim/joint_states`); None if none; ValueError if two are equally close."""
    available = list(available)
    if name in available:
        return name
    rel = relative(name)
    candidates = [t for t in available if t == f"/{rel}" or t.endswith(f"/{rel}")]
    if not candidates:
        return None
    depth = min(t.count("/") for t in candidates)
    best = sorted(t for t in candidates if t.count("/") == depth)
    if len(best) > 1:
        raise ValueError(f"topic {name!r} is ambiguous in this bag: {best}; name one of them")
    return best[0]
