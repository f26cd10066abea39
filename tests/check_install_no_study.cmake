# SPDX-License-Identifier: MIT
# The install holds no part of the car study (research/): fails on a file under PREFIX whose name
# is one of the study's (car_study, car_optimum, rtmba_research, rtmba-car-*) or lies in a
# research/ folder, and on an installed header or docs/ page that links into the study (names
# car_study or research/). The top-level README.md is the repository's front page and is not
# checked here. Usage: cmake -DPREFIX=<install prefix> -P check_install_no_study.cmake
if(NOT PREFIX OR NOT IS_DIRECTORY "${PREFIX}")
  message(FATAL_ERROR "PREFIX is '${PREFIX}', expected the install prefix (a directory)")
endif()
file(GLOB_RECURSE _files LIST_DIRECTORIES false RELATIVE "${PREFIX}" "${PREFIX}/*")
list(LENGTH _files _count)
if(_count EQUAL 0)
  message(FATAL_ERROR "nothing is installed under ${PREFIX}")
endif()
set(_bad "")
foreach(_f IN LISTS _files)
  if(_f MATCHES "(car_study|car_optimum|rtmba_research|rtmba-car-|(^|/)research/)")
    list(APPEND _bad "${_f} (a study file)")
  elseif(_f MATCHES "\\.hpp$" OR _f MATCHES "(^|/)docs/[^/]*\\.md$")
    file(STRINGS "${PREFIX}/${_f}" _links REGEX "car_study|research/")
    if(_links)
      list(GET _links 0 _first)
      string(STRIP "${_first}" _first)
      list(APPEND _bad "${_f} (links into the study: ${_first})")
    endif()
  endif()
endforeach()
if(_bad)
  list(JOIN _bad "\n  " _msg)
  message(FATAL_ERROR "the install under ${PREFIX} holds the car study's files or links:\n  ${_msg}")
endif()
message(STATUS "no study file among the ${_count} files installed under ${PREFIX}")
