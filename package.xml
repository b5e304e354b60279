<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dftc_ros</name>
  <version>0.3.0</version>
  <description>
    Discrete-time finite-time-stable (FTS) position tracking control of unmanned vehicles:
    an FTS controller node, a trajectory publisher, an LGVI plant simulator, and the
    dftc_sim orchestration script that reproduces the paper's Table I and Figs. 1-4.
  </description>
  <maintainer email="dftc-maintainers@example.com">dftc_ros maintainers</maintainer>
  <license>Apache-2.0</license>
  <!-- rotorpy (rotorpy_plant, the rotorpy plant of dftc_sim, the comparison) and dask
       (dftc_campaign) have no rosdep key: optional, from pip (README, "Optional parts"). -->

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <!-- Foxglove's ROS 2 decoder; its pip package brings Foxglove's reader, mcap -->
  <test_depend>mcap-ros2-support</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
