// SPDX-License-Identifier: MIT
// SIGINT and SIGTERM stop a run gracefully: the episode in progress is written as a partial
// record ("stopped": true), the files are complete (no torn line) and in place, one line on
// stderr, exit code 130 / 143; a second signal exits at once, leaving existing files as they were.
// The binary is started with fork/exec and signalled with kill(2) once its trace shows it is
// mid-episode.
#include <csignal>
#include <fstream>
#include <set>
#include <string>

#include <catch2/catch.hpp>

#include "cli/cli_child.hpp"
#include "cli/cli_helpers.hpp"
#include <unistd.h>

using rtmba::test::check_graceful_stop;
using rtmba::test::Child;
using rtmba::test::entries;
using rtmba::test::kThreadedRun;
using rtmba::test::read_file;
using rtmba::test::ScratchDir;

TEST_CASE(
    "cli signals: SIGINT / SIGTERM end a threaded run at the next step, partial episode "
    "written, files whole and in place, exit 130 / 143",
    "[cli]") {
  // The stop takes a tick (40 ms) to end the step in progress, then the agent's threads are
  // joined and the files renamed. This test also runs under the sanitizers, on a shared machine:
  // its bound says only that the run ends long before the episode would (25 ticks); the 100 ms
  // of a Release build are checked in cli_signal_slow_test.cpp.
  CHECK(check_graceful_stop(SIGINT, 130, "SIGINT") < 1.0);
  CHECK(check_graceful_stop(SIGTERM, 143, "SIGTERM") < 1.0);
}

TEST_CASE("cli signals: a second signal exits at once, leaving the existing files as they were",
          "[cli]") {
  ScratchDir dir("signal_twice");
  std::ofstream(dir.path() / "o.jsonl") << "earlier results\n";
  std::ofstream(dir.path() / "t.jsonl") << "earlier trace\n";
  Child run(dir.path(), kThreadedRun);
  REQUIRE(run.wait_for_steps(5));
  // Both signals are pending when the process resumes: the second is handled while the first's
  // stop is still on its way (at least the rest of a 40 ms tick).
  REQUIRE(::kill(run.pid(), SIGSTOP) == 0);
  REQUIRE(::kill(run.pid(), SIGINT) == 0);
  REQUIRE(::kill(run.pid(), SIGTERM) == 0);
  REQUIRE(::kill(run.pid(), SIGCONT) == 0);
  const int exit_code = run.wait();
  const std::string err = read_file(dir.path() / "stderr.txt");
  CAPTURE(err);
  // The exit code is the first signal's; the message names the second. The kernel hands the
  // lower-numbered SIGINT out first, but two threads may race to handle them.
  const bool int_first = err.find("rtmba run: SIGTERM again: exiting at once") == 0;
  const bool term_first = err.find("rtmba run: SIGINT again: exiting at once") == 0;
  CHECK((int_first || term_first));
  CHECK(exit_code == (term_first ? 143 : 130));
  CHECK(std::count(err.begin(), err.end(), '\n') == 1);
  CHECK(read_file(dir.path() / "o.jsonl") == "earlier results\n");
  CHECK(read_file(dir.path() / "t.jsonl") == "earlier trace\n");
  CHECK(entries(dir.path()) ==
        std::set<std::string>{"o.jsonl", "t.jsonl", "stdout.txt", "stderr.txt"});
}
