// SPDX-License-Identifier: MIT
// Branches of `rtmba` that cli_test.cpp does not reach: --version, a failing write (exit 1),
// refused --out "" and non-finite --initialvalue (exit 2), and the environment flags --lag,
// --delay N, --start-velocity/--target-velocity and the default stochastic Mountain Car, each
// checked by an effect that would vanish if the flag were ignored.

#include <cmath>
#include <filesystem>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <rtmba/version.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::CliResult;
using rtmba::test::read_json_lines;
using rtmba::test::read_lines;
using rtmba::test::ScratchDir;

namespace {

// The episode lines of a run's output (every line after the config line).
std::vector<nlohmann::json> episodes_of(const std::vector<nlohmann::json>& lines) {
  return {lines.begin() + 1, lines.end()};
}

}  // namespace

TEST_CASE("cli: --version prints the library version and exits 0", "[cli]") {
  ScratchDir dir("version");
  const CliResult r = dir.run("--version");
  CHECK(r.exit_code == 0);
  CHECK(r.out == std::string(rtmba::kVersion) + "\n");
  CHECK(r.err.empty());
}

TEST_CASE("cli: a run whose output cannot be written exits 1 naming the file", "[cli]") {
  // /dev/full opens for writing, and every write to it fails with ENOSPC: the failure comes
  // while the run writes, not when it opens the file (which would be the exit-2 usage path).
  REQUIRE(std::filesystem::exists("/dev/full"));
  ScratchDir dir("devfull");
  const CliResult r =
      dir.run("run --agent qlearner --env mcar --deterministic --episodes 1 --out /dev/full");
  CHECK(r.exit_code == 1);
  CAPTURE(r.err);
  CHECK(r.err.find("/dev/full") != std::string::npos);
  CHECK(r.out.empty());
}

TEST_CASE("cli: an empty --out is refused with exit 2 and writes nothing", "[cli]") {
  ScratchDir dir("emptyout");
  const CliResult r = check_usage_error(
      dir, "run --agent qlearner --env mcar --episodes 1 --out ''", "--out is empty");
  CHECK(r.out.empty());
  // Nothing but the helper's own capture files (already removed) was created.
  CHECK(std::filesystem::is_empty(dir.path()));
}

TEST_CASE("cli: a non-finite --initialvalue is refused with exit 2", "[cli]") {
  ScratchDir dir("initialvalue");
  for (const std::string v : {"nan", "inf", "-inf"}) {
    const CliResult r = check_usage_error(
        dir,
        "run --agent qlearner --env mcar --episodes 1 --initialvalue " + v + " --out refused.jsonl",
        "--initialvalue");
    CHECK(r.out.empty());
    CHECK_FALSE(std::filesystem::exists(dir.path() / "refused.jsonl"));
  }
  // A finite value runs (the check above is about finiteness, not about the option).
  const CliResult ok = dir.run(
      "run --agent qlearner --env mcar --deterministic --episodes 1 --initialvalue -5 "
      "--out ok.jsonl");
  CHECK(ok.exit_code == 0);
  const auto lines = read_json_lines(dir.path() / "ok.jsonl");
  REQUIRE(lines.size() == 2);
  CHECK(lines[0].at("initialvalue") == -5.0);
}

