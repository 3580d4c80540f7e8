<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>spirob_hardware</name>
  <version>0.1.0</version>
  <description>SpiRob hardware: DEEP Robotics J60 CAN driver and emulator, marker camera tracking and joint reconstruction, command player.</description>
  <maintainer email="dev@spirob-predict.example">SpiRob Predict</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>spirob_description</exec_depend>
  <exec_depend>spirob_msgs_py</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-can</exec_depend>

  <exec_depend>std_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>spirob_sim</exec_depend>  <!-- hardware_bringup.launch.py emulate:=true runs sim_node -->
  <!-- The launch file also starts spirob_predictor's nodes; declaring spirob_predictor here would
       be a cycle (spirob_predictor's demo starts this package's nodes): build the whole workspace. -->
  <!-- python3-opencv and python3-can are rosdep keys (Ubuntu's packages); requirements.txt pins the
       pip builds used here (opencv-python-headless==4.12.0.88, python-can==4.6.1). rosbags (pip
       rosbags==0.11.9) has no rosdep system key: install it with pip on a lab machine. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
