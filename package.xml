<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hga_pointing</name>
  <version>0.1.0</version>
  <description>ROS 2 node graph emulating the Mariner 10 spacecraft and ground
    segment for the in-flight calibration of the high-gain antenna pointing
    (JPL TM 33-740), with the memo's error model and Kalman filter as a pure
    Python core.</description>
  <maintainer email="hga-pointing@example.invalid">hga_pointing team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>hga_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>unique_identifier_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- filterpy, jplephem, de421, mcap, rosbags, foxglove-sdk, websockets, dask, distributed
       and tqdm have no rosdep key this package relies on: requirements-runtime.txt pins them
       for pip (README, "For users with a normal ROS 2 install"). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
