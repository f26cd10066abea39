if(NOT TARGET rtmba::rtmba)
  cmake_minimum_required(VERSION 3.22)
  project(rtmba_examples LANGUAGES CXX)
  find_package(rtmba CONFIG REQUIRED)
endif()
# examples/<name>.cpp builds example_<name>; examples/robot_controller is a separate project
# (it uses find_package against an install).
file(GLOB _rtmba_example_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
foreach(_src IN LISTS _rtmba_example_sources)
  get_filename_component(_stem "${_src}" NAME_WE)
  add_executable(example_${_stem} "${_src}")
  target_link_libraries(example_${_stem} PRIVATE rtmba::rtmba)
  if(TARGET rtmba_warnings)
    target_link_libraries(example_${_stem} PRIVATE rtmba_warnings)
  endif()
endforeach()

# The find_package consumer in robot_controller/ is built against an install of rtmba by the
# package test (tests/CMakeLists.txt), exactly as a separate project would build it.
