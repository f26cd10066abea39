if(NOT TARGET rtmba::rtmba)
  cmake_minimum_required(VERSION 3.22)
  project(rtmba_benchmarks LANGUAGES CXX)
  find_package(rtmba CONFIG REQUIRED OPTIONAL_COMPONENTS mujoco)
endif()
find_package(benchmark REQUIRED)

# benchmarks/micro/bench_<what>.cpp -> bench_<what> (Google Benchmark), each run once as a smoke
# test under the `bench` label; timing numbers are never pass/fail.
file(GLOB _rtmba_micro CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/micro/bench_*.cpp")
# In the project's own build each one also records the commit it was built from in its
# output's context (rtmba_commit, rtmba_dirty: build_info_context.cpp).
foreach(_src IN LISTS _rtmba_micro)
  get_filename_component(_stem "${_src}" NAME_WE)
  # The MuJoCo simulator's speed, with the MuJoCo component only (docs/mujoco.md).
  if(_stem STREQUAL "bench_mujoco" AND NOT TARGET rtmba::mujoco)
    continue()
  endif()
  add_executable(${_stem} "${_src}")
  target_link_libraries(${_stem} PRIVATE rtmba::rtmba benchmark::benchmark_main)
  if(_stem STREQUAL "bench_mujoco")
    target_link_libraries(${_stem} PRIVATE rtmba::mujoco)
  endif()
  if(TARGET rtmba_build_info)
    target_sources(${_stem} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/build_info_context.cpp")
    target_link_libraries(${_stem} PRIVATE rtmba_build_info)
  endif()
  if(TARGET rtmba_warnings)
    target_link_libraries(${_stem} PRIVATE rtmba_warnings)
  endif()
  set_target_properties(${_stem} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bench")
  if(BUILD_TESTING OR RTMBA_BUILD_TESTS)
    set(_smoke_args --benchmark_min_time=0.01)
    if(_stem STREQUAL "bench_runner_latency")
      # Its paced runs sleep through ~90 s of ticks; the smoke run takes the unpaced one (2 s).
      # benchmarks/paper/runner_latency.sh runs them all.
      list(APPEND _smoke_args --benchmark_filter=BM_UnpacedStalls)
    elseif(_stem STREQUAL "bench_agent_latency")
      # Likewise: its paced runs sleep through ~50 s; the smoke run takes the unpaced ones.
      list(APPEND _smoke_args "--benchmark_filter=/hz:0/|BM_SequentialStep")
    elseif(_stem STREQUAL "bench_features")
      # Its table (benchmarks/features/scaling.sh) learns forests and paces 5 x 5,000 acts at
      # 1 kHz (~30 s): the smoke run takes the short act() runs (5 x 300 acts, 2 s).
      list(APPEND _smoke_args "--benchmark_filter=calls:300/")
    elseif(_stem STREQUAL "bench_checkpoint")
      # Its threaded case paces 4 x 300 acts at 100 Hz (~15 s): the smoke run saves and loads.
      list(APPEND _smoke_args "--benchmark_filter=BM_Save|BM_Load")
    endif()
    add_test(NAME bench:${_stem} COMMAND ${_stem} ${_smoke_args})
    set_tests_properties(bench:${_stem} PROPERTIES LABELS bench TIMEOUT 300)
    if(_stem STREQUAL "bench_agent_latency")
      # The paced cases that docs/latency.md's figures come from (latency_table.sh runs them
      # all), each run once: ~50 s of 100 Hz ticks (label bench-slow: the Release run only).
      add_test(NAME bench:bench_agent_latency_paced
        COMMAND ${_stem} "--benchmark_filter=/hz:100/")
      set_tests_properties(bench:bench_agent_latency_paced PROPERTIES LABELS bench-slow
        TIMEOUT 300)
    endif()
  endif()
endforeach()

# benchmarks/paper/<figure>.cpp -> paper_<figure>: one program per figure of the paper, writing
# JSON lines; benchmarks/paper/plot.py turns them into PNGs.
file(GLOB _rtmba_paper CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/paper/*.cpp")
find_package(nlohmann_json 3.2 REQUIRED)
foreach(_src IN LISTS _rtmba_paper)
  get_filename_component(_stem "${_src}" NAME_WE)
  add_executable(paper_${_stem} "${_src}")
  target_link_libraries(paper_${_stem} PRIVATE rtmba::rtmba nlohmann_json::nlohmann_json)
  if(TARGET rtmba_build_info)
    target_link_libraries(paper_${_stem} PRIVATE rtmba_build_info)
  endif()
  if(TARGET rtmba_warnings)
    target_link_libraries(paper_${_stem} PRIVATE rtmba_warnings)
  endif()
  set_target_properties(paper_${_stem} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bench")
endforeach()

# benchmarks/features/<study>.cpp -> features_<study>: the study of learning with many state
# features (benchmarks/features/README.md).
file(GLOB _rtmba_features CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/features/*.cpp")
foreach(_src IN LISTS _rtmba_features)
  get_filename_component(_stem "${_src}" NAME_WE)
  add_executable(features_${_stem} "${_src}")
  target_link_libraries(features_${_stem} PRIVATE rtmba::rtmba)
  if(TARGET rtmba_warnings)
    target_link_libraries(features_${_stem} PRIVATE rtmba_warnings)
  endif()
  set_target_properties(features_${_stem} PROPERTIES RUNTIME_OUTPUT_DIRECTORY
    "${PROJECT_BINARY_DIR}/bench")
endforeach()

# benchmarks/mujoco/bench_mujoco_realtime.cpp: RTMBA's act() under the real-time clock in a MuJoCo
# run, against the car's at the same rate, and the 1-kHz pendulum loop (benchmarks/mujoco/
# README.md), with the MuJoCo component only. The smoke runs pace 1 s (1 kHz) and 2 x 1 s (50 Hz).
if(TARGET rtmba::mujoco)
  add_executable(bench_mujoco_realtime "${CMAKE_CURRENT_SOURCE_DIR}/mujoco/bench_mujoco_realtime.cpp")
  target_link_libraries(bench_mujoco_realtime PRIVATE rtmba::rtmba rtmba::mujoco)
  if(TARGET rtmba_warnings)
    target_link_libraries(bench_mujoco_realtime PRIVATE rtmba_warnings)
  endif()
  set_target_properties(bench_mujoco_realtime PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bench")
  if(BUILD_TESTING OR RTMBA_BUILD_TESTS)
    add_test(NAME bench:bench_mujoco_realtime_1khz COMMAND bench_mujoco_realtime 1khz 1)
    set_tests_properties(bench:bench_mujoco_realtime_1khz PROPERTIES LABELS "bench;mujoco"
      TIMEOUT 120 PASS_REGULAR_EXPRESSION "1 kHz for 1 s, world thread ordinary: [0-9]+ deadline misses")
    add_test(NAME bench:bench_mujoco_realtime_latency COMMAND bench_mujoco_realtime latency 1)
    set_tests_properties(bench:bench_mujoco_realtime_latency PROPERTIES LABELS "bench;mujoco"
      TIMEOUT 120 PASS_REGULAR_EXPRESSION "act\\(\\) p99 ratio mujoco / car: [0-9.]+")
  endif()
endif()
