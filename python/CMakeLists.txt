# The Python module `rtmba` (pybind11): the registry of the rtmba command (rtmba_cli_lib) bound
# for Python. Built into <build>/python/package/, installed to RTMBA_PYTHON_INSTALL_DIR under the
# prefix; its pytest suite (python/tests/) runs through ctest.
pybind11_add_module(rtmba_python MODULE NO_EXTRAS src/module.cpp)
set_target_properties(rtmba_python PROPERTIES
  OUTPUT_NAME rtmba
  LIBRARY_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/package")
target_include_directories(rtmba_python PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(rtmba_python PRIVATE rtmba_cli_lib rtmba_warnings)

# Where the prefix's Python looks for modules: Debian's lib/python3.X/dist-packages (on the
# interpreter's path under /usr and /usr/local), else the interpreter's own site-packages layout.
if(NOT RTMBA_PYTHON_INSTALL_DIR)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c
      "import sys, sysconfig; d = 'lib/python%d.%d/dist-packages' % sys.version_info[:2]; print(d if any(p.endswith(d) for p in sys.path) else sysconfig.get_path('platlib', 'posix_prefix', vars={'platbase': '.', 'base': '.'})[2:])"
    OUTPUT_VARIABLE _rtmba_python_dir OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
  set(RTMBA_PYTHON_INSTALL_DIR "${_rtmba_python_dir}" CACHE STRING
    "Where `cmake --install` puts the Python module, relative to the prefix")
endif()
if(RTMBA_INSTALL)
  install(TARGETS rtmba_python LIBRARY DESTINATION "${RTMBA_PYTHON_INSTALL_DIR}")
endif()

if(RTMBA_BUILD_TESTS)
  # The suite against the built module; the test that learns against a wall clock is labelled
  # python-slow (the Release run only, as the other slow tests).
  set(_rtmba_pytest
    "${CMAKE_COMMAND}" -E env "PYTHONPATH=$<TARGET_FILE_DIR:rtmba_python>"
      "RTMBA_CLI=$<TARGET_FILE:rtmba_cli>"
      "${Python_EXECUTABLE}" -m pytest -q -p no:cacheprovider "${CMAKE_CURRENT_SOURCE_DIR}/tests")
  add_test(NAME python:tests COMMAND ${_rtmba_pytest} -m "not slow")
  set_tests_properties(python:tests PROPERTIES LABELS python TIMEOUT 120)
  add_test(NAME python:slow COMMAND ${_rtmba_pytest} -m slow)
  set_tests_properties(python:slow PROPERTIES LABELS python-slow TIMEOUT 120 RUN_SERIAL TRUE)
  if(RTMBA_INSTALL)
    # The module imports from an install (tests/CMakeLists.txt's package:install, into <build>/pkg).
    add_test(NAME python:install
      COMMAND "${CMAKE_COMMAND}" -E env "PYTHONPATH=${PROJECT_BINARY_DIR}/pkg/${RTMBA_PYTHON_INSTALL_DIR}"
        "${Python_EXECUTABLE}" -c
        "import rtmba, sys; assert rtmba.__file__.startswith(sys.argv[1]), rtmba.__file__; a = rtmba.make_agent('qlearner', rtmba.make_env('mcar')); print(rtmba.__version__, rtmba.__file__, a)"
        "${PROJECT_BINARY_DIR}/pkg/")
    set_tests_properties(python:install PROPERTIES FIXTURES_REQUIRED rtmba_pkg LABELS package)
  endif()
endif()
