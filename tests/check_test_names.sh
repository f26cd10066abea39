#!/usr/bin/env sh
# SPDX-License-Identifier: MIT
# Fails if a Catch test name has '[', ']' or ';': ctest's test discovery keeps its names in a CMake
# list, where ';' splits a name and an unbalanced bracket swallows the names after it, so such a
# test (and those it swallows) would never run, unnoticed.
# Usage: check_test_names.sh TEST_PROGRAM... (programs that are not built are skipped)
status=0
for exe in "$@"; do
  [ -x "$exe" ] || continue
  bad=$("$exe" --list-test-names-only | grep '[][;]')
  if [ -n "$bad" ]; then
    echo "$(basename "$exe"): test names with '[', ']' or ';' (ctest cannot run them):"
    echo "$bad"
    status=1
  fi
done
[ $status -eq 0 ] && echo "test names ok"
exit $status
