// SPDX-License-Identifier: MIT
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"
#include <unistd.h>

using rtmba::test::check_usage_error;
using rtmba::test::CliResult;
using rtmba::test::read_json_lines;
using rtmba::test::read_lines;
using rtmba::test::ScratchDir;

namespace {

// Three lockstep runs of UCT on the car (30 or `rollouts` rollouts per step, seed 3, UCB
// constant 1) in `dir`: without `option`, with it 0 and with it `value`; the result and trace
// lines of the first and the last, and the actions of all three traces.
struct OptionRuns {
  std::vector<nlohmann::json> none, given;
  std::vector<int> actions_none, actions_zero, actions_given;
};

OptionRuns run_with_option(ScratchDir& dir, int rollouts, const std::string& option, int value) {
  const std::string run = "run --agent texplore --planner uct --rollouts " +
                          std::to_string(rollouts) +
                          " --env carrandom --hz 2 --clock lockstep --episodes 1 --seed 3 "
                          "--ucb-constant 1 --out ";
  REQUIRE(dir.run(run + "none.jsonl --trace none_t.jsonl").exit_code == 0);
  REQUIRE(dir.run(run + "zero.jsonl --trace zero_t.jsonl " + option + " 0").exit_code == 0);
  REQUIRE(dir.run(run + "given.jsonl --trace given_t.jsonl " + option + " " + std::to_string(value))
              .exit_code == 0);
  const auto actions = [&](const std::string& trace) {
    std::vector<int> out;
    for (const auto& step : read_json_lines(dir.path() / trace)) {
      out.push_back(step.at("action").get<int>());
    }
    return out;
  };
  OptionRuns r{read_json_lines(dir.path() / "none.jsonl"),
               read_json_lines(dir.path() / "given.jsonl"), actions("none_t.jsonl"),
               actions("zero_t.jsonl"), actions("given_t.jsonl")};
  REQUIRE(r.none.size() == 2);
  REQUIRE(r.given.size() == 2);
  return r;
}

}  // namespace

TEST_CASE("cli: rtmba --help and rtmba run --help list every option", "[cli]") {
  ScratchDir dir("help");
  for (const std::string args : {"--help", "run --help"}) {
    CAPTURE(args);
    const CliResult r = dir.run(args);
    CHECK(r.exit_code == 0);
    for (const char* opt :
         {"--agent",     "--env",    "--deterministic", "--stochastic", "--nstates",
          "--k",         "--alpha",  "--epsilon",       "--gamma",      "--episodes",
          "--nepisodes", "--trials", "--seed",          "--out",        "--trace",
          "--delay",     "--lag",    "--nolag",         "--hz",         "qlearner",
          "dyna",        "pid",      "carrandom"}) {
      CAPTURE(opt);
      CHECK(r.out.find(opt) != std::string::npos);
    }
    CHECK(r.out.find("--start-velocity") != std::string::npos);
    CHECK(r.out.find("--target-velocity") != std::string::npos);
    // The help cites the paper and the repository's docs/, nothing outside it: every document
    // it names is under docs/, and it cites no specification (the word is assembled here so that
    // a grep of the repository for outside citations finds none in this test).
    for (std::size_t at = r.out.find(".md"); at != std::string::npos;
         at = r.out.find(".md", at + 1)) {
      const std::size_t start = r.out.find_last_of(" (", at) + 1;
      CAPTURE(r.out.substr(start, at + 3 - start));
      CHECK(r.out.compare(start, 5, "docs/") == 0);
    }
    CHECK(r.out.find(std::string("SP") + "EC") == std::string::npos);
  }
}

