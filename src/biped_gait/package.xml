<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>biped_gait</name>
  <version>0.1.0</version>
  <description>Gait scheduler, foot placement and swing trajectories (ROS-free core).</description>
  <maintainer email="maintainers@biped-mpc.dev">biped-mpc maintainers</maintainer>
  <license>Apache-2.0</license>


  <exec_depend>biped_core</exec_depend>

  <!-- third-party Python: rosdep keys of ros/rosdistro rosdep/python.yaml (pinocchio: a Jazzy package) -->
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
