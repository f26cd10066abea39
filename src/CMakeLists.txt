# The `rtmba` command-line tool: every .cpp under src/cli/ is one part of it.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3.2 REQUIRED)

file(GLOB _rtmba_cli_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp")
if(_rtmba_cli_sources)
  add_executable(rtmba_cli ${_rtmba_cli_sources})
  set_target_properties(rtmba_cli PROPERTIES OUTPUT_NAME rtmba RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}")
  target_include_directories(rtmba_cli PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(rtmba_cli PRIVATE rtmba::rtmba rtmba_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
  if(RTMBA_INSTALL)
    install(TARGETS rtmba_cli RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
  endif()
endif()
