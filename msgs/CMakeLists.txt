cmake_minimum_required(VERSION 3.16)
project(hcas_msgs)

# ROS 2 interface package. The same msg/*.msg files also generate the Rust crate
# hcas_msgs (see build.rs); msgs/ros_std/ only serves the Rust side and is not built here.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/State2D.msg"
  "msg/UavState.msg"
  "msg/Obstacle.msg"
  "msg/ObstacleArray.msg"
  "msg/ReferencePath.msg"
  "msg/ReferenceRevision.msg"
  "msg/Conflict.msg"
  "msg/ConflictStatus.msg"
  "msg/HeadingRateCommand.msg"
  "msg/Intent.msg"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
