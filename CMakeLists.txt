cmake_minimum_required(VERSION 3.22...3.28)

# The version lives in include/rtmba/version.hpp; CMake reads it from there (fmt/spdlog style).
file(READ "${CMAKE_CURRENT_SOURCE_DIR}/include/rtmba/version.hpp" _rtmba_version_hpp)
foreach(_part MAJOR MINOR PATCH)
  string(REGEX MATCH "#define RTMBA_VERSION_${_part} ([0-9]+)" _ "${_rtmba_version_hpp}")
  set(_rtmba_${_part} "${CMAKE_MATCH_1}")
endforeach()

project(rtmba
  VERSION ${_rtmba_MAJOR}.${_rtmba_MINOR}.${_rtmba_PATCH}
  DESCRIPTION "Real-time model-based reinforcement learning (RTMBA) for robot control"
  LANGUAGES CXX)

set(CMAKE_CXX_EXTENSIONS OFF)

option(RTMBA_BUILD_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(RTMBA_BUILD_EXAMPLES "Build the examples" ${PROJECT_IS_TOP_LEVEL})
option(RTMBA_BUILD_TOOLS "Build the rtmba command-line tool and helper programs" ${PROJECT_IS_TOP_LEVEL})
option(RTMBA_BUILD_BENCHMARKS "Build the benchmarks (needs Google Benchmark)" OFF)
option(RTMBA_INSTALL "Generate the install target" ${PROJECT_IS_TOP_LEVEL})
option(RTMBA_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)

include(GNUInstallDirs)

# What the public headers include, and nothing else: Boost's header-only libraries (CRC checks a
# checkpoint), Eigen (the least-squares fits of the M5 model trees' leaves) and the threads of
# ThreadedRTMBA.
find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# ---- the library: header-only -------------------------------------------------------------------
add_library(rtmba INTERFACE)
add_library(rtmba::rtmba ALIAS rtmba)
target_compile_features(rtmba INTERFACE cxx_std_20)
target_include_directories(rtmba INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(rtmba INTERFACE Boost::headers Eigen3::Eigen Threads::Threads)

# ---- the optional MuJoCo component rtmba::mujoco (docs/mujoco.md) ------------------------------
# MujocoEnv over any MJCF model and the MuJoCo tasks' baselines: header-only, on Debian's
# libmujoco-dev (whose config needs libqhull-dev's headers) and nlohmann-json; its MJCF models
# and descriptions are installed in share/rtmba/mujoco.
find_package(mujoco CONFIG QUIET)
option(RTMBA_WITH_MUJOCO "Build the MuJoCo component (needs libmujoco-dev and libqhull-dev)"
  ${mujoco_FOUND})
if(RTMBA_WITH_MUJOCO)
  if(NOT mujoco_FOUND)
    message(FATAL_ERROR "RTMBA_WITH_MUJOCO is ON but MuJoCo was not found "
      "(apt-get install libmujoco-dev libqhull-dev)")
  endif()
  find_package(nlohmann_json 3.2 REQUIRED)
  add_library(rtmba_mujoco INTERFACE)
  add_library(rtmba::mujoco ALIAS rtmba_mujoco)
  set_target_properties(rtmba_mujoco PROPERTIES EXPORT_NAME mujoco)
  target_link_libraries(rtmba_mujoco INTERFACE rtmba mujoco::mujoco nlohmann_json::nlohmann_json)
  # Where the project's MJCF models and descriptions are: the source tree's here; an installed
  # package's rtmbaConfig.cmake sets its own share/rtmba/mujoco, wherever it was installed.
  target_compile_definitions(rtmba_mujoco INTERFACE
    "$<BUILD_INTERFACE:RTMBA_MUJOCO_DATA_DIR=\"${PROJECT_SOURCE_DIR}/data/mujoco\">")
endif()

# ---- warnings for our own programs (tests, tools, examples, benchmarks); never exported ---------
add_library(rtmba_warnings INTERFACE)
target_compile_options(rtmba_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wnon-virtual-dtor -Wold-style-cast
  -Woverloaded-virtual
  # g++ 12 at -O2/-O3 reports members of objects it has inlined through std::optional or
  # std::shared_ptr (e.g. an std::optional<ThreadedRTMBA> in bench_stop) as maybe-uninitialized:
  # false positives of its flow analysis. Off for the project's own programs.
  $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>
  $<$<CONFIG:Debug>:-fconcepts-diagnostics-depth=3>
  $<$<BOOL:${RTMBA_WARNINGS_AS_ERRORS}>:-Werror>)

# ---- every public header compiles on its own ----------------------------------------------------
if(RTMBA_BUILD_TESTS)
  file(GLOB_RECURSE _rtmba_public_headers CONFIGURE_DEPENDS
    RELATIVE "${PROJECT_SOURCE_DIR}/include" "${PROJECT_SOURCE_DIR}/include/rtmba/*.hpp")
  set(_rtmba_header_tus "")
  foreach(_h IN LISTS _rtmba_public_headers)
    if(_h MATCHES "/detail/" OR (_h MATCHES "^rtmba/mujoco/" AND NOT RTMBA_WITH_MUJOCO))
      continue()
    endif()
    string(MAKE_C_IDENTIFIER "${_h}" _id)
    set(_tu "${PROJECT_BINARY_DIR}/headers_compile/${_id}.cpp")
    file(CONFIGURE OUTPUT "${_tu}" CONTENT "#include <${_h}>\n#include <${_h}>  // include guard\n")
    list(APPEND _rtmba_header_tus "${_tu}")
  endforeach()
  add_library(rtmba_headers_compile OBJECT ${_rtmba_header_tus})
  target_link_libraries(rtmba_headers_compile PRIVATE rtmba::rtmba rtmba_warnings)
  if(RTMBA_WITH_MUJOCO)
    target_link_libraries(rtmba_headers_compile PRIVATE rtmba::mujoco)
  endif()
endif()

# ---- provenance of the programs' results: the commit and dirty flag (build tree only) ----------
if(RTMBA_BUILD_TOOLS OR RTMBA_BUILD_BENCHMARKS)
  include(cmake/rtmba_build_info.cmake)
endif()

if(RTMBA_BUILD_TOOLS)
  add_subdirectory(src)
  add_subdirectory(tools)
  if(TARGET rtmba_cli_lib)
    target_link_libraries(rtmba_cli_lib PRIVATE rtmba_build_info)  # the config line's commit
  endif()
endif()

if(RTMBA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# The car study beside the product (research/README.md): built and tested, never installed.
if(PROJECT_IS_TOP_LEVEL AND (RTMBA_BUILD_TOOLS OR RTMBA_BUILD_TESTS))
  add_subdirectory(research)
endif()

# ---- the Python module `rtmba` (pybind11), built on the command's registry ----------------------
# Found only with Debian's python3-dev and pybind11-dev (python3-pybind11); off in the sanitizer
# presets (a sanitized module cannot load into an unsanitized python3).
set(_rtmba_python_found OFF)
if(RTMBA_BUILD_TOOLS AND TARGET rtmba_cli_lib)
  if(NOT Python_EXECUTABLE)
    find_program(_rtmba_python3 python3 HINTS /usr/bin NO_CACHE)
    if(_rtmba_python3)
      set(Python_EXECUTABLE "${_rtmba_python3}")
    endif()
  endif()
  find_package(Python 3.8 COMPONENTS Interpreter Development.Module QUIET)
  if(Python_FOUND)
    set(PYBIND11_FINDPYTHON ON)
    find_package(pybind11 2.6 CONFIG QUIET)
    set(_rtmba_python_found ${pybind11_FOUND})
  endif()
endif()
option(RTMBA_BUILD_PYTHON "Build the Python module rtmba (needs pybind11 and the tools)"
  ${_rtmba_python_found})
if(RTMBA_BUILD_PYTHON)
  if(NOT _rtmba_python_found)
    message(FATAL_ERROR "RTMBA_BUILD_PYTHON is ON but pybind11, Python 3 or RTMBA_BUILD_TOOLS is "
      "missing (apt-get install python3-dev pybind11-dev python3-pybind11)")
  endif()
  set_target_properties(rtmba_cli_lib PROPERTIES POSITION_INDEPENDENT_CODE ON)
  add_subdirectory(python)
endif()

if(RTMBA_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

if(RTMBA_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

# ---- install and export -------------------------------------------------------------------------
if(RTMBA_INSTALL)
  include(CMakePackageConfigHelpers)
  set(RTMBA_CMAKE_DIR "${CMAKE_INSTALL_DATADIR}/cmake/rtmba")
  install(DIRECTORY include/rtmba DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
  install(TARGETS rtmba EXPORT rtmbaTargets)
  install(EXPORT rtmbaTargets NAMESPACE rtmba:: DESTINATION "${RTMBA_CMAKE_DIR}")
  configure_package_config_file(cmake/rtmbaConfig.cmake.in
    "${PROJECT_BINARY_DIR}/rtmbaConfig.cmake"
    INSTALL_DESTINATION "${RTMBA_CMAKE_DIR}")
  # 0.x: a minor version may break the API, so only the same minor is compatible.
  write_basic_package_version_file("${PROJECT_BINARY_DIR}/rtmbaConfigVersion.cmake"
    COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES "${PROJECT_BINARY_DIR}/rtmbaConfig.cmake" "${PROJECT_BINARY_DIR}/rtmbaConfigVersion.cmake"
    DESTINATION "${RTMBA_CMAKE_DIR}")
  export(EXPORT rtmbaTargets NAMESPACE rtmba:: FILE "${PROJECT_BINARY_DIR}/rtmbaTargets.cmake")
  # The optional component: find_package(rtmba COMPONENTS mujoco) gives rtmba::mujoco.
  if(RTMBA_WITH_MUJOCO)
    install(TARGETS rtmba_mujoco EXPORT rtmbaMujocoTargets)
    install(EXPORT rtmbaMujocoTargets NAMESPACE rtmba:: DESTINATION "${RTMBA_CMAKE_DIR}")
    install(DIRECTORY data/mujoco DESTINATION "${CMAKE_INSTALL_DATADIR}/rtmba")
  endif()
  # The licence, and the docs/ the headers cite (docs/reference.md#..., docs/architecture.md#...).
  install(FILES LICENSE README.md DESTINATION "${CMAKE_INSTALL_DATADIR}/doc/rtmba")
  install(DIRECTORY docs DESTINATION "${CMAKE_INSTALL_DATADIR}/doc/rtmba")
endif()
