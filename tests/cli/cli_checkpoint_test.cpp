// SPDX-License-Identifier: MIT
// `rtmba run --save / --checkpoint-every / --load` (docs/checkpoints.md#rtmba-run): a run saved
// after 10 episodes and resumed in a new process for 10 more writes the episode lines of an
// uninterrupted 20-episode run; a checkpoint of another run, a corrupt one or an agent that cannot
// be checkpointed is refused with exit 2 and nothing written; --checkpoint-every leaves a
// loadable checkpoint after each N-th episode (checked by SIGKILLing the run), and a SIGTERM'ed
// run leaves one of the stopped run.
#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_child.hpp"
#include "cli/cli_helpers.hpp"

using rtmba::test::Child;
using rtmba::test::entries;
using rtmba::test::read_file;
using rtmba::test::read_json_lines;
using rtmba::test::ScratchDir;
namespace fs = std::filesystem;

namespace {

// An episode line without wall times: what an exact resume must reproduce.
nlohmann::json reproducible(const nlohmann::json& line) {
  nlohmann::json out;
  for (const char* k : {"trial", "episode", "return", "steps", "terminal", "stopped",
                        "deadline_misses", "held_steps", "late_answers", "clock_overruns"}) {
    out[k] = line.at(k);
  }
  for (const auto& [k, v] : line.at("stats").items()) {
    if (k.find("seconds") == std::string::npos) {
      out["stats"][k] = v;
    }
  }
  return out;
}

// The episode lines of a JSON-lines output, reproducible parts only.
std::vector<nlohmann::json> episodes_of(const fs::path& file) {
  std::vector<nlohmann::json> out;
  for (const nlohmann::json& j : read_json_lines(file)) {
    if (j.at("type") == "episode") {
      out.push_back(reproducible(j));
    }
  }
  return out;
}

// Runs `args` for 20 episodes at once, and for 10 + 10 with --save / --load in two processes;
// requires the same episode lines.
void check_exact_resume(const std::string& name, const std::string& args) {
  CAPTURE(name, args);
  const ScratchDir dir("ckpt_resume_" + name);
  const auto whole = dir.run(args + " --episodes 20 --out whole.jsonl");
  REQUIRE(whole.exit_code == 0);
  const auto first = dir.run(args + " --episodes 10 --out first.jsonl --save run.ckpt");
  CAPTURE(first.err);
  REQUIRE(first.exit_code == 0);
  const auto second = dir.run(args + " --episodes 10 --out second.jsonl --load run.ckpt");
  CAPTURE(second.err);
  REQUIRE(second.exit_code == 0);
  const std::vector<nlohmann::json> expected = episodes_of(dir.path() / "whole.jsonl");
  std::vector<nlohmann::json> resumed = episodes_of(dir.path() / "first.jsonl");
  const std::vector<nlohmann::json> rest = episodes_of(dir.path() / "second.jsonl");
  resumed.insert(resumed.end(), rest.begin(), rest.end());
  REQUIRE(expected.size() == 20);
  REQUIRE(resumed.size() == 20);
  for (std::size_t i = 0; i < expected.size(); ++i) {
    CAPTURE(i);
    CHECK(resumed[i].dump() == expected[i].dump());
  }
  // The config line records where the second half came from.
  const nlohmann::json config = read_json_lines(dir.path() / "second.jsonl").at(0);
  CHECK(config.at("loaded_from").at("path") == "run.ckpt");
  CHECK(config.at("loaded_from").at("episodes") == 10);
  CHECK(config.at("loaded_from").at("crc32").is_number_unsigned());
  CHECK(read_json_lines(dir.path() / "first.jsonl").at(0).at("loaded_from").is_null());
  CHECK(read_json_lines(dir.path() / "first.jsonl").at(0).at("save") == "run.ckpt");
}

nlohmann::json info_of(const ScratchDir& dir, const std::string& file) {
  const auto info = dir.run("checkpoint-info " + file);
  CAPTURE(info.err);
  REQUIRE(info.exit_code == 0);
  return nlohmann::json::parse(info.out);
}

}  // namespace

// Sequential agents with an iteration budget (or none: value iteration, Q-learning, Dyna) on the
// stochastic tasks, whose generators the checkpoint carries too. The car at 2 Hz has 20-step
// episodes and small grids, so that each case takes about a second under the sanitizers.
const std::string kCar = " --env carrandom --hz 2 --clock lockstep";

TEST_CASE("cli checkpoint: forest + UCT, 10 episodes, --save, --load, 10 more = 20 at once",
          "[cli]") {
  check_exact_resume("forest_uct",
                     "run --agent texplore --planner uct --rollouts 2 --nmodels 1 "
                     "--nstates 4 --seed 3" +
                         kCar);
}

TEST_CASE("cli checkpoint: M5 model trees + UCT resume exactly", "[cli]") {
  check_exact_resume("m5_uct",
                     "run --agent texplore --model m5tree --planner uct --rollouts 2 --nmodels 2 "
                     "--nstates 4 --seed 3" +
                         kCar);
}

