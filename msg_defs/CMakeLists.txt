cmake_minimum_required(VERSION 3.8)
project(track_twin_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TrackGeometry.msg"
  "msg/TrainPassage.msg"
  "msg/TrackResponse.msg"
  "msg/SettlementState.msg"
  "msg/TrackQuality.msg"
  "msg/VehicleState.msg"
  "msg/TrackSurvey.msg"
  "msg/WaysideSensors.msg"
  "msg/TrainEvent.msg"
  "msg/SettlementBand.msg"
  "msg/QualityBand.msg"
  "srv/GetState.srv"
  "srv/Reset.srv"
  DEPENDENCIES std_msgs
)

# Workaround for the ROS 2 Jazzy PyPI wheels: their exported
# <pkg>::<pkg>__rosidl_generator_py targets carry the wheel builder's include paths
# (/opt/python/...), which do not exist here and make the generate step fail.  Point them at
# this interpreter's Python and NumPy headers.  Done after rosidl_generate_interfaces(), which
# finds service_msgs itself.  On a regular ROS install the paths exist and nothing changes.
set(_tt_msg_deps std_msgs builtin_interfaces service_msgs type_description_interfaces)
foreach(_dep IN LISTS _tt_msg_deps)
  set(_target "${_dep}::${_dep}__rosidl_generator_py")
  if(NOT TARGET "${_target}")
    continue()
  endif()
  get_target_property(_dirs "${_target}" INTERFACE_INCLUDE_DIRECTORIES)
  set(_broken FALSE)
  foreach(_dir IN LISTS _dirs)
    if(NOT _dir MATCHES "\\$<" AND NOT EXISTS "${_dir}")
      set(_broken TRUE)
    endif()
  endforeach()
  if(_broken)
    find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
    set_target_properties("${_target}" PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