TEST_CASE("cli: --lag changes the PID's episodes on the car (the brake lags)", "[cli]") {
  // From 7 to 2 m/s the PID must brake; with the lag model the brake pedal follows its target
  // through a second-order response, so the car slows later and the same controller, the same
  // seed and the same target velocities give a different return.
  ScratchDir dir("lag");
  const std::string common = "run --agent pid --env car7to2 --clock lockstep --episodes 2 --seed 5";
  const CliResult lag = dir.run(common + " --lag --out lag.jsonl");
  const CliResult nolag = dir.run(common + " --out nolag.jsonl");
  const CliResult nolag2 = dir.run(common + " --nolag --out nolag2.jsonl");
  REQUIRE(lag.exit_code == 0);
  REQUIRE(nolag.exit_code == 0);
  REQUIRE(nolag2.exit_code == 0);
  const auto with = read_json_lines(dir.path() / "lag.jsonl");
  const auto without = read_json_lines(dir.path() / "nolag.jsonl");
  const auto without2 = read_json_lines(dir.path() / "nolag2.jsonl");
  REQUIRE(with.size() == 3);
  REQUIRE(without.size() == 3);
  REQUIRE(without2.size() == 3);
  CHECK(with[0].at("lag") == true);
  CHECK(with[0].at("settings").at("env").at("brake_lag") == true);
  CHECK(without[0].at("settings").at("env").at("brake_lag") == false);
  for (std::size_t i = 1; i < 3; ++i) {
    CAPTURE(i);
    // --nolag is the default: the same run, bit for bit.
    CHECK(without[i].at("return") == without2[i].at("return"));
    CHECK(with[i].at("return").get<double>() != without[i].at("return").get<double>());
  }
}

TEST_CASE("cli: --brake-position and --brake-velocity add the brake actuator to the car's state",
          "[cli]") {
  // The same episodes as without them (the PID ignores the fifth and sixth features), and a
  // learning agent runs on the longer state.
  ScratchDir dir("brake_position");
  const std::string pid = "run --agent pid --env carrandom --clock lockstep --lag --episodes 2";
  const CliResult with = dir.run(pid + " --brake-position --out with.jsonl");
  const CliResult without = dir.run(pid + " --out without.jsonl");
  const CliResult both = dir.run(pid + " --brake-position --brake-velocity --out both.jsonl");
  const std::string learn =
      "run --agent texplore --planner uct --rollouts 5 --env carrandom --lag --brake-position "
      "--episodes 1 --seed 3";
  const CliResult learner = dir.run(learn + " --hz 2 --out texplore.jsonl");
  const CliResult learner6 = dir.run(learn + " --hz 3 --brake-velocity --out texplore6.jsonl");
  REQUIRE(with.exit_code == 0);
  REQUIRE(without.exit_code == 0);
  REQUIRE(both.exit_code == 0);
  REQUIRE(learner.exit_code == 0);
  REQUIRE(learner6.exit_code == 0);
  const auto a = read_json_lines(dir.path() / "with.jsonl");
  const auto b = read_json_lines(dir.path() / "without.jsonl");
  const auto ab = read_json_lines(dir.path() / "both.jsonl");
  const auto c = read_json_lines(dir.path() / "texplore.jsonl");
  const auto c6 = read_json_lines(dir.path() / "texplore6.jsonl");
  REQUIRE(a.size() == 3);
  REQUIRE(b.size() == 3);
  REQUIRE(ab.size() == 3);
  REQUIRE(c.size() == 2);
  REQUIRE(c6.size() == 2);
  CHECK(a[0].at("brake_position") == true);
  CHECK(a[0].at("brake_velocity") == false);
  CHECK(b[0].at("brake_position") == false);
  CHECK(ab[0].at("brake_velocity") == true);
  CHECK(a[0].at("settings").at("env").at("observe_brake_position") == true);
  CHECK(ab[0].at("settings").at("env").at("observe_brake_velocity") == true);
  CHECK(c[0].at("settings").at("env").at("observe_brake_position") == true);
  CHECK(c[0].at("settings").at("agent").at("state_space").size() == 5);
  CHECK(c6[0].at("settings").at("agent").at("state_space").size() == 6);
  for (std::size_t i = 1; i < 3; ++i) {
    CAPTURE(i);
    CHECK(a[i].at("return") == b[i].at("return"));
    CHECK(ab[i].at("return") == b[i].at("return"));
  }
  CHECK(c[1].at("steps") == 20);
  CHECK(c6[1].at("steps") == 30);
  check_usage_error(dir, "run --agent qlearner --env mcar --brake-position --episodes 1",
                    "--brake-position");
  // Given off, it is refused where it does not apply, as given on.
  check_usage_error(dir, "run --agent qlearner --env mcar --brake-position=false --episodes 1",
                    "--brake-position applies only to");
  check_usage_error(dir, pid + " --brake-velocity", "--brake-velocity needs --brake-position");
  check_usage_error(dir, pid + " --brake-position --brake-velocity --hz 2",
                    "--brake-velocity needs --hz >= 3, got 2");
}

