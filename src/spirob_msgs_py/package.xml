<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>spirob_msgs_py</name>
  <version>0.1.0</version>
  <description>Topic names, QoS profiles and numpy codecs for SpiRob's standard ROS 2 messages and bags.</description>
  <maintainer email="dev@spirob-predict.example">SpiRob Predict</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>spirob_description</exec_depend>

  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <!-- rosbags (bags.py; pip rosbags==0.11.9) has no rosdep system key: install it with
       `pip install -r requirements.txt -c constraints.txt` on a lab machine. -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
