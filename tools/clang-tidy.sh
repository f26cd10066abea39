#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Runs clang-tidy (the checks of .clang-tidy) over the library and the programs, and fails on any
# finding. The headers of include/ are checked through a build's one-header translation units
# (BUILD_DIR/headers_compile/*.cpp, one per public header, each including it alone), the
# programs through their own sources (src/, tools/, research/tools/).
#
# Usage: tools/clang-tidy.sh [BUILD_DIR] [-j N] [PATH_REGEX...]
#   BUILD_DIR   a configured build with compile_commands.json (default build/debug; make one with
#               `cmake --preset debug`; CI passes build/asan; the programs' generated header
#               rtmba_build_info.hpp exists once rtmba_cli has been built)
#   -j N        run N clang-tidy processes at once (default: the number of cores)
#   PATH_REGEX  check only the translation units whose path matches one of these (default: all)
set -euo pipefail
cd "$(dirname "$0")/.."

build=build/debug
jobs=$(nproc)
filters=()
while [ $# -gt 0 ]; do
  case "$1" in
    -j) jobs="$2"; shift 2 ;;
    -j*) jobs="${1#-j}"; shift ;;
    -h|--help) sed -n '3,12p' "$0"; exit 0 ;;
    *) if [ -d "$1" ] && [ ${#filters[@]} -eq 0 ] && [ "$build" = build/debug ]; then build="$1"
       else filters+=("$1"); fi; shift ;;
  esac
done

db="$build/compile_commands.json"
if [ ! -f "$db" ]; then
  echo "clang-tidy.sh: $db not found; run 'cmake --preset debug' first" >&2
  exit 2
fi
tidy=$(command -v clang-tidy-14 || command -v clang-tidy || true)
if [ -z "$tidy" ]; then
  echo "clang-tidy.sh: clang-tidy not found (apt-get install clang-tidy)" >&2
  exit 2
fi

root=$(pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# clang-tidy parses with clang: drop the g++-only flags of the build from a copy of the database.
mapfile -t units < <(python3 - "$db" "$root" "$work" "${filters[@]+"${filters[@]}"}" <<'PY'
import json, os, re, shlex, sys
db, root, work, filters = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
gcc_only = re.compile(r"^-(fconcepts-diagnostics-depth=.*|Wno-maybe-uninitialized|Wmaybe-uninitialized)$")
entries = json.load(open(db))
for entry in entries:
    args = entry.pop("arguments", None) or shlex.split(entry.pop("command"))
    entry["arguments"] = [a for a in args if not gcc_only.match(a)]
json.dump(entries, open(os.path.join(work, "compile_commands.json"), "w"))
seen = set()
for entry in entries:
    path = os.path.normpath(os.path.join(entry["directory"], entry["file"]))
    rel = os.path.relpath(path, root)
    mine = ("/headers_compile/" in path or rel.startswith("src/") or
            (rel.startswith(("tools/", "research/tools/")) and rel.endswith(".cpp")))
    if not mine or path in seen:
        continue
    if filters and not any(re.search(f, rel) for f in filters):
        continue
    seen.add(path)
    print(path)
PY
)
if [ ${#units[@]} -eq 0 ]; then
  echo "clang-tidy.sh: no translation unit matches" >&2
  exit 2
fi
echo "clang-tidy.sh: $($tidy --version | sed -n 's/.*version \([0-9.]*\).*/\1/p' | head -1) on ${#units[@]} translation units, $jobs at a time"

log="$work/log"
status=0
printf '%s\n' "${units[@]}" |
  xargs -P "$jobs" -I{} sh -c '"$1" --quiet -p "$2" "$3" 2>&1 || echo "clang-tidy.sh: failed on $3"' \
    _ "$tidy" "$work" {} >"$log" || status=$?

# A header's findings repeat in every unit that includes it: print each once.
# Driver errors (an unknown flag, a file that does not parse) have no position: keep them too.
findings=$(grep -E '^([^ ]+:[0-9]+:[0-9]+: )?(warning|error):' "$log" | sort -u || true)
failures=$(grep -E '^clang-tidy.sh: failed on' "$log" || true)
if [ -n "$findings" ]; then
  printf '%s\n' "$findings" | sed "s|^$root/||"
  echo
  echo "by check:"
  printf '%s\n' "$findings" | grep -oE '\[[a-z0-9.,-]+\]$' | sort | uniq -c | sort -rn
fi
if [ -n "$findings" ] || [ -n "$failures" ] || [ "$status" -ne 0 ]; then
  if [ -z "$findings" ] && [ -n "$failures" ]; then printf '%s\n' "$failures"; fi
  echo "clang-tidy.sh: $(printf '%s' "$findings" | grep -c . || true) distinct findings" >&2
  exit 1
fi
echo "clang-tidy.sh: no findings"
