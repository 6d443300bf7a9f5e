cmake_minimum_required(VERSION 3.16)
project(brachiation_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

# The ROS 2 wheels on PyPI export CMake targets whose INTERFACE_INCLUDE_DIRECTORIES name the wheel
# build host's Python (/opt/python/...). Those paths do not exist here and make CMake refuse the
# targets. Drop them; the rosidl Python generator adds this interpreter's include dirs itself.
# On a regular ROS 2 install no imported target carries such a path, so this loop changes nothing.
function(_brachiation_drop_foreign_includes)
  get_property(_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(_dir IN LISTS ARGN)
    get_property(_more DIRECTORY "${_dir}" PROPERTY IMPORTED_TARGETS)
    list(APPEND _targets ${_more})
  endforeach()
  foreach(_target IN LISTS _targets)
    get_target_property(_includes ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(_includes)
      list(FILTER _includes EXCLUDE REGEX "^/opt/python/")
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_includes}")
    endif()
  endforeach()
endfunction()

find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
_brachiation_drop_foreign_includes()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ControllerStatus.msg"
  "msg/GripperCommand.msg"
  "msg/GripperState.msg"
  "msg/StateEstimate.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
