# Helper programs: tools/<name>.cpp builds `rtmba-<name>` (underscores become dashes).
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3.2 REQUIRED)

file(GLOB _rtmba_tool_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
foreach(_src IN LISTS _rtmba_tool_sources)
  get_filename_component(_stem "${_src}" NAME_WE)
  string(REPLACE "_" "-" _exe "rtmba-${_stem}")
  add_executable(${_exe} "${_src}")
  set_target_properties(${_exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}")
  target_link_libraries(${_exe} PRIVATE rtmba::rtmba rtmba_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
  # The commit and dirty flag their result files record.
  target_link_libraries(${_exe} PRIVATE rtmba_build_info)
endforeach()
