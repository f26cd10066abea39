// SPDX-License-Identifier: MIT
// The crash test of `rtmba run --checkpoint-every 1` (docs/checkpoints.md#crash-safety): 50 times
// a run resumes from the checkpoint, overwrites it after every episode and is SIGKILLed at a
// random moment (seeded); every time the file on disk is a whole checkpoint that loads, never
// older than the one before. The temporary files a kill leaves behind do not stop later saves.
#include <chrono>
#include <csignal>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_child.hpp"
#include "cli/cli_helpers.hpp"

using rtmba::test::Child;
using rtmba::test::ScratchDir;
namespace fs = std::filesystem;

TEST_CASE(
    "cli checkpoint crash: 50 SIGKILLs at random moments of --checkpoint-every 1, each "
    "leaves a checkpoint that loads",
    "[cli]") {
  const ScratchDir dir("ckpt_crash");
  // 20-step episodes of the car at 2 Hz: the run spends most of its time writing checkpoints,
  // so kills land in the middle of writes as well as between them. Dyna's memory grows with
  // every step, so the checkpoint grows too (a small grid keeps its Q-table small).
  const std::vector<std::string> agent{"--agent", "dyna",     "--k",       "10",   "--nstates",
                                       "4",       "--env",    "carrandom", "--hz", "2",
                                       "--clock", "lockstep", "--seed",    "9"};
  std::string opts;
  for (const std::string& a : agent) {
    opts += " " + a;
  }
  REQUIRE(dir.run("run" + opts + " --episodes 1 --out o.jsonl --save crash.ckpt").exit_code == 0);
  // A stale temporary file of another process beside the checkpoint.
  std::ofstream(dir.path() / "crash.ckpt.tmp.1") << "stale";
  std::mt19937_64 rng(20261215);
  std::uniform_int_distribution<int> delay_ms(0, 250);
  std::int64_t last = 1;
  int killed_in_run = 0;
  for (int i = 0; i < 50; ++i) {
    CAPTURE(i);
    std::vector<std::string> args{"run"};
    args.insert(args.end(), agent.begin(), agent.end());
    for (const char* a : {"--episodes", "1000000", "--out", "o.jsonl", "--load", "crash.ckpt",
                          "--save", "crash.ckpt", "--checkpoint-every", "1"}) {
      args.emplace_back(a);
    }
    Child child(dir.path(), args);
    // A random moment to crash at, not a synchronisation: any moment must leave a whole file.
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    REQUIRE(::kill(child.pid(), SIGKILL) == 0);
    REQUIRE(child.wait() == -1);  // killed, not ended (a refused --load would exit 2)
    const auto info = dir.run("checkpoint-info crash.ckpt");
    CAPTURE(info.err);
    REQUIRE(info.exit_code == 0);
    const std::int64_t episodes = nlohmann::json::parse(info.out).at("episodes");
    CHECK(episodes >= last);
    killed_in_run += episodes > last ? 1 : 0;
    last = episodes;
  }
  // Many kills came after the run had saved at least once more (the moments span 0-250 ms; a
  // run saves every few milliseconds once it has loaded).
  CHECK(killed_in_run >= 10);
  // The file loads into an agent and the run goes on, saving over the temporaries left behind.
  const auto resumed =
      dir.run("run" + opts + " --episodes 1 --out o.jsonl --load crash.ckpt --save crash.ckpt");
  CAPTURE(resumed.err);
  REQUIRE(resumed.exit_code == 0);
  const auto info = dir.run("checkpoint-info crash.ckpt");
  REQUIRE(info.exit_code == 0);
  CHECK(nlohmann::json::parse(info.out).at("episodes") == last + 1);
}
