# rtmba_build_info: an INTERFACE target that gives the rtmba command and the benchmarks a
# generated header, rtmba_build_info.hpp (in the build tree, never installed), naming the commit
# they were built from and whether the source tree had uncommitted changes, so that every result
# file can record where it came from. The header is written at configure time and refreshed on
# every build (rewritten only when its content changes, so nothing recompiles needlessly).
set(RTMBA_BUILD_INFO_DIR "${PROJECT_BINARY_DIR}/build_info")
set(_rtmba_build_info_args
  "-DSOURCE_DIR=${PROJECT_SOURCE_DIR}"
  "-DTEMPLATE=${CMAKE_CURRENT_LIST_DIR}/rtmba_build_info.hpp.in"
  "-DOUTPUT=${RTMBA_BUILD_INFO_DIR}/rtmba_build_info.hpp"
  -P "${CMAKE_CURRENT_LIST_DIR}/rtmba_build_info_write.cmake")
execute_process(COMMAND "${CMAKE_COMMAND}" ${_rtmba_build_info_args} COMMAND_ERROR_IS_FATAL ANY)
add_custom_target(rtmba_build_info_header
  COMMAND "${CMAKE_COMMAND}" ${_rtmba_build_info_args}
  BYPRODUCTS "${RTMBA_BUILD_INFO_DIR}/rtmba_build_info.hpp"
  VERBATIM)
add_library(rtmba_build_info INTERFACE)
target_include_directories(rtmba_build_info INTERFACE "${RTMBA_BUILD_INFO_DIR}")
add_dependencies(rtmba_build_info rtmba_build_info_header)