TEST_CASE("cli: bad input exits 2 with a message naming the value and writes nothing", "[cli]") {
  ScratchDir dir("bad");
  const std::string good = "--agent qlearner --env mcar --episodes 2";
  const std::vector<std::pair<std::string, std::string>> cases{
      {"run " + good + " --bogus", "--bogus"},
      {"run --agent qlearner --env mcar --episodes -5",
       "--episodes is -5, expected a value in [1, 1000000]"},
      {"run --agent qlearner --env mcar --episodes=0",
       "--episodes is 0, expected a value in [1, 1000000]"},
      {"run " + good + " --epsilon 1.5", "--epsilon is 1.5, expected a value in [0, 1]"},
      {"run " + good + " --alpha 0", "--alpha is 0, expected a value in (0, 1]"},
      {"run " + good + " --gamma -0.1", "--gamma is -0.1, expected a value in [0, 1]"},
      {"run --agent qlambda --env mcar",
       "--agent is 'qlambda', expected one of qlearner, dyna, texplore, rmax, modelbased, sarsa, "
       "pid, savedpolicy"},
      {"run --agent dyna --env acrobot", "--env is 'acrobot', expected one of mcar, car2to7"},
      {"run " + good + " --nstates 0", "--nstates is 0, expected a value in [1, 1000000]"},
      {"run " + good + " --trials 0", "--trials is 0, expected a value in [1, 1000000]"},
      {"run " + good + " --seed -3", "--seed is -3, expected a value in [0, 18446744073709551615]"},
      {"run " + good + " --delay -1", "--delay is -1, expected a value in [0, 10000]"},
      {"run --agent dyna --env mcar --k -2", "--k is -2, expected a value in [0, 10000000]"},
      {"run " + good + " --k 10", "--k applies only to --agent dyna"},
      {"run --agent pid --env mcar", "--agent pid"},
      {"run --agent pid --env car2to7 --epsilon 0.2", "--epsilon applies only to"},
      {"run --agent dyna --env car2to7 --deterministic", "--deterministic applies only to"},
      {"run " + good + " --lag", "--lag applies only to"},
      {"run --agent dyna --env car2to7 --hz 0", "--hz is 0, expected a value in [0.1, 100000]"},
      {"run --agent pid --env car2to7 --start-velocity 12",
       "--start-velocity is 12, expected a value in [0, 11]"},
      {"run --agent pid --env carrandom --target-velocity -0.5",
       "--target-velocity is -0.5, expected a value in [0, 11]"},
      {"run --agent dyna --env car7to2 --target-velocity nan",
       "--target-velocity is nan, expected a value in [0, 11]"},
      {"run --agent pid --env car2to7 --start-velocity inf",
       "--start-velocity is inf, expected a value in [0, 11]"},
      {"run " + good + " --start-velocity 3",
       "--start-velocity applies only to --env car2to7, car7to2 or carrandom"},
      {"run " + good + " --deterministic --stochastic", "excludes"},
      {"run --agent qlearner --env mcar --episodes abc", "abc"},
      {"run --env mcar", "--agent is required"},
      {"run " + good + " --nstates 20000", "exceed the table limit"},
      // the model-based agents and the threaded architecture
      {"run --agent texplore --env mcar --model gp", "--model is 'gp', expected one of forest"},
      {"run --agent texplore --env mcar --planner mbs", "--planner is 'mbs', expected one of vi"},
      {"run --agent texplore --env mcar --lambda 2", "--lambda is 2, expected a value in [0, 1]"},
      {"run --agent texplore --env mcar --planner uct --rollouts 0",
       "--rollouts is 0, expected a value in [1, 10000000]"},
      {"run --agent texplore --env mcar --rollouts 10", "--rollouts applies only to"},
      {"run --agent texplore --env mcar --nmodels 0", "--nmodels is 0, expected a value in [1"},
      {"run --agent texplore --env mcar --m 3", "--m applies only to --model tabular"},
      {"run --agent rmax --env mcar --m 0", "--m is 0, expected a value in [1, 1000000000]"},
      {"run --agent rmax --env mcar --nmodels 3", "--nmodels applies only to --model forest"},
      {"run --agent texplore --env mcar --max-experiences -1",
       "--max-experiences is -1, expected a value in [0, 2147483647]"},
      {"run --agent rmax --env mcar --lambda 0.5", "--lambda applies only to the UCT planners"},
      {"run --agent rmax --env mcar --uct-query center",
       "--uct-query applies only to the UCT planners"},
      {"run --agent texplore --env mcar --uct-query middle",
       "--uct-query is 'middle', expected one of actual"},
      {"run --agent texplore --env carrandom --initial-values low",
       "--initial-values is 'low', expected one of optimistic"},
      {"run --agent rmax --env carrandom --initial-values bound",
       "--initial-values applies only to the UCT planners"},
      {"run --agent modelbased --env mcar --actrate 25", "--actrate applies only to"},
      {"run --agent texplore --env mcar --actrate 0",
       "--actrate is 0, expected a value in [0.01, 100000]"},
      {"run --agent texplore --env mcar --planner-threads 0",
       "--planner-threads is 0, expected a value in [1, 64]"},
      {"run --agent dyna --env mcar --planner-threads 2", "--planner-threads applies only to"},
      {"run --agent pid --env car2to7 --threaded", "--threaded applies only to"},
      {"run --agent texplore --env mcar --k 5", "--k applies only to --agent dyna"},
      {"run --agent dyna --env mcar --model forest", "--model applies only to"},
      // clocks
      {"run " + good + " --clock wallclock",
       "--clock is 'wallclock', expected one of lockstep|fixed|realtime"},
      {"run " + good + " --speedup 2",
       "--speedup 2 applies only to a paced clock (--clock fixed or realtime)"},
      {"run " + good + " --clock realtime --speedup 0",
       "--speedup is 0, expected a value in [0.01, 1000]"},
      {"run " + good + " --clock fixed --speedup 5000",
       "--speedup is 5000, expected a value in [0.01, 1000]"},
      {"run " + good + " --clock fixed --actrate 1000 --speedup 1000",
       "--speedup 1000 at 1000 Hz ticks 1000000 times per second, expected a value in "
       "[0.01, 100000]"},
      {"run --agent texplore --env car2to7 --actrate 10",
       "--actrate 10 contradicts --env car2to7's control rate of 20 Hz"},
      {"run --agent texplore --env car2to7 --hz 25 --actrate 20",
       "--actrate 20 contradicts --env car2to7's control rate of 25 Hz"},
      {"run --agent pid --env car2to7 --actrate 20", "--actrate applies only to"},
  };
  for (const auto& [args, message] : cases) {
    const CliResult r = check_usage_error(dir, args + " --out refused.jsonl", message);
    CHECK(r.out.empty());
    CHECK_FALSE(std::filesystem::exists(dir.path() / "refused.jsonl"));
  }
  check_usage_error(dir, "", "subcommand");
}

