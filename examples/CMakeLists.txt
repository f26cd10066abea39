if(NOT TARGET rtmba::rtmba)
  cmake_minimum_required(VERSION 3.22)
  project(rtmba_examples LANGUAGES CXX)
  find_package(rtmba CONFIG REQUIRED)
endif()
# examples/<name>.cpp builds example_<name>; examples/robot_controller is a separate project
# (it uses find_package against an install). examples/mujoco_*.cpp need the MuJoCo component
# (docs/mujoco.md) and are built only with it.
file(GLOB _rtmba_example_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
foreach(_src IN LISTS _rtmba_example_sources)
  get_filename_component(_stem "${_src}" NAME_WE)
  if(_stem MATCHES "^mujoco_" AND NOT TARGET rtmba::mujoco)
    continue()
  endif()
  add_executable(example_${_stem} "${_src}")
  target_link_libraries(example_${_stem} PRIVATE rtmba::rtmba)
  if(_stem MATCHES "^mujoco_")
    target_link_libraries(example_${_stem} PRIVATE rtmba::mujoco)
  endif()
  if(TARGET rtmba_warnings)
    target_link_libraries(example_${_stem} PRIVATE rtmba_warnings)
  endif()
endforeach()

# The find_package consumer in robot_controller/ is built against an install of rtmba by the
# package test (tests/CMakeLists.txt), exactly as a separate project would build it.

# Each example runs briefly in the Release test run (label example-slow: they pace real time),
# and must print its table: the car for one 10-second episode at 20 Hz beside the PID, Mountain
# Car for one episode at 100 Hz.
if(RTMBA_BUILD_TESTS AND TARGET example_car AND TARGET example_mountain_car)
  add_test(NAME example:car COMMAND example_car 1)
  set_tests_properties(example:car PROPERTIES LABELS example-slow TIMEOUT 300
    PASS_REGULAR_EXPRESSION "episode  rtmba_return  deadline_misses  pid_return\n      1  ")
  add_test(NAME example:mountain_car COMMAND example_mountain_car 1 100)
  set_tests_properties(example:mountain_car PROPERTIES LABELS example-slow TIMEOUT 300
    PASS_REGULAR_EXPRESSION "episode  steps  wall_s  act_p50_us[^\n]*\n      1  ")
endif()
# The MuJoCo pendulum at 50 Hz in real time for two 10-second episodes (about 20 s: label
# example-slow like the others).
if(RTMBA_BUILD_TESTS AND TARGET example_mujoco_pendulum)
  add_test(NAME example:mujoco_pendulum COMMAND example_mujoco_pendulum 2)
  set_tests_properties(example:mujoco_pendulum PROPERTIES LABELS "example-slow;mujoco" TIMEOUT 300
    PASS_REGULAR_EXPRESSION "episode  rtmba_return  deadline_misses[^\n]*\n      1  [^\n]*\n      2  ")
endif()
