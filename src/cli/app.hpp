// SPDX-License-Identifier: MIT
#pragma once
// The `rtmba` command over a registry: main() is run_main(builtin_registry(), argc, argv), and a
// test can run the same code over a registry it extended.

#include "cli/registry.hpp"

namespace rtmba::cli {

/// Parses `argv` (argv[0] is the program), runs the command and returns its exit code: 0 ok,
/// kExitUsage on bad input (nothing written), kExitFailure if the run failed.
int run_main(const Registry& registry, int argc, const char* const* argv);

}  // namespace rtmba::cli