TEST_CASE("cli: --delay N observes the state N steps late", "[cli]") {
  // Deterministic Mountain Car starts at (0, 0). Without a delay the first step moves the car
  // (v' = 0.001 (a - 1) - 0.0025 cos(0) is nonzero for every action a), so the first observed
  // next state is not (0, 0). With --delay 3 the environment reports the state 3 steps old, its
  // history filled with the start: the first 3 observed next states are exactly (0, 0), the 4th
  // is not.
  ScratchDir dir("delay");
  const std::string common =
      "run --agent qlearner --env mcar --deterministic --episodes 1 --seed 2 --out o.jsonl";
  const nlohmann::json start = nlohmann::json::array({0.0, 0.0});

  const CliResult plain = dir.run(common + " --trace plain.jsonl");
  REQUIRE(plain.exit_code == 0);
  const auto p = read_json_lines(dir.path() / "plain.jsonl");
  REQUIRE(p.size() >= 4);
  CHECK(p[0].at("state") == start);
  CHECK(p[0].at("next_state") != start);

  const CliResult delayed = dir.run(common + " --delay 3 --trace delayed.jsonl");
  REQUIRE(delayed.exit_code == 0);
  CHECK(read_json_lines(dir.path() / "o.jsonl")[0].at("delay") == 3);
  const auto d = read_json_lines(dir.path() / "delayed.jsonl");
  REQUIRE(d.size() >= 4);
  for (std::size_t i = 0; i < 3; ++i) {
    CAPTURE(i);
    CHECK(d[i].at("next_state") == start);
  }
  CHECK(d[3].at("next_state") != start);
}

TEST_CASE("cli: Mountain Car is stochastic unless --deterministic is given", "[cli]") {
  // The stochastic task (the default) starts each episode at a random state; the deterministic
  // one at (0, 0). Same agent, same seed.
  ScratchDir dir("stochastic");
  const std::string common = "run --agent qlearner --env mcar --episodes 3 --seed 3";
  const nlohmann::json start = nlohmann::json::array({0.0, 0.0});

  REQUIRE(dir.run(common + " --out s.jsonl --trace s_trace.jsonl").exit_code == 0);
  REQUIRE(dir.run(common + " --deterministic --out d.jsonl --trace d_trace.jsonl").exit_code == 0);
  REQUIRE(dir.run(common + " --stochastic --out s2.jsonl --trace s2_trace.jsonl").exit_code == 0);
  const auto s = read_json_lines(dir.path() / "s.jsonl");
  const auto d = read_json_lines(dir.path() / "d.jsonl");
  const auto s2 = read_json_lines(dir.path() / "s2.jsonl");
  CHECK(s[0].at("stochastic") == true);
  CHECK(d[0].at("stochastic") == false);

  // First state of each episode, from the traces.
  const auto starts = [](const std::vector<nlohmann::json>& trace) {
    std::vector<nlohmann::json> out;
    for (const auto& step : trace) {
      if (step.at("step") == 0) {
        out.push_back(step.at("state"));
      }
    }
    return out;
  };
  const auto s_starts = starts(read_json_lines(dir.path() / "s_trace.jsonl"));
  const auto d_starts = starts(read_json_lines(dir.path() / "d_trace.jsonl"));
  REQUIRE(s_starts.size() == 3);
  REQUIRE(d_starts.size() == 3);
  for (std::size_t e = 0; e < 3; ++e) {
    CAPTURE(e);
    CHECK(d_starts[e] == start);
    CHECK(s_starts[e] != start);
  }
  CHECK(s_starts[0] != s_starts[1]);
  CHECK(s_starts[1] != s_starts[2]);

  // The default is --stochastic: the same run, bit for bit.
  const auto se = episodes_of(s);
  const auto s2e = episodes_of(s2);
  REQUIRE(se.size() == 3);
  REQUIRE(s2e.size() == 3);
  for (std::size_t e = 0; e < 3; ++e) {
    CHECK(se[e].at("return") == s2e[e].at("return"));
    CHECK(se[e].at("steps") == s2e[e].at("steps"));
  }
}