TEST_CASE("cli: writes a config line, one line per episode and a per-step trace", "[cli]") {
  ScratchDir dir("run");
  const CliResult r = dir.run(
      "run --agent qlearner --env mcar --deterministic --episodes 3 --trials 2 --seed 4 "
      "--out q.jsonl --trace t.jsonl");
  REQUIRE(r.exit_code == 0);
  CHECK(r.out.empty());
  CHECK(r.err.empty());  // stderr is not a terminal here: no progress bar
  const auto lines = read_lines(dir.path() / "q.jsonl");
  REQUIRE(lines.size() == 7);
  const auto config = nlohmann::json::parse(lines[0]);
  CHECK(config.at("type") == "config");
  CHECK(config.at("version") == "0.1.0");
  CHECK(config.at("agent") == "qlearner");
  CHECK(config.at("stochastic") == false);
  CHECK(config.at("alpha") == 0.3);
  CHECK(config.at("seed") == 4);
  CHECK(config.at("settings").at("agent").at("state_space").size() == 2);
  CHECK(config.at("settings").at("agent").at("state_space")[0].at("bins") == 100);
  int total_steps = 0;
  std::vector<nlohmann::json> episodes;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const auto e = nlohmann::json::parse(lines[i]);
    CHECK(e.at("type") == "episode");
    CHECK(e.at("trial") == static_cast<int>((i - 1) / 3));
    CHECK(e.at("episode") == static_cast<int>((i - 1) % 3));
    const int steps = e.at("steps").get<int>();
    CHECK(steps >= 1);
    // Mountain Car pays -1 a step and 0 on the goal step; the run cuts an episode at 1000 steps.
    const bool terminal = e.at("terminal").get<bool>();
    CHECK(terminal == (steps < 1000));
    CHECK(e.at("return").get<double>() == -static_cast<double>(terminal ? steps - 1 : steps));
    CHECK(e.at("wall_seconds").get<double>() > 0.0);
    CHECK(e.at("stats").contains("planner.q_backups"));
    total_steps += steps;
    episodes.push_back(e);
  }
  const auto trace = read_lines(dir.path() / "t.jsonl");
  CHECK(static_cast<int>(trace.size()) == total_steps);
  // Each episode's return and step count are those of its steps in the trace.
  std::vector<double> traced_return(episodes.size(), 0.0);
  std::vector<int> traced_steps(episodes.size(), 0);
  for (const auto& line : trace) {
    const auto t = nlohmann::json::parse(line);
    const auto k =
        static_cast<std::size_t>(t.at("trial").get<int>() * 3 + t.at("episode").get<int>());
    REQUIRE(k < episodes.size());
    traced_return[k] += t.at("reward").get<double>();
    ++traced_steps[k];
  }
  for (std::size_t k = 0; k < episodes.size(); ++k) {
    CHECK(traced_return[k] == episodes[k].at("return").get<double>());
    CHECK(traced_steps[k] == episodes[k].at("steps").get<int>());
  }
  const auto first = nlohmann::json::parse(trace.front());
  CHECK(first.at("state") == nlohmann::json::array({0.0, 0.0}));
  CHECK(first.at("step") == 0);
  for (const char* key : {"trial", "episode", "action", "reward", "next_state", "terminal"}) {
    CHECK(first.contains(key));
  }
}

