// SPDX-License-Identifier: MIT
// Adds the commit the benchmark was built from to Google Benchmark's context (the "context"
// object of --benchmark_format=json, the header of the console output): rtmba_commit and
// rtmba_dirty ("true" if the source tree had uncommitted changes). Linked into every micro
// benchmark by benchmarks/CMakeLists.txt; registered before main() runs the benchmarks.

#include <benchmark/benchmark.h>

#include <rtmba_build_info.hpp>

namespace {

const bool kContextAdded = [] {
  benchmark::AddCustomContext("rtmba_commit", rtmba::build_info::kCommit);
  benchmark::AddCustomContext("rtmba_dirty", rtmba::build_info::kDirty ? "true" : "false");
  return true;
}();

}  // namespace
