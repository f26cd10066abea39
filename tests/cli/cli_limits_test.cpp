// SPDX-License-Identifier: MIT
// The limits of `rtmba run`'s numbers (rtmba/util/limits.hpp, docs/limits.md): strict parsing,
// the whole 64-bit seed range, upper bounds that keep a step finite, and messages that state the
// real limit. Boundary values are accepted and the next ones refused.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <rtmba/util/limits.hpp>

#include "cli/cli_helpers.hpp"
#include "cli/registry.hpp"
#include "cli/run_config.hpp"

#ifndef RTMBA_SOURCE_DIR
#error "RTMBA_SOURCE_DIR must name the source tree"
#endif

using rtmba::test::check_usage_error;
using rtmba::test::CliResult;
using rtmba::test::read_json_lines;
using rtmba::test::read_lines;
using rtmba::test::ScratchDir;

namespace {

// Expects `rtmba run <args>` to be refused (exit 2, nothing written) with `message`.
void check_refused(const ScratchDir& dir, const std::string& args, const std::string& message) {
  const CliResult r = check_usage_error(dir, "run " + args + " --out refused.jsonl", message);
  CHECK(r.out.empty());
  CHECK_FALSE(std::filesystem::exists(dir.path() / "refused.jsonl"));
}

// A configuration of the built-in registry as the command line would give it: `given` holds
// option -> value text, parsed as the command parses it.
rtmba::cli::RunConfig config_of(const rtmba::cli::Registry& registry,
                                const std::string& agent,
                                const std::string& env,
                                const std::vector<std::pair<std::string, std::string>>& given) {
  using namespace rtmba::cli;
  RunConfig cfg = default_config(registry.options);
  cfg.agent = agent;
  cfg.env = env;
  for (const auto& [name, text] : given) {
    const OptionSpec* spec = registry.option(name);
    REQUIRE(spec != nullptr);
    if (spec->kind == OptionKind::kText) {
      cfg.values.at(name).text = text;
    } else if (spec->kind != OptionKind::kFlag) {
      parse_option(*spec, text, cfg.values.at(name));
    }
    cfg.given.insert(name);
  }
  return cfg;
}

std::string validation_error(const rtmba::cli::Registry& registry,
                             const rtmba::cli::RunConfig& cfg) {
  try {
    rtmba::cli::validate(registry, cfg);
  } catch (const rtmba::cli::UsageError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("cli limits: --seed takes every 64-bit value exactly and refuses the rest", "[cli]") {
  ScratchDir dir("limits_seed");
  // Seeds at and above 2^63 are kept apart (they used to be clamped to one run) and recorded
  // exactly; the stochastic start makes the first state differ.
  std::vector<std::string> first_states;
  for (const std::string seed : {"9223372036854775807", "9223372036854775808",
                                 "9223372036854775809", "18446744073709551615", "0"}) {
    CAPTURE(seed);
    const CliResult r = dir.run("run --agent qlearner --env mcar --episodes 1 --seed " + seed +
                                " --out s.jsonl --trace t.jsonl");
    REQUIRE(r.exit_code == 0);
    const auto lines = read_json_lines(dir.path() / "s.jsonl");
    REQUIRE(lines.size() == 2);
    CHECK(lines[0]["seed"].dump() == seed);
    const auto trace = read_lines(dir.path() / "t.jsonl");
    REQUIRE_FALSE(trace.empty());
    first_states.push_back(nlohmann::json::parse(trace[0])["state"].dump());
  }
  for (std::size_t i = 0; i < first_states.size(); ++i) {
    for (std::size_t j = i + 1; j < first_states.size(); ++j) {
      CHECK(first_states[i] != first_states[j]);
    }
  }
  const std::string good = "--agent qlearner --env mcar --episodes 1";
  const std::string limit = "expected a value in [0, 18446744073709551615]";
  check_refused(dir, good + " --seed 18446744073709551616",
                "--seed is 18446744073709551616, " + limit);
  check_refused(dir, good + " --seed 99999999999999999999999",
                "--seed is 99999999999999999999999, " + limit);
  check_refused(dir, good + " --seed=-1", "--seed is -1, " + limit);
  check_refused(dir, good + " --seed=-9223372036854775808",
                "--seed is -9223372036854775808, " + limit);
  check_refused(dir, good + " --seed 0x10", "--seed is '0x10', expected a decimal integer in [0, ");
  check_refused(dir, good + " --seed 1.5", "--seed is '1.5', expected a decimal integer");
}

TEST_CASE("cli limits: integers and reals are parsed strictly", "[cli]") {
  ScratchDir dir("limits_strict");
  const std::string base = "--agent qlearner --env mcar";
  const std::string episodes = "expected a decimal integer in [1, 1000000]";
  for (const std::string text :
       {"0x2", "0X2", " 3", "3 ", " 3 ", "+3", "3abc", "1e3", "2.0", "0b1", "", "٣"}) {
    check_refused(dir, base + " --episodes '" + text + "'",
                  "--episodes is '" + text + "', " + episodes);
  }
  check_refused(dir, base + " --episodes=0x2", "--episodes is '0x2', " + episodes);
  check_refused(dir, base + " --trials ' 2'",
                "--trials is ' 2', expected a decimal integer in [1, 1000000]");
  check_refused(dir, "--agent dyna --env mcar --k 0x10",
                "--k is '0x10', expected a decimal integer in [0, 10000000]");
  check_refused(dir, base + " --delay '1 '",
                "--delay is '1 ', expected a decimal integer in [0, 10000]");
  const std::string gamma = "expected a decimal number in [0, 1]";
  for (const std::string text : {"0x0.8p0", " 0.5", "0.5 ", "0.5x", "+0.5", "1,0", ".5.", "0.5f"}) {
    check_refused(dir, base + " --gamma '" + text + "'", "--gamma is '" + text + "', " + gamma);
  }
  // nan and inf read as numbers and are refused by every limit.
  check_refused(dir, base + " --gamma nan", "--gamma is nan, expected a value in [0, 1]");
  check_refused(dir, base + " --gamma inf", "--gamma is inf, expected a value in [0, 1]");
  check_refused(dir, base + " --gamma=-inf", "--gamma is -inf, expected a value in [0, 1]");
  check_refused(dir, base + " --initialvalue nan",
                "--initialvalue is nan, expected a value in [-1000000000000, 1000000000000]");
  check_refused(dir, base + " --speedup inf --clock fixed",
                "--speedup is inf, expected a value in [0.01, 1000]");
  // A real too large for a double.
  check_refused(dir, base + " --gamma 1e999", "--gamma is 1e999, expected a value in [0, 1]");
  // Plain decimals and exponents are numbers.
  for (const std::string args :
       {" --gamma 9e-1 --episodes 001", " --gamma .5 --alpha 1E-1 --episodes 1",
        " --gamma 1 --initialvalue -1e12 --episodes 1"}) {
    CAPTURE(args);
    const CliResult r = dir.run("run " + base + args + " --out ok.jsonl");
    CAPTURE(r.err);
    CHECK(r.exit_code == 0);
  }
}

TEST_CASE("cli limits: counts and rates are bounded so that a step finishes", "[cli]") {
  ScratchDir dir("limits_bounds");
  const std::string q = "--agent qlearner --env mcar --episodes 1";
  const std::string t = "--agent texplore --env mcar --episodes 1";
  // The cases: each was accepted and hung, died or was undefined.
  check_refused(dir, q + " --delay 2147483647",
                "--delay is 2147483647, expected a value in [0, 10000]");
  check_refused(dir, t + " --actrate 1e-12",
                "--actrate is 1e-12, expected a value in [0.01, 100000]");
  check_refused(dir, t + " --actrate 1e-9",
                "--actrate is 1e-09, expected a value in [0.01, 100000]");
  check_refused(dir, "--agent dyna --env mcar --k 9223372036854775807",
                "--k is 9223372036854775807, expected a value in [0, 10000000]");
  check_refused(dir, "--agent dyna --env mcar --k 9223372036854775808",
                "--k is 9223372036854775808, expected a value in [0, 10000000]");
  check_refused(dir, t + " --planner uct --rollouts 9223372036854775807",
                "--rollouts is 9223372036854775807, expected a value in [1, 10000000]");
  // One past each bound.
  const std::vector<std::pair<std::string, std::string>> past{
      {q + " --delay 10001", "--delay is 10001, expected a value in [0, 10000]"},
      {q + " --nstates 1000001", "--nstates is 1000001, expected a value in [1, 1000000]"},
      {"--agent qlearner --env mcar --episodes 1000001",
       "--episodes is 1000001, expected a value in [1, 1000000]"},
      {"--agent qlearner --env mcar --episodes 99999999999999999999",
       "--episodes is 99999999999999999999, expected a value in [1, 1000000]"},
      {"--agent qlearner --env mcar --episodes 2147483648",
       "--episodes is 2147483648, expected a value in [1, 1000000]"},
      {q + " --trials 1000001", "--trials is 1000001, expected a value in [1, 1000000]"},
      {"--agent dyna --env mcar --k 10000001",
       "--k is 10000001, expected a value in [0, 10000000]"},
      {t + " --planner uct --rollouts 10000001",
       "--rollouts is 10000001, expected a value in [1, 10000000]"},
      {t + " --actrate 0.0099", "--actrate is 0.0099, expected a value in [0.01, 100000]"},
      {t + " --actrate 100000.1", "--actrate is 100000.1, expected a value in [0.01, 100000]"},
      {t + " --nmodels 101", "--nmodels is 101, expected a value in [1, 100]"},
      {t + " --planner-threads 65", "--planner-threads is 65, expected a value in [1, 64]"},
      {"--agent rmax --env mcar --episodes 1 --m 1000000001",
       "--m is 1000000001, expected a value in [1, 1000000000]"},
      {t + " --lambda 1.0000001", "--lambda is 1.0000001, expected a value in [0, 1]"},
      {t + " --max-depth 100001", "--max-depth is 100001, expected a value in [0, 100000]"},
      {q + " --alpha 1.0000000000000002",
       "--alpha is 1.0000000000000002, expected a value in (0, 1]"},
      {q + " --initialvalue 1000000000000.0001",
       "--initialvalue is 1000000000000.0001, expected a value in [-1000000000000, 1000000000000]"},
      {"--agent pid --env car2to7 --episodes 1 --hz 0.09",
       "--hz is 0.09, expected a value in [0.1, 100000]"},
      {"--agent pid --env car2to7 --episodes 1 --hz 100001",
       "--hz is 100001, expected a value in [0.1, 100000]"},
      {q + " --clock fixed --speedup 1000.5",
       "--speedup is 1000.5, expected a value in [0.01, 1000]"},
      {q + " --clock fixed --speedup 0.0099",
       "--speedup is 0.0099, expected a value in [0.01, 1000]"},
      // The tick rate of a paced clock: --actrate times --speedup.
      {q + " --threaded --actrate 0.01 --speedup 0.5",
       "--speedup 0.5 at 0.01 Hz ticks 0.005 times per second, expected a value in [0.01, 100000]"},
  };
  for (const auto& [args, message] : past) {
    check_refused(dir, args, message);
  }
  // The bounds themselves run (the ones that finish in a test's time).
  const std::vector<std::string> bounds{
      q + " --delay 10000",
      q + " --nstates 1",
      q + " --threaded --actrate 100000 --clock fixed",
      "--agent pid --env car2to7 --episodes 1 --hz 0.1 --clock lockstep",
      q + " --alpha 1 --epsilon 1 --gamma 1 --initialvalue 1000000000000",
      "--agent dyna --env mcar --episodes 1 --k 0"};
  for (const std::string& args : bounds) {
    CAPTURE(args);
    const CliResult r = dir.run("run " + args + " --out ok.jsonl");
    CAPTURE(r.err);
    CHECK(r.exit_code == 0);
    CHECK(read_lines(dir.path() / "ok.jsonl").size() == 2);
  }
}

TEST_CASE("cli limits: a discount of 1 is refused where the planner needs less (one below 1)",
          "[cli]") {
  ScratchDir dir("limits_gamma");
  const std::string message = "--gamma is 1, expected a value in [0, 1)";
  for (const std::string agent :
       {"--agent modelbased", "--agent rmax", "--agent texplore", "--agent texplore --planner uct",
        "--agent texplore --planner vi", "--agent modelbased --planner parallel-uct"}) {
    check_refused(dir, agent + " --env mcar --episodes 1 --gamma 1", message);
  }
  check_refused(dir, "--agent modelbased --env mcar --episodes 1 --gamma 1.5",
                "--gamma is 1.5, expected a value in [0, 1)");
  // The model-free learners finish with gamma 1 (checked in the bounds case) and refuse more.
  check_refused(dir, "--agent dyna --env mcar --episodes 1 --gamma 1.01",
                "--gamma is 1.01, expected a value in [0, 1]");
  // The help states both limits.
  const CliResult help = dir.run("run --help");
  CHECK(
      help.out.find("discount factor, in [0, 1] (--agent texplore, rmax or modelbased: [0, 1))") !=
      std::string::npos);
}

TEST_CASE("cli limits: the boundaries that take long to run are accepted by validation", "[cli]") {
  using namespace rtmba::cli;
  const Registry registry = builtin_registry();
  const std::vector<std::tuple<std::string, std::vector<std::pair<std::string, std::string>>>>
      accepted{
          {"texplore", {{"--actrate", "0.01"}}},
          {"texplore", {{"--planner", "uct"}, {"--actrate", "0.01"}}},
          {"texplore", {{"--planner", "uct"}, {"--rollouts", "10000000"}}},
          {"texplore",
           {{"--nmodels", "100"}, {"--planner-threads", "64"}, {"--gamma", "0.999999"}}},
          {"modelbased", {{"--gamma", "0.9999999999999999"}}},
          {"rmax", {{"--m", "1000000000"}}},
          {"dyna", {{"--k", "10000000"}}},
      };
  for (const auto& [agent, given] : accepted) {
    CAPTURE(agent, given);
    CHECK(validation_error(registry, config_of(registry, agent, "mcar", given)).empty());
  }
  RunConfig cfg = config_of(registry, "qlearner", "mcar", {});
  cfg.episodes = 1'000'000;
  cfg.trials = 1'000'000;
  cfg.seed = std::numeric_limits<std::uint64_t>::max();
  CHECK(validation_error(registry, cfg).empty());
  cfg.episodes = 1'000'001;
  CHECK(validation_error(registry, cfg) ==
        "--episodes is 1000001, expected a value in [1, 1000000]");
}

TEST_CASE("cli limits: the parser reads decimal text only", "[cli]") {
  using rtmba::cli::parse_integer;
  using rtmba::cli::parse_real;
  using rtmba::cli::parse_unsigned;
  using rtmba::cli::UsageError;
  const rtmba::Limit<std::int64_t> any{std::numeric_limits<std::int64_t>::min(),
                                       std::numeric_limits<std::int64_t>::max()};
  CHECK(parse_integer("--n", "-9223372036854775808", any) ==
        std::numeric_limits<std::int64_t>::min());
  CHECK(parse_integer("--n", "0042", any) == 42);
  CHECK_THROWS_WITH(parse_integer("--n", "9223372036854775808", any),
                    Catch::Contains("--n is 9223372036854775808, expected a value in ["));
  CHECK_THROWS_AS(parse_integer("--n", "\t1", any), UsageError);
  CHECK_THROWS_AS(parse_integer("--n", "1\n", any), UsageError);
  CHECK(parse_unsigned("--seed", "18446744073709551615", rtmba::limits::kSeed) ==
        std::numeric_limits<std::uint64_t>::max());
  CHECK_THROWS_AS(parse_unsigned("--seed", "-0", rtmba::limits::kSeed), UsageError);
  const rtmba::Limit<double> unit{0.0, 1.0};
  CHECK(parse_real("--x", "1e-3", unit) == 0.001);
  CHECK(parse_real("--x", "-0", unit) == 0.0);
  CHECK_THROWS_AS(parse_real("--x", "0x1p-3", unit), UsageError);
  CHECK_THROWS_AS(parse_real("--x", "1e", unit), UsageError);
}

TEST_CASE("cli limits: every numeric option has a limit, and docs/limits.md lists it", "[cli]") {
  using namespace rtmba::cli;
  const Registry registry = builtin_registry();
  std::ifstream in(std::filesystem::path(RTMBA_SOURCE_DIR) / "docs" / "limits.md");
  REQUIRE(in);
  std::ostringstream doc;
  doc << in.rdbuf();
  std::vector<std::pair<std::string, std::string>> rows{
      {"--episodes", rtmba::describe(rtmba::limits::kRunEpisodes)},
      {"--trials", rtmba::describe(rtmba::limits::kTrials)},
      {"--checkpoint-every", rtmba::describe(rtmba::limits::kCheckpointEvery)},
      {"--seed", rtmba::describe(rtmba::limits::kSeed)},
      {"--speedup", rtmba::describe(rtmba::limits::kSpeedup)},
  };
  int numeric = 0;
  for (const OptionSpec& spec : registry.options) {
    if (spec.kind == OptionKind::kFlag || spec.kind == OptionKind::kText) {
      continue;
    }
    ++numeric;
    const std::string interval = describe_limit(spec.limit);
    CHECK_FALSE(interval.empty());
    rows.emplace_back(spec.name, interval);
  }
  CHECK(numeric >= 16);
  for (const auto& [name, interval] : rows) {
    const std::string row = "| `" + name + "` | " + interval;
    CAPTURE(row);
    CHECK(doc.str().find(row) != std::string::npos);
  }
  // The model-based families' tighter --gamma is in the doc as well.
  CHECK(doc.str().find("[0, 1) for `--agent texplore`, `rmax`, `modelbased`") != std::string::npos);
  CHECK(registry.narrower_limits("--gamma") == "--agent texplore, rmax or modelbased: [0, 1)");
}

TEST_CASE(
    "cli limits: the registry refuses a numeric option without a limit or a default "
    "outside it",
    "[cli]") {
  using namespace rtmba::cli;
  Registry r = builtin_registry();
  OptionSpec n;
  n.name = "--count";
  n.kind = OptionKind::kInt;
  n.default_integer = 5;
  CHECK_THROWS_WITH(r.add_options({n}),
                    Catch::Contains("--count is an integer without an integer limit"));
  n.limit = rtmba::Limit<double>{0.0, 10.0};
  CHECK_THROWS_WITH(r.add_options({n}),
                    Catch::Contains("--count is an integer without an integer limit"));
  n.limit = rtmba::Limit<std::int64_t>{0, std::int64_t{1} << 40};
  CHECK_THROWS_WITH(r.add_options({n}), Catch::Contains("beyond an int"));
  n.limit = rtmba::Limit<std::int64_t>{6, 10};
  CHECK_THROWS_WITH(r.add_options({n}), Catch::Contains("default outside its limit [6, 10]"));
  OptionSpec x;
  x.name = "--ratio";
  x.kind = OptionKind::kReal;
  x.default_real = 0.5;
  CHECK_THROWS_WITH(r.add_options({x}), Catch::Contains("--ratio is a real without a real limit"));
  x.limit = rtmba::Limit<double>{0.0, 1.0, false, true};
  r.add_options({x});
  CHECK(r.option("--ratio") != nullptr);
}