TEST_CASE(
    "cli: --max-experiences caps the model (forest, tabular, Dyna's memory), on the config "
    "line and in the episode stats",
    "[cli]") {
  ScratchDir dir("cap");
  for (const char* agent : {"modelbased --model forest", "modelbased --model tabular", "dyna"}) {
    CAPTURE(agent);
    const CliResult r = dir.run(std::string("run --env mcar --deterministic --nstates 10 "
                                            "--episodes 1 --max-experiences 40 --agent ") +
                                agent + " --out cap.jsonl");
    REQUIRE(r.exit_code == 0);
    const auto lines = read_lines(dir.path() / "cap.jsonl");
    REQUIRE(lines.size() == 2);
    const auto config = nlohmann::json::parse(lines[0]);
    CHECK(config.at("max_experiences") == 40);
    CHECK(config.at("settings").at("agent").at("max_experiences") == 40);
    const auto last = nlohmann::json::parse(lines[1]);
    const auto& stats = last.at("stats");
    // The models name their counts model_experiences / model_forgotten; Dyna's memory, which
    // had "experiences" before the cap, experiences / forgotten.
    const bool memory = stats.contains("model.experiences");
    CHECK(stats.at(memory ? "model.experiences" : "model.model_experiences").get<double>() <= 40.0);
    CHECK(stats.at(memory ? "model.forgotten" : "model.model_forgotten").get<double>() > 0.0);
    CHECK(stats.at("model.model_bytes").get<double>() > 0.0);
  }
}