TEST_CASE("cli: --start-velocity and --target-velocity set the car's velocities", "[cli]") {
  // The paper's physical-car run in simulation: 2 -> 5 m/s with brake lag, here with the PID.
  ScratchDir dir("velocities");
  const CliResult r = dir.run(
      "run --agent pid --env car2to7 --start-velocity 2 --target-velocity 5 --lag --clock lockstep "
      "--episodes 2 "
      "--seed 3 --out v.jsonl --trace v_trace.jsonl");
  REQUIRE(r.exit_code == 0);
  const auto lines = read_json_lines(dir.path() / "v.jsonl");
  REQUIRE(lines.size() == 3);
  CHECK(lines[0].at("start_velocity") == 2.0);
  CHECK(lines[0].at("target_velocity") == 5.0);
  CHECK(lines[0].at("lag") == true);
  CHECK(lines[0].at("settings").at("env").at("start_velocity") == 2.0);
  CHECK(lines[0].at("settings").at("env").at("target_velocity") == 5.0);
  const auto trace = read_json_lines(dir.path() / "v_trace.jsonl");
  REQUIRE(trace.size() == 400);
  for (const auto& step : trace) {
    CAPTURE(step.dump());
    CHECK(step.at("state")[0] == 5.0);
    if (step.at("step") == 0) {
      CHECK(step.at("state")[1] == 2.0);
    }
    // The PID reaches the new target: within 0.5 m/s over the last 5 s of each episode.
    if (step.at("step").get<int>() >= 100) {
      CHECK(std::abs(step.at("next_state")[1].get<double>() - 5.0) < 0.5);
    }
  }

  // carrandom with the target fixed (a non-integer one): the starts stay random.
  const CliResult rnd = dir.run(
      "run --agent pid --env carrandom --target-velocity 5.5 --clock lockstep --episodes 6 --seed "
      "3 "
      "--out r.jsonl --trace r_trace.jsonl");
  REQUIRE(rnd.exit_code == 0);
  const auto rlines = read_json_lines(dir.path() / "r.jsonl");
  REQUIRE(rlines.size() == 7);
  CHECK(rlines[0].at("start_velocity").is_null());
  CHECK(rlines[0].at("target_velocity") == 5.5);
  CHECK(rlines[0].at("settings").at("env").at("start_velocity").is_null());
  CHECK(rlines[0].at("settings").at("env").at("target_velocity") == 5.5);
  std::set<double> starts;
  for (const auto& step : read_json_lines(dir.path() / "r_trace.jsonl")) {
    CHECK(step.at("state")[0] == 5.5);
    if (step.at("step") == 0) {
      starts.insert(step.at("state")[1].get<double>());
    }
  }
  CHECK(starts.size() > 1);

  // Without the options the config line records the task's own velocities (null where drawn).
  for (const auto& [env, start, target] :
       std::vector<std::tuple<std::string, nlohmann::json, nlohmann::json>>{
           {"car2to7", 2.0, 7.0}, {"car7to2", 7.0, 2.0}, {"carrandom", nullptr, nullptr}}) {
    CAPTURE(env);
    const std::string out = env + ".jsonl";
    REQUIRE(dir.run("run --agent pid --clock lockstep --env " + env + " --episodes 1 --out " + out)
                .exit_code == 0);
    const auto config = read_json_lines(dir.path() / out)[0];
    CHECK(config.at("start_velocity") == start);
    CHECK(config.at("target_velocity") == target);
    CHECK(config.at("settings").at("env").at("start_velocity") == start);
    CHECK(config.at("settings").at("env").at("target_velocity") == target);
  }
}
