"""The two-cable SpiRob as data and code: log-spiral geometry, kinematics, tendon routing,
markers, command profiles and nominal mechanics. ROS-free; numpy with torch twins."""
from .kinematics import forward_kinematics, joint_positions, marker_positions
from .mechanics import NominalMechanics
from .profiles import PROFILES, TensionProfile, get_profile
from .robot import TENDON_NAMES, RobotDescription, default_robot, joint_names
from .spiral import SpiralDesign
from .tendons import TendonRouting

__all__ = [
    "forward_kinematics", "joint_positions", "marker_positions", "NominalMechanics", "PROFILES",
    "TensionProfile", "get_profile", "TENDON_NAMES", "RobotDescription", "default_robot",
    "joint_names", "SpiralDesign", "TendonRouting",
]