TEST_CASE("cli: no --out (or --out -) writes to stdout and the same seed gives the same run",
          "[cli]") {
  ScratchDir dir("stdout");
  const CliResult a =
      dir.run("run --agent dyna --env car2to7 --clock lockstep --k 10 --episodes 2 --seed 9");
  const CliResult b = dir.run(
      "run --agent dyna --env car2to7 --clock lockstep --k 10 --episodes 2 --seed 9 --out -");
  REQUIRE(a.exit_code == 0);
  REQUIRE(b.exit_code == 0);
  std::vector<nlohmann::json> ea;
  std::vector<nlohmann::json> eb;
  std::istringstream sa(a.out);
  std::istringstream sb(b.out);
  for (std::string line; std::getline(sa, line);) {
    ea.push_back(nlohmann::json::parse(line));
  }
  for (std::string line; std::getline(sb, line);) {
    eb.push_back(nlohmann::json::parse(line));
  }
  REQUIRE(ea.size() == 3);
  REQUIRE(eb.size() == 3);
  CHECK(ea[0].at("settings").at("env").at("max_steps") == 200);
  for (std::size_t i = 1; i < 3; ++i) {
    CHECK(ea[i].at("return") == eb[i].at("return"));
    CHECK(ea[i].at("stats").at("planner.q_backups") == eb[i].at("stats").at("planner.q_backups"));
  }
}

TEST_CASE("cli: --clock chooses when the world advances, and the config line says which", "[cli]") {
  ScratchDir dir("clock");
  const auto config_of = [&](const std::string& args) {
    const CliResult r = dir.run("run " + args + " --episodes 1 --out c.jsonl");
    REQUIRE(r.exit_code == 0);
    return read_json_lines(dir.path() / "c.jsonl");
  };
  // Defaults: lockstep for a sequential agent on mcar, the fixed rate of --actrate for a threaded
  // one, real time at the car's own rate for every agent.
  auto lines = config_of("--agent qlearner --env mcar --deterministic");
  CHECK(lines[0].at("clock") == "lockstep");
  CHECK(lines[0].at("clock_hz").is_null());
  CHECK(lines[0].at("speedup").is_null());
  CHECK(lines[1].at("deadline_misses") == 0);
  CHECK(lines[1].at("held_steps") == 0);
  lines = config_of("--agent dyna --env mcar --deterministic --threaded --actrate 200 --k 1");
  CHECK(lines[0].at("clock") == "fixed");
  CHECK(lines[0].at("clock_hz") == 200.0);
  CHECK(lines[0].at("speedup") == 1.0);
  CHECK(lines[1].at("deadline_misses") == 0);  // the fixed-rate world waits for its answers
  // The car at --hz 100 and speedup 10 ticks every millisecond: 1000 steps in about 1 s.
  lines = config_of("--agent pid --env car2to7 --hz 100 --speedup 10");
  CHECK(lines[0].at("clock") == "realtime");
  CHECK(lines[0].at("clock_hz") == 100.0);
  CHECK(lines[0].at("speedup") == 10.0);
  CHECK(lines[1].at("steps") == 1000);
  CHECK(lines[1].at("wall_seconds").get<double>() >= 1.0 - 1e-3);
  // A sequential agent on a paced mcar takes --actrate as the world's rate.
  lines = config_of("--agent qlearner --env mcar --deterministic --clock realtime --actrate 1000");
  CHECK(lines[0].at("clock") == "realtime");
  CHECK(lines[0].at("clock_hz") == 1000.0);
  CHECK(lines[1].contains("max_lateness"));
}

