# PX4's own px4_msgs build, for the messages in msg/ (python -m quadsil install-px4-msgs).
cmake_minimum_required(VERSION 3.5)
project(px4_msgs)

find_package(ament_cmake REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(rosidl_default_generators REQUIRED)

# The wheels' exported Python targets name the include folders of the machine that built
# them (/opt/python/...); CMake refuses a missing one. The generator finds this
# interpreter's own, so the missing ones are dropped.
set(_py_target builtin_interfaces::builtin_interfaces__rosidl_generator_py)
if(TARGET ${_py_target})
  get_target_property(_dirs ${_py_target} INTERFACE_INCLUDE_DIRECTORIES)
  set(_present "")
  foreach(_dir IN LISTS _dirs)
    if(EXISTS "${_dir}")
      list(APPEND _present "${_dir}")
    endif()
  endforeach()
  set_target_properties(${_py_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_present}")
endif()

file(GLOB PX4_MSGS RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/msg/*.msg")
rosidl_generate_interfaces(${PROJECT_NAME} ${PX4_MSGS} DEPENDENCIES builtin_interfaces)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
