<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>biped_mpc</name>
  <version>0.1.0</version>
  <description>Force-and-moment-based MPC, state estimator and low-level joint control, with their ROS 2 nodes.</description>
  <maintainer email="maintainers@biped-mpc.dev">biped-mpc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>biped_msgs</exec_depend>
  <exec_depend>biped_gait</exec_depend>
  <exec_depend>biped_core</exec_depend>
  <exec_depend>biped_ros</exec_depend>
  <exec_depend>biped_sim</exec_depend>

  <!-- third-party Python: rosdep keys of ros/rosdistro rosdep/python.yaml (pinocchio: a Jazzy package) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-mujoco-pip</exec_depend>
  <exec_depend>python3-qpsolvers-pip</exec_depend>
  <!-- no rosdep key exists for: osqp (pip), daqp (pip); requirements.txt installs them -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