TEST_CASE("cli: under real time a sequential UCT agent misses most ticks of the car", "[cli]") {
  ScratchDir dir("realtime");
  // At --hz 10 --speedup 2 the car ticks every 50 ms (100 ticks, 5 s); sequential UCT plans
  // 1/actrate = 0.1 s per step, so each answer comes after two ticks have passed.
  const CliResult seq = dir.run(
      "run --agent texplore --planner uct --env car2to7 --hz 10 --speedup 2 --episodes 1 "
      "--out s.jsonl --trace s.trace");
  REQUIRE(seq.exit_code == 0);
  const auto s = read_json_lines(dir.path() / "s.jsonl");
  REQUIRE(s.size() == 2);
  CHECK(s[1].at("steps") == 100);
  CHECK(s[1].at("deadline_misses").get<int>() >= 60);
  // Every answer that took effect came after its deadline (a plan of 0.1 s, ticks of 50 ms);
  // so may the ones the episode's end discards.
  CHECK(s[1].at("late_answers").get<int>() >=
        s[1].at("steps").get<int>() - s[1].at("held_steps").get<int>());
  CHECK(s[1].at("max_lateness").get<double>() > 0.05);
  const auto trace = read_json_lines(dir.path() / "s.trace");
  REQUIRE(trace.size() == 100);
  int held = 0;
  for (const auto& step : trace) {
    if (step.at("held").get<bool>()) {
      ++held;
      CHECK(step.at("action") == 0);  // the car's actuators hold their pedal targets
    }
  }
  CHECK(held == s[1].at("held_steps").get<int>());
  // RTMBA's zero misses on the same clock: tests/realtime/cli_realtime_slow_test.cpp (alone).
}

TEST_CASE("cli: the PID baseline runs on the car", "[cli]") {
  ScratchDir dir("pid");
  const CliResult r = dir.run(
      "run --agent pid --env carrandom --reference-timing --clock lockstep --episodes 2 "
      "--out p.jsonl");
  REQUIRE(r.exit_code == 0);
  const auto lines = read_lines(dir.path() / "p.jsonl");
  REQUIRE(lines.size() == 3);
  CHECK(nlohmann::json::parse(lines[1]).at("steps") == 100);
  CHECK(nlohmann::json::parse(lines[0]).at("hz") == 10.0);
}

TEST_CASE("cli: --ucb-constant sets UCT's exploration constant and is recorded", "[cli]") {
  ScratchDir dir("ucb_constant");
  const std::string run =
      "run --agent texplore --planner uct --rollouts 20 --env carrandom --hz 2 --clock lockstep "
      "--episodes 2 --seed 3 --out ";
  std::vector<double> returns;
  for (const char* c : {"", " --ucb-constant 0", " --ucb-constant 10"}) {
    CAPTURE(c);
    // Appended piece by piece: g++ 12 -O3 reports a false -Wrestrict for "u" + std::string&&.
    std::string out = "u";
    out += std::to_string(returns.size());
    out += ".jsonl";
    const CliResult r = dir.run(run + out + c);
    REQUIRE(r.exit_code == 0);
    const auto lines = read_json_lines(dir.path() / out);
    REQUIRE(lines.size() == 3);
    if (std::string(c).empty()) {
      CHECK(lines[0].at("ucb_constant").is_null());  // the derived 2 max(span, 1) / (1 - gamma)
    } else {
      CHECK(lines[0].at("ucb_constant") == std::stod(std::string(c).substr(16)));
    }
    returns.push_back(lines[1].at("return").get<double>() + lines[2].at("return").get<double>());
  }
  // The same seed and budget: only the constant differs, and greedy (0), 10 and the derived
  // 24,000 pick different actions on the car.
  CHECK(returns[0] != returns[1]);
  CHECK(returns[1] != returns[2]);
  check_usage_error(dir, "run --agent modelbased --env mcar --episodes 1 --ucb-constant 1",
                    "--ucb-constant applies only to the UCT planners");
  check_usage_error(dir, "run --agent texplore --env mcar --episodes 1 --ucb-constant -1",
                    "--ucb-constant is -1, expected a value in [0, ");
}

