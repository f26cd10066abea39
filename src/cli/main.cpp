// SPDX-License-Identifier: MIT
// The `rtmba` command-line tool: the built-in registry run by run_main (cli/app.hpp).
#include "cli/app.hpp"
#include "cli/registry.hpp"

int main(int argc, char** argv) {
  return rtmba::cli::run_main(rtmba::cli::builtin_registry(), argc, argv);
}
