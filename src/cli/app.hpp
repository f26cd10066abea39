// SPDX-License-Identifier: MIT
#pragma once
// The `rtmba` command over a registry: main() is run_main(builtin_registry(), argc, argv), and a
// test can run the same code over a registry it extended.

#include <string>
#include <vector>

#include "cli/registry.hpp"

namespace rtmba::cli {

/// Parses `argv` (argv[0] is the program), runs the command and returns its exit code: 0 ok,
/// kExitUsage on bad input (nothing written), kExitFailure if the run failed.
int run_main(const Registry& registry, int argc, const char* const* argv);

/// The configuration `rtmba run <args>` runs, as run_main builds it (the options given, the
/// numbers parsed strictly, the preset applied), without running it.
/// @throws UsageError on bad input that the command line itself shows (validate() checks the
/// rest).
RunConfig parse_run_config(const Registry& registry, const std::vector<std::string>& args);

}  // namespace rtmba::cli
