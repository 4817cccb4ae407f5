cmake_minimum_required(VERSION 3.21)
project(rcerrt_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)

set(rcerrt_msgs_interfaces
  "msg/Belief.msg"
  "msg/Configuration2D.msg"
  "msg/ContactEvent.msg"
  "msg/ContactPair.msg"
  "msg/ContactSignature.msg"
  "msg/ContactState.msg"
  "msg/ExecutionResult.msg"
  "msg/ExecutorStatus.msg"
  "msg/GoalRegion.msg"
  "msg/PlanAction.msg"
  "msg/PlanNode.msg"
  "msg/PlanStatistics.msg"
  "msg/PlannerOptions.msg"
  "msg/ReactivePlan.msg"
  "msg/SensedContact.msg"
  "srv/ComputePlan.srv"
  "action/ComputePlan.action"
  "action/ExecutePlan.action"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${rcerrt_msgs_interfaces}
  DEPENDENCIES std_msgs geometry_msgs action_msgs
)

# Mend for the ROS 2 wheels on PyPI (ros-jazzy-*): their exported
# <pkg>::<pkg>__rosidl_generator_py targets carry the include directories of the
# machine that built the wheels (/opt/python/cp311-cp311/...), and CMake's generate
# step rejects targets that "include non-existent path". Re-point only those targets
# whose include directories name a path that does not exist here at this interpreter's
# Python and NumPy headers. On a normal ROS install every path exists and nothing changes.
# Done at the end so that it also covers targets imported inside rosidl_generate_interfaces.
get_directory_property(_rcerrt_imported_targets IMPORTED_TARGETS)
set(_rcerrt_broken_targets "")
foreach(_target IN LISTS _rcerrt_imported_targets)
  if(NOT _target MATCHES "__rosidl_generator_py$")
    continue()
  endif()
  get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(NOT _dirs)
    continue()
  endif()
  foreach(_dir IN LISTS _dirs)
    if(NOT _dir MATCHES "^\\$<" AND NOT EXISTS "${_dir}")
      list(APPEND _rcerrt_broken_targets ${_target})
      break()
    endif()
  endforeach()
endforeach()
if(_rcerrt_broken_targets)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
  message(STATUS "rcerrt_msgs: re-pointing include directories of "
    "${_rcerrt_broken_targets} at ${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
  foreach(_target IN LISTS _rcerrt_broken_targets)
    set_target_properties(${_target} PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
  endforeach()
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
