# tf2_msgs for platforms whose ROS 2 comes without it (the PyPI wheels): the same interfaces as
# ROS 2 Jazzy's tf2_msgs (same RIHS01 type hashes, checked by test_tf2_msgs_fallback.py).
# Where another prefix already provides tf2_msgs (a stock Jazzy install), nothing is built or
# installed here, so that install's own package is the one found.
cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

string(REPLACE ":" ";" _corhda_prefixes "$ENV{AMENT_PREFIX_PATH}")
foreach(_prefix IN LISTS _corhda_prefixes)
  get_filename_component(_prefix "${_prefix}" REALPATH)
  get_filename_component(_own "${CMAKE_INSTALL_PREFIX}" REALPATH)
  if(NOT _prefix STREQUAL _own AND EXISTS "${_prefix}/share/ament_index/resource_index/packages/tf2_msgs")
    message(STATUS "tf2_msgs is provided by ${_prefix}: this fallback builds nothing")
    return()
  endif()
endforeach()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TF2Error.msg"
  "msg/TFMessage.msg"
  "srv/FrameGraph.srv"
  "action/LookupTransform.action"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
