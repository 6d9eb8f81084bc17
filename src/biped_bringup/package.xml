<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>biped_bringup</name>
  <version>0.1.0</version>
  <description>Parameters, scenarios, launcher, recorder node, metrics, plots and the biped command-line tool.</description>
  <maintainer email="maintainers@biped-mpc.dev">biped-mpc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>biped_msgs</exec_depend>
  <exec_depend>biped_sim</exec_depend>
  <exec_depend>biped_gait</exec_depend>
  <exec_depend>biped_mpc</exec_depend>
  <exec_depend>biped_core</exec_depend>
  <exec_depend>biped_ros</exec_depend>
  <!-- launch/biped.launch.py (ros2 launch) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <!-- third-party Python: rosdep keys of ros/rosdistro rosdep/python.yaml (pinocchio: a Jazzy package) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pydantic</exec_depend>
  <exec_depend>python3-mujoco-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-jsonschema</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
