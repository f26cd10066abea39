# The `rtmba` command-line tool: every .cpp under src/cli/ but main.cpp is part of the static
# library rtmba_cli_lib (the registry, the trials, the output), which the tests link too;
# main.cpp runs its built-in registry.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3.2 REQUIRED)

file(GLOB _rtmba_cli_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp")
list(REMOVE_ITEM _rtmba_cli_sources "${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cpp")
# The MuJoCo tasks (envs_mujoco.cpp) only with the MuJoCo component.
if(NOT RTMBA_WITH_MUJOCO)
  list(REMOVE_ITEM _rtmba_cli_sources "${CMAKE_CURRENT_SOURCE_DIR}/cli/envs_mujoco.cpp")
endif()
if(_rtmba_cli_sources)
  add_library(rtmba_cli_lib STATIC ${_rtmba_cli_sources})
  target_include_directories(rtmba_cli_lib PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(rtmba_cli_lib PUBLIC rtmba::rtmba CLI11::CLI11 nlohmann_json::nlohmann_json
                                      PRIVATE rtmba_warnings)
  if(RTMBA_WITH_MUJOCO)
    target_link_libraries(rtmba_cli_lib PUBLIC rtmba::mujoco)
    target_compile_definitions(rtmba_cli_lib PRIVATE RTMBA_HAVE_MUJOCO
      "RTMBA_MUJOCO_INSTALL_DATA_DIR=\"${CMAKE_INSTALL_FULL_DATADIR}/rtmba/mujoco\"")
  endif()
  add_executable(rtmba_cli cli/main.cpp)
  set_target_properties(rtmba_cli PROPERTIES OUTPUT_NAME rtmba RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}")
  target_link_libraries(rtmba_cli PRIVATE rtmba_cli_lib rtmba_warnings)
  if(RTMBA_INSTALL)
    install(TARGETS rtmba_cli RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
  endif()
endif()