TEST_CASE("cli checkpoint: delayed UCT with its action history resumes exactly", "[cli]") {
  check_exact_resume("delayed_uct",
                     "run --agent texplore --planner delayed-uct --history 2 --rollouts 2 "
                     "--nmodels 1 --nstates 4 --seed 3" +
                         kCar);
}

TEST_CASE("cli checkpoint: forest + value iteration resumes exactly", "[cli]") {
  check_exact_resume("forest_vi",
                     "run --agent modelbased --nmodels 1 --nstates 3 --gamma 0.9 --seed 4" + kCar);
}

TEST_CASE("cli checkpoint: R-Max resumes exactly", "[cli]") {
  check_exact_resume("rmax", "run --agent rmax --nstates 4 --gamma 0.9 --seed 5" + kCar);
}

TEST_CASE("cli checkpoint: Q-learning resumes exactly (stochastic Mountain Car with a delay)",
          "[cli]") {
  check_exact_resume("qlearner", "run --agent qlearner --env mcar --delay 2 --seed 6");
}

TEST_CASE("cli checkpoint: Dyna resumes exactly", "[cli]") {
  check_exact_resume("dyna", "run --agent dyna --k 5 --nstates 4 --seed 7" + kCar);
}

TEST_CASE("cli checkpoint: a mismatched or corrupt --load exits 2 and writes nothing", "[cli]") {
  const ScratchDir dir("ckpt_mismatch");
  const std::string run = "run --agent qlearner --env mcar --episodes 2";
  REQUIRE(dir.run(run + " --seed 1 --out first.jsonl --save q.ckpt").exit_code == 0);
  const auto refused = [&](const std::string& args, const std::string& message) {
    const std::set<std::string> before = entries(dir.path());
    const auto r = check_usage_error(dir, args + " --out o.jsonl", message);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(entries(dir.path()) == before);  // no output file, no temporary
  };
  // Another seed, setting, environment or agent family: the first field that differs.
  refused(run + " --seed 2 --load q.ckpt", "seed is 1 in the checkpoint but 2 in this run");
  refused(run + " --seed 1 --alpha 0.5 --load q.ckpt",
          "alpha is 0.3 in the checkpoint but 0.5 in this run");
  refused(run + " --seed 1 --deterministic --load q.ckpt",
          "stochastic is true in the checkpoint but false");
  refused("run --agent dyna --env mcar --episodes 2 --seed 1 --load q.ckpt",
          "agent is \"qlearner\" in the checkpoint but \"dyna\" in this run");
  refused("run --agent qlearner --env car2to7 --clock lockstep --episodes 2 --seed 1 --load q.ckpt",
          "env is \"mcar\" in the checkpoint but \"car2to7\" in this run");
  // Not a checkpoint, a truncated one, a flipped bit, a missing file.
  std::ofstream(dir.path() / "junk.ckpt") << "not a checkpoint\n";
  refused(run + " --seed 1 --load junk.ckpt", "--load junk.ckpt: not an rtmba run checkpoint");
  const std::string bytes = read_file(dir.path() / "q.ckpt");
  std::ofstream(dir.path() / "cut.ckpt", std::ios::binary) << bytes.substr(0, bytes.size() - 100);
  refused(run + " --seed 1 --load cut.ckpt", "(truncated or padded file)");
  std::string flipped = bytes;
  flipped[flipped.size() / 2] = static_cast<char>(flipped[flipped.size() / 2] ^ 0x10);
  std::ofstream(dir.path() / "flip.ckpt", std::ios::binary) << flipped;
  refused(run + " --seed 1 --load flip.ckpt", "(corrupt file)");
  refused(run + " --seed 1 --load missing.ckpt", "--load missing.ckpt: cannot open 'missing.ckpt'");
  for (const char* f : {"junk.ckpt", "cut.ckpt", "flip.ckpt"}) {
    const auto info = dir.run(std::string("checkpoint-info ") + f);
    CHECK(info.exit_code == 2);
    CHECK(info.out.empty());
  }
}

TEST_CASE("cli checkpoint: agents that cannot be checkpointed and bad checkpoint options exit 2",
          "[cli]") {
  const ScratchDir dir("ckpt_usage");
  const auto refused = [&](const std::string& args, const std::string& message) {
    check_usage_error(dir, args + " --out o.jsonl", message);
    CHECK(entries(dir.path()).empty());
  };
  refused("run --agent pid --env car2to7 --episodes 1 --save p.ckpt",
          "--save: --agent pid (PidController) cannot be checkpointed");
  refused("run --agent qlearner --env mcar --episodes 1 --checkpoint-every 2",
          "--checkpoint-every 2 needs --save FILE");
  refused("run --agent qlearner --env mcar --episodes 1 --save q.ckpt --checkpoint-every 0",
          "--checkpoint-every is 0, expected a value in [1, 1000000]");
  refused("run --agent qlearner --env mcar --episodes 1 --trials 2 --save q.ckpt",
          "--save checkpoints a run of one trial, got --trials 2, expected --trials 1");
  refused("run --agent qlearner --env mcar --episodes 1 --save -", "--save is '-'");
  refused("run --agent qlearner --env mcar --episodes 1 --save o.jsonl",
          "--save o.jsonl is the same file as --out o.jsonl");
}

