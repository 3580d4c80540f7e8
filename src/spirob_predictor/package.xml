<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>spirob_predictor</name>
  <version>0.1.0</version>
  <description>History-conditioned, physics-informed flow-matching predictor of SpiRob motion, its baselines, training, evaluation and nodes.</description>
  <maintainer email="dev@spirob-predict.example">SpiRob Predict</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>spirob_description</exec_depend>
  <exec_depend>spirob_msgs_py</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- python3-torch is the rosdep key of Ubuntu's torch; the project pins torch==2.13.0 (CPU build)
       in requirements.txt, which a lab machine installs with pip. rosbags (pip rosbags==0.11.9) and
       mujoco (the demo's simulator, through spirob_sim; pip mujoco==4.0.0) have no rosdep system
       keys: install them with `pip install -r requirements.txt -c constraints.txt`. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
