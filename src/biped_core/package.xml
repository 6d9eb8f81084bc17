<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>biped_core</name>
  <version>0.1.0</version>
  <description>ROS-free base of every package: sim ticks and stamps, the lockstep gates, config fields.</description>
  <maintainer email="maintainers@biped-mpc.dev">biped-mpc maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- third-party Python: rosdep keys of ros/rosdistro rosdep/python.yaml (pinocchio: a Jazzy package) -->
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
