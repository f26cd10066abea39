# Writes OUTPUT from TEMPLATE with the commit of SOURCE_DIR (`git rev-parse HEAD`) and whether
# its tree is dirty (`git status --porcelain` is not empty). Outside a git checkout, or without
# git, the commit is "unknown" and the tree counts as dirty (nothing vouches for it). Run with
# cmake -P by rtmba_build_info.cmake.
set(RTMBA_GIT_COMMIT "unknown")
set(RTMBA_GIT_DIRTY "true")
find_program(_git git)
if(_git)
  execute_process(COMMAND "${_git}" -C "${SOURCE_DIR}" rev-parse HEAD
    RESULT_VARIABLE _rc OUTPUT_VARIABLE _commit ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(_rc EQUAL 0)
    execute_process(COMMAND "${_git}" -C "${SOURCE_DIR}" status --porcelain
      RESULT_VARIABLE _rc OUTPUT_VARIABLE _status ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
    if(_rc EQUAL 0)
      set(RTMBA_GIT_COMMIT "${_commit}")
      if(_status STREQUAL "")
        set(RTMBA_GIT_DIRTY "false")
      endif()
    endif()
  endif()
endif()
configure_file("${TEMPLATE}" "${OUTPUT}" @ONLY)
