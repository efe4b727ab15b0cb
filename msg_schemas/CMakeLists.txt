cmake_minimum_required(VERSION 3.16)
project(oval_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(nav_msgs REQUIRED)
# Actions: goal ids and status come from unique_identifier_msgs and action_msgs.
find_package(action_msgs REQUIRED)
find_package(unique_identifier_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Detection.msg"
  "msg/Detections.msg"
  "msg/MemoryEntry.msg"
  "msg/MemoryEntryArray.msg"
  "msg/Frontier.msg"
  "msg/FrontierArray.msg"
  "msg/NavigationStatus.msg"
  "msg/SegmentationClasses.msg"
  "srv/RequestGoal.srv"
  "srv/QueryMemory.srv"
  "srv/RemoveMemoryEntry.srv"
  "srv/RejectMemoryEntry.srv"
  "srv/MemoryStore.srv"
  "srv/MapFile.srv"
  "srv/ExecuteAction.srv"
  "srv/SimReset.srv"
  "srv/EvaluateStop.srv"
  "action/FindObject.action"
  "action/FollowPath.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs sensor_msgs nav_msgs action_msgs
    unique_identifier_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