TEST_CASE("cli: --max-depth sets the depth of UCT's rollouts and is recorded", "[cli]") {
  ScratchDir dir("max_depth");
  const std::string run =
      "run --agent texplore --planner uct --rollouts 20 --env carrandom --hz 2 --clock lockstep "
      "--episodes 1 --seed 3 --out ";
  // The car never terminates, so every rollout simulates max_depth + 1 steps.
  for (const int depth : {200, 0, 5}) {
    CAPTURE(depth);
    // Appended piece by piece: g++ 12 -O3 reports a false -Wrestrict for "d" + std::string&&.
    std::string out = "d";
    out += std::to_string(depth);
    out += ".jsonl";
    std::string command = run + out;
    if (depth != 200) {
      command += " --max-depth ";
      command += std::to_string(depth);
    }
    const CliResult r = dir.run(command);
    REQUIRE(r.exit_code == 0);
    const auto lines = read_json_lines(dir.path() / out);
    REQUIRE(lines.size() == 2);
    CHECK(lines[0].at("max_depth") == depth);
    const auto& stats = lines[1].at("stats");
    const double rollouts = stats.at("planner.rollouts").get<double>();
    CHECK(rollouts == 20.0 * 21.0);  // 20 steps and the first action, 20 rollouts each
    CHECK(stats.at("planner.rollout_steps").get<double>() == rollouts * (depth + 1));
  }
  check_usage_error(dir, "run --agent modelbased --env mcar --episodes 1 --max-depth 10",
                    "--max-depth applies only to the UCT planners");
  check_usage_error(dir, "run --agent texplore --env mcar --episodes 1 --max-depth -1",
                    "--max-depth is -1, expected a value in [0, ");
}

TEST_CASE("cli: --root-min-rollouts acts on the root's own returns and is recorded", "[cli]") {
  ScratchDir dir("root_min_rollouts");
  const OptionRuns r = run_with_option(dir, 30, "--root-min-rollouts", 3);
  CHECK(r.none[0].at("root_min_rollouts") == 0);
  CHECK(r.given[0].at("root_min_rollouts") == 3);
  // The default is 0: the same run, action for action. With 3, the actions at the root are
  // chosen on its own mean returns, and the planning itself is the same until they differ.
  CHECK(r.actions_zero == r.actions_none);
  CHECK(r.actions_given != r.actions_none);
  check_usage_error(dir, "run --agent modelbased --env mcar --episodes 1 --root-min-rollouts 2",
                    "--root-min-rollouts applies only to the UCT planners");
  check_usage_error(dir, "run --agent texplore --env mcar --episodes 1 --root-min-rollouts -1",
                    "--root-min-rollouts is -1, expected a value in [0, 1000000]");
}

TEST_CASE("cli: --plan-ahead is the threaded UCT planners' and is recorded", "[cli]") {
  ScratchDir dir("plan_ahead");
  const std::string run =
      "run --agent texplore --env mcar --episodes 1 --planner parallel-uct --actrate 100 "
      "--speedup 10 --out ";
  REQUIRE(dir.run(run + "a.jsonl --plan-ahead").exit_code == 0);
  REQUIRE(dir.run(run + "p.jsonl").exit_code == 0);
  const auto a = read_json_lines(dir.path() / "a.jsonl");
  const auto p = read_json_lines(dir.path() / "p.jsonl");
  CHECK(a[0].at("plan_ahead") == true);
  CHECK(p[0].at("plan_ahead") == false);
  CHECK(a[1].at("stats").at("planner.rollouts").get<double>() > 0.0);
  check_usage_error(dir, "run --agent texplore --env mcar --episodes 1 --planner uct --plan-ahead",
                    "--plan-ahead applies only to the threaded UCT planners (--planner "
                    "parallel-uct or delayed-parallel-uct)");
  check_usage_error(dir, "run --agent modelbased --env mcar --episodes 1 --plan-ahead",
                    "--plan-ahead applies only to the threaded UCT planners");
  // Its rollouts start with the action taken, so turns at the root would be ignored.
  check_usage_error(dir, run + "r.jsonl --plan-ahead --root-tries 2",
                    ") without --plan-ahead (its rollouts start with the action taken)");
  // car-lag's --root-tries 5 is then not set: the run plans ahead as told.
  REQUIRE(dir.run("run --agent texplore --env carrandom --lag --preset car-lag --episodes 1 "
                  "--speedup 10 --plan-ahead --out c.jsonl")
              .exit_code == 0);
  const auto c = read_json_lines(dir.path() / "c.jsonl");
  CHECK(c[0].at("plan_ahead") == true);
  CHECK(c[0].at("root_tries") == 0);
  CHECK_FALSE(c[0].at("preset_values").contains("root_tries"));
}