TEST_CASE(
    "cli checkpoint: --checkpoint-every N leaves a loadable checkpoint after each N-th "
    "episode, and resumed it goes on as the uninterrupted run",
    "[cli]") {
  const ScratchDir dir("ckpt_every");
  const std::vector<std::string> args{
      "run", "--agent", "qlearner", "--env",      "mcar",       "--seed",
      "2",   "--out",   "o.jsonl",  "--save",     "every.ckpt", "--checkpoint-every",
      "2",   "--trace", "t.jsonl",  "--episodes", "1000000"};
  Child child(dir.path(), args);
  // Once the trace shows a step of episode 4, the checkpoint after episode 4 (episodes 0-3) is
  // on disk: it is written before the next episode starts. SIGKILL: no graceful end.
  const auto seen_episode = [&](int episode) {
    const std::string needle = "\"episode\":" + std::to_string(episode) + ",";
    for (int polls = 0; polls < 30000; ++polls) {
      if (read_file(child.trace_temp()).find(needle) != std::string::npos) {
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));  // polling, not synchronising
    }
    return false;
  };
  REQUIRE(seen_episode(4));
  REQUIRE(::kill(child.pid(), SIGKILL) == 0);
  CHECK(child.wait() == -1);
  const nlohmann::json info = info_of(dir, "every.ckpt");
  const std::int64_t done = info.at("episodes").get<std::int64_t>();
  CHECK(done >= 4);
  CHECK(done % 2 == 0);
  CHECK(info.at("agent").at("planner") == "QLearning");
  CHECK(info.at("environment") == "MountainCar");
  // The killed run's outputs were never put in place.
  CHECK_FALSE(fs::exists(dir.path() / "o.jsonl"));
  // Resumed for 3 episodes, it writes the uninterrupted run's episodes done .. done + 2.
  const std::string run = "run --agent qlearner --env mcar --seed 2";
  REQUIRE(
      dir.run(run + " --episodes " + std::to_string(done + 3) + " --out whole.jsonl").exit_code ==
      0);
  const auto resumed = dir.run(run + " --episodes 3 --out rest.jsonl --load every.ckpt");
  CAPTURE(resumed.err);
  REQUIRE(resumed.exit_code == 0);
  const std::vector<nlohmann::json> whole = episodes_of(dir.path() / "whole.jsonl");
  const std::vector<nlohmann::json> rest = episodes_of(dir.path() / "rest.jsonl");
  REQUIRE(rest.size() == 3);
  for (std::size_t i = 0; i < rest.size(); ++i) {
    CHECK(rest[i].at("episode") == done + static_cast<std::int64_t>(i));
    CHECK(rest[i].dump() == whole.at(static_cast<std::size_t>(done) + i).dump());
  }
}

TEST_CASE(
    "cli checkpoint: a run stopped by SIGTERM writes its checkpoint after the stopped episode",
    "[cli]") {
  const ScratchDir dir("ckpt_sigterm");
  // Paced at 1000 Hz, so that the run is still in its first episodes when signalled.
  const std::vector<std::string> args{"run",        "--agent", "qlearner",  "--env",    "mcar",
                                      "--clock",    "fixed",   "--actrate", "1000",     "--seed",
                                      "1",          "--out",   "o.jsonl",   "--trace",  "t.jsonl",
                                      "--episodes", "1000",    "--save",    "stop.ckpt"};
  Child child(dir.path(), args);
  REQUIRE(child.wait_for_steps(20));
  REQUIRE(::kill(child.pid(), SIGTERM) == 0);
  CHECK(child.wait() == 143);
  const std::string err = read_file(dir.path() / "stderr.txt");
  CAPTURE(err);
  const std::vector<nlohmann::json> lines = read_json_lines(dir.path() / "o.jsonl");
  REQUIRE(lines.size() >= 2);
  const auto written = static_cast<std::int64_t>(lines.size() - 1);
  CHECK(err.find("checkpoint of " + std::to_string(written) + " episodes in --save stop.ckpt") !=
        std::string::npos);
  CHECK(info_of(dir, "stop.ckpt").at("episodes") == written);
  CHECK(entries(dir.path()) ==
        std::set<std::string>{"o.jsonl", "t.jsonl", "stop.ckpt", "stdout.txt", "stderr.txt"});
  // It loads, and the resumed run numbers its episodes on from the stopped one.
  const auto resumed = dir.run(
      "run --agent qlearner --env mcar --clock fixed --actrate 1000 --seed 1 --episodes 1 "
      "--out rest.jsonl --load stop.ckpt");
  CAPTURE(resumed.err);
  REQUIRE(resumed.exit_code == 0);
  const std::vector<nlohmann::json> rest = read_json_lines(dir.path() / "rest.jsonl");
  REQUIRE(rest.size() == 2);
  CHECK(rest[1].at("episode") == written);
}
