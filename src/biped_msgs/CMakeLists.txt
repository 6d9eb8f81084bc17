cmake_minimum_required(VERSION 3.8)
project(biped_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/BipedState.msg"
  "msg/FootWrench.msg"
  "msg/FootContacts.msg"
  "msg/FootSwitches.msg"
  "msg/FootWrenches.msg"
  "msg/GaitState.msg"
  "msg/JointCommand.msg"
  "msg/MpcDiagnostics.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
