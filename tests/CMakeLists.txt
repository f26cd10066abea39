find_package(Catch2 2 REQUIRED)
include(Catch)

# Catch's main, built once with the project's flags so the sanitizers cover it too.
add_library(rtmba_catch_main OBJECT main.cpp)
target_link_libraries(rtmba_catch_main PUBLIC rtmba::rtmba Catch2::Catch2)
# Catch's runner is no code under test: unoptimised, it compiles in a fraction of the time (it
# took 170 s of the ASan build at -O2).
target_compile_options(rtmba_catch_main PRIVATE -O0)

# What the sanitizer runs need built (the asan build preset's target): the fast test programs,
# the command they drive, and each public header compiled alone. The slow tests, the examples,
# the tools and the package tests are the Release run's.
add_custom_target(rtmba_fast_checks)
if(TARGET rtmba_headers_compile)
  add_dependencies(rtmba_fast_checks rtmba_headers_compile)
endif()

# One executable per area: tests/<area>/*_test.cpp -> <area>_tests, test names "<area>:<case>",
# labelled with the area. Cases over a second live in *_slow_test.cpp files, built into
# <area>_slow_tests and labelled <area>-slow; everything under tests/threaded/ starts threads
# (the TSan run is `ctest -L threaded`, the ASan run `-LE slow`: both run the fast threaded
# tests); tests/realtime/ runs threaded agents against a wall clock, alone, in the Release run only
# (label realtime-slow).
set(_rtmba_test_areas concepts util env model planner agent threaded experiment cli realtime)
# tests/mujoco/: the MuJoCo component (docs/mujoco.md), with it only.
if(RTMBA_WITH_MUJOCO)
  list(APPEND _rtmba_test_areas mujoco)
