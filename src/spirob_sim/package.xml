<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>spirob_sim</name>
  <version>0.1.0</version>
  <description>MuJoCo simulator of SpiRob: MJCF from the description, scenarios, bag datasets, sim node, rendered camera.</description>
  <maintainer email="dev@spirob-predict.example">SpiRob Predict</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>spirob_description</exec_depend>
  <exec_depend>spirob_msgs_py</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <!-- Runtime dependencies without a rosdep system key: mujoco (the simulator, pip mujoco==4.0.0;
       offscreen rendering with MUJOCO_GL=egl) and rosbags (pip rosbags==0.11.9). Install them with
       `pip install -r requirements.txt -c constraints.txt` (versions pinned there). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
