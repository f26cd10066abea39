# The car study (research/README.md): its tools, its optimum solver and their tests, built and
# tested with the project when it is the top-level project, never installed and never linked by
# the library, the rtmba command or the Python module.

# The study's own headers (rtmba_research/...), for its programs only.
add_library(rtmba_research INTERFACE)
target_include_directories(rtmba_research INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(rtmba_research INTERFACE rtmba::rtmba)

# tools/<name>.cpp builds `rtmba-<name>` beside the rtmba command (benchmarks/paper/fig_car_random.sh
# finds rtmba-car-optimum beside RTMBA_BIN).
if(RTMBA_BUILD_TOOLS)
  find_package(CLI11 CONFIG REQUIRED)
  find_package(nlohmann_json 3.2 REQUIRED)
  foreach(_stem IN ITEMS car_study car_optimum)
    string(REPLACE "_" "-" _exe "rtmba-${_stem}")
    add_executable(${_exe} "${CMAKE_CURRENT_SOURCE_DIR}/tools/${_stem}.cpp")
    set_target_properties(${_exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}")
    target_link_libraries(${_exe} PRIVATE rtmba_research rtmba_warnings CLI11::CLI11
      nlohmann_json::nlohmann_json rtmba_build_info)  # the commit their result files record
  endforeach()
  # rtmba-car-study values reads run checkpoints (rtmba run --save) with the command's own reader.
  target_link_libraries(rtmba-car-study PRIVATE rtmba_cli_lib)
endif()

# tests/*_test.cpp: one program, research_tests, test names "research:<case>", label research. In
# the Release, Debug and ASan runs (part of rtmba_fast_checks): 0.6 s in Release, 4 s under ASan,
# and the solver's per-step parent indices are what ASan checks. It starts no threads, so not in
# the TSan run.
if(RTMBA_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
  include(Catch)
  file(GLOB _rtmba_research_tests CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tests/*_test.cpp")
  add_executable(research_tests ${_rtmba_research_tests} $<TARGET_OBJECTS:rtmba_catch_main>)
  target_link_libraries(research_tests PRIVATE rtmba_research rtmba_warnings Catch2::Catch2)
  target_include_directories(research_tests PRIVATE "${PROJECT_SOURCE_DIR}/tests")
  add_dependencies(rtmba_fast_checks research_tests)
  catch_discover_tests(research_tests TEST_PREFIX "research:"
    PROPERTIES TIMEOUT 600 LABELS research)
endif()