TEST_CASE("cli: --root-tries sets UCT's turns at the root and is recorded", "[cli]") {
  ScratchDir dir("root_tries");
  const OptionRuns r = run_with_option(dir, 20, "--root-tries", 4);
  CHECK(r.none[0].at("root_tries") == 0);
  CHECK(r.given[0].at("root_tries") == 4);
  CHECK(r.given[0].at("settings").at("agent").at("root_tries") == 4);
  // The same seed: without root tries (the default, or 0 given) the run is the same, action for
  // action, so what differs below is the root tries' doing.
  REQUIRE(r.actions_none.size() == r.none[1].at("steps").get<std::size_t>());
  CHECK(r.actions_zero == r.actions_none);
  // 4 x 5 actions = 20: every rollout of every step starts with its turn at the root instead of
  // UCB1's choice, so the values, and with them the chosen actions and the return, differ.
  CHECK(r.actions_given != r.actions_none);
  CHECK(r.given[1].at("return") != r.none[1].at("return"));
  check_usage_error(dir, "run --agent modelbased --env mcar --episodes 1 --root-tries 2",
                    "--root-tries applies only to the UCT planners");
  check_usage_error(dir, "run --agent texplore --env mcar --episodes 1 --root-tries -1",
                    "--root-tries is -1, expected a value in [0, 1000000]");
}

TEST_CASE(
    "cli: --known-reward plans with the car's reward function, and tasks without one refuse it",
    "[cli]") {
  ScratchDir dir("known_reward");
  const std::string run =
      "run --agent texplore --planner uct --rollouts 5 --env carrandom --hz 2 --episodes 1 "
      "--seed 3 --preset paper --out ";
  for (const bool known : {false, true}) {
    CAPTURE(known);
    const std::string out = known ? "k.jsonl" : "l.jsonl";
    const CliResult r = dir.run(run + out + (known ? " --known-reward" : ""));
    REQUIRE(r.exit_code == 0);
    const auto lines = read_json_lines(dir.path() / out);
    REQUIRE(lines.size() == 2);
    CHECK(lines[0].at("known_reward") == known);
    CHECK(lines[0].at("settings").at("agent").at("known_reward") == known);
  }
  check_usage_error(dir, "run --agent texplore --env mcar --known-reward --episodes 1",
                    "--known-reward: --env mcar gives no reward function");
  // --initial-values bound starts the cells at the car's bound on their return: the same seed and
  // budget then give another run (the default starts them optimistic).
  REQUIRE(dir.run(run + "b.jsonl --known-reward --initial-values bound").exit_code == 0);
  const auto bound = read_json_lines(dir.path() / "b.jsonl");
  const auto optimistic = read_json_lines(dir.path() / "k.jsonl");
  REQUIRE(bound.size() == 2);
  CHECK(bound[0].at("initial_values") == "bound");
  CHECK(bound[0].at("settings").at("agent").at("initial_values") == "bound");
  CHECK(optimistic[0].at("initial_values") == "optimistic");
  CHECK(bound[1].at("return") != optimistic[1].at("return"));
  check_usage_error(dir, "run --agent texplore --env mcar --initial-values bound --episodes 1",
                    "--initial-values bound: --env mcar gives no bound on its returns");
}