endif()
foreach(_area IN LISTS _rtmba_test_areas)
  file(GLOB _all CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${_area}/*_test.cpp")
  file(GLOB _slow CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${_area}/*_slow_test.cpp")
  set(_fast ${_all})
  if(_slow)
    list(REMOVE_ITEM _fast ${_slow})
  endif()
  foreach(_kind IN ITEMS fast slow)
    if(NOT _${_kind})
      continue()
    endif()
    # One label per test (Catch's discovery script splits a list of labels): the area, with
    # "-slow" appended for slow cases. ctest matches labels as regular expressions, so
    # `-L threaded` and `-LE slow` select by either part.
    if(_kind STREQUAL "slow")
      set(_exe ${_area}_slow_tests)
      set(_label ${_area}-slow)
    else()
      set(_exe ${_area}_tests)
      set(_label ${_area})
    endif()
    add_executable(${_exe} ${_${_kind}} $<TARGET_OBJECTS:rtmba_catch_main>)
    if(_kind STREQUAL "fast")
      add_dependencies(rtmba_fast_checks ${_exe})
    endif()
    list(APPEND _rtmba_test_programs "$<TARGET_FILE:${_exe}>")
    target_link_libraries(${_exe} PRIVATE rtmba::rtmba rtmba_warnings Catch2::Catch2)
    target_include_directories(${_exe} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
    if(_area STREQUAL "cli" AND TARGET rtmba_cli)
      target_compile_definitions(${_exe} PRIVATE "RTMBA_CLI_PATH=\"$<TARGET_FILE:rtmba_cli>\"")
      # The limits test reads docs/limits.md.
      target_compile_definitions(${_exe} PRIVATE "RTMBA_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\"")
      add_dependencies(${_exe} rtmba_cli)
      # The registry tests run the command's code in-process over an extended registry.
      target_link_libraries(${_exe} PRIVATE rtmba_cli_lib)
    endif()
    if(_area STREQUAL "mujoco")
      target_link_libraries(${_exe} PRIVATE rtmba::mujoco)
      if(TARGET rtmba_cli)
        target_compile_definitions(${_exe} PRIVATE "RTMBA_CLI_PATH=\"$<TARGET_FILE:rtmba_cli>\"")
        add_dependencies(${_exe} rtmba_cli)
        target_link_libraries(${_exe} PRIVATE rtmba_cli_lib)
      endif()
    endif()
    # The real-clock run of the rtmba command (realtime/cli_realtime_slow_test.cpp).
    if(_area STREQUAL "realtime" AND TARGET rtmba_cli)
      target_compile_definitions(${_exe} PRIVATE "RTMBA_CLI_PATH=\"$<TARGET_FILE:rtmba_cli>\"")
      add_dependencies(${_exe} rtmba_cli)
    endif()
    # tests/realtime/ measures learning against a wall clock: each runs alone.
    set(_serial FALSE)
    if(_area STREQUAL "realtime")
      set(_serial TRUE)
    endif()
    catch_discover_tests(${_exe} TEST_PREFIX "${_area}:"
      PROPERTIES TIMEOUT 600 LABELS ${_label} RUN_SERIAL ${_serial})
  endforeach()
endforeach()

# Test names ctest's discovery cannot hold (check_test_names.sh says why).
add_test(NAME meta:test_names
  COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/check_test_names.sh" ${_rtmba_test_programs})
set_tests_properties(meta:test_names PROPERTIES LABELS meta)

# The install test: install rtmba into the build tree, then build and run a consumer project
# that finds it with find_package (fmt's find-package-test).
if(RTMBA_INSTALL)
  add_test(NAME package:install
    COMMAND "${CMAKE_COMMAND}" --install "${PROJECT_BINARY_DIR}" --prefix "${PROJECT_BINARY_DIR}/pkg")
  add_test(NAME package:find_package
    COMMAND "${CMAKE_CTEST_COMMAND}"
      --build-and-test "${CMAKE_CURRENT_SOURCE_DIR}/package" "${PROJECT_BINARY_DIR}/package-build"
      --build-generator "${CMAKE_GENERATOR}"
      --build-options "-DCMAKE_PREFIX_PATH=${PROJECT_BINARY_DIR}/pkg" "-DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}"
                      "-DCMAKE_BUILD_TYPE=Release"
      --test-command rtmba_package_consumer)
  # The robot controller example is such a consumer too: built against the install, run for one
  # 10-second episode of its 20 Hz control loop.
  add_test(NAME package:robot_controller
    COMMAND "${CMAKE_CTEST_COMMAND}"
      --build-and-test "${PROJECT_SOURCE_DIR}/examples/robot_controller" "${PROJECT_BINARY_DIR}/robot-build"
      --build-generator "${CMAKE_GENERATOR}"
      --build-options "-DCMAKE_PREFIX_PATH=${PROJECT_BINARY_DIR}/pkg" "-DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}"
                      "-DCMAKE_BUILD_TYPE=Release"
      --test-command robot_controller 1)
  # The MuJoCo component as an installed consumer finds it: find_package(rtmba COMPONENTS mujoco)
  # and the installed task files (docs/mujoco.md).
  if(RTMBA_WITH_MUJOCO)
    add_test(NAME package:find_package_mujoco
      COMMAND "${CMAKE_CTEST_COMMAND}"
        --build-and-test "${CMAKE_CURRENT_SOURCE_DIR}/package_mujoco" "${PROJECT_BINARY_DIR}/package-mujoco-build"
        --build-generator "${CMAKE_GENERATOR}"
        --build-options "-DCMAKE_PREFIX_PATH=${PROJECT_BINARY_DIR}/pkg" "-DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}"
                        "-DCMAKE_BUILD_TYPE=Release"
        --test-command rtmba_package_mujoco_consumer)
    set_tests_properties(package:find_package_mujoco PROPERTIES FIXTURES_REQUIRED rtmba_pkg LABELS package TIMEOUT 300)
  endif()
  # The study (research/) is never installed, and no installed header or doc links into it.
  add_test(NAME package:no_study
    COMMAND "${CMAKE_COMMAND}" "-DPREFIX=${PROJECT_BINARY_DIR}/pkg"
      -P "${CMAKE_CURRENT_SOURCE_DIR}/check_install_no_study.cmake")
  set_tests_properties(package:no_study PROPERTIES FIXTURES_REQUIRED rtmba_pkg LABELS package)
  set_tests_properties(package:robot_controller PROPERTIES FIXTURES_REQUIRED rtmba_pkg LABELS package TIMEOUT 300)
  set_tests_properties(package:install PROPERTIES FIXTURES_SETUP rtmba_pkg LABELS package)
  set_tests_properties(package:find_package PROPERTIES FIXTURES_REQUIRED rtmba_pkg LABELS package TIMEOUT 300)
endif()

# The paper scripts' statistics and sweeps (benchmarks/paper/, tests/paper/), in Python with
# Debian's python3-scipy: the unit tests of paperstats.py and sweep.py (label paper), and a tiny
# sweep of the rtmba command through GNU parallel (label paper-slow: the Release run only).
find_program(RTMBA_PYTHON3 python3 HINTS /usr/bin)
if(NOT RTMBA_PYTHON3)
  set(RTMBA_PYTHON3 python3)
endif()
add_test(NAME paper:stats
  COMMAND "${RTMBA_PYTHON3}" -m unittest discover -s "${CMAKE_CURRENT_SOURCE_DIR}/paper"
    -p "test_*.py" -v)
set_tests_properties(paper:stats PROPERTIES LABELS paper TIMEOUT 120)
if(TARGET rtmba_cli)
  add_test(NAME paper:sweep
    COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/paper/sweep_test.sh" "$<TARGET_FILE:rtmba_cli>"
      "${CMAKE_CURRENT_BINARY_DIR}/paper-sweep")
  set_tests_properties(paper:sweep PROPERTIES LABELS paper-slow TIMEOUT 300)
  add_test(NAME paper:segments
    COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/paper/segments_test.sh" "$<TARGET_FILE:rtmba_cli>"
      "${CMAKE_CURRENT_BINARY_DIR}/paper-segments")
  set_tests_properties(paper:segments PROPERTIES LABELS paper-slow TIMEOUT 300)
  # The domain suite (benchmarks/domains/suite.sh) on every registered domain but the car's,
  # every learning family, 1 trial of 2 episodes: the table, the figures, the ordering mode.
  add_test(NAME paper:domain_suite
    COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/paper/domain_suite_test.sh" "$<TARGET_FILE:rtmba_cli>"
      "${CMAKE_CURRENT_BINARY_DIR}/paper-domain-suite")
  set_tests_properties(paper:domain_suite PROPERTIES LABELS paper-slow TIMEOUT 1800)
endif()
