cmake_minimum_required(VERSION 3.8)
project(hga_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)

# Every interface of the graph.  Units are in the field names (REP-103 SI,
# power in dBm); each file documents meaning, units and frame.
set(msg_files
  "msg/ErrorParameters.msg"
  "msg/AttitudeTelemetry.msg"
  "msg/AttitudeTruth.msg"
  "msg/GimbalAxisTelemetry.msg"
  "msg/GimbalTelemetry.msg"
  "msg/GimbalAxisTruth.msg"
  "msg/GimbalTruth.msg"
  "msg/AgcMeasurement.msg"
  "msg/Navigation.msg"
  "msg/PriorCheck.msg"
  "msg/AcquisitionSearch.msg"
  "msg/CalibrationEstimate.msg"
  "msg/CalibrationStatus.msg"
  "msg/PointingCorrection.msg"
  "msg/TruthParameters.msg"
  "msg/LockstepStep.msg"
  "msg/LockstepAck.msg"
)
set(srv_files
  "srv/JumpTo.srv"
  "srv/Resend.srv"
)
set(action_files
  "action/Slew.action"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  ${srv_files}
  ${action_files}
  DEPENDENCIES builtin_interfaces std_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
