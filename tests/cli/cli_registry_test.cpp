// SPDX-License-Identifier: MIT
// The registry of `rtmba run`: a throwaway environment added in one place (one add_env call)
// runs through the same code as the command (run_main), with its own option validated, shown on
// the config line and refused elsewhere.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>

#include "cli/app.hpp"
#include "cli/cli_helpers.hpp"
#include "cli/registry.hpp"
#include "support/support.hpp"

using rtmba::test::read_lines;
using rtmba::test::ScratchDir;

namespace {

// A walk on [0, length]: action 1 steps right, action 0 left; the episode ends at the right end.
class Walk {
 public:
  explicit Walk(int length) : length_(length) {}

  [[nodiscard]] rtmba::State sensation() const { return rtmba::test::st(pos_); }

  double apply(rtmba::Action a) {
    pos_ = std::max(0, pos_ + (a == 1 ? 1 : -1));
    return terminal() ? 0.0 : -1.0;
  }

  [[nodiscard]] bool terminal() const { return pos_ >= length_; }

  void reset() { pos_ = 0; }

  [[nodiscard]] int num_actions() const { return 2; }

  [[nodiscard]] rtmba::FeatureBounds bounds() const {
    return {rtmba::test::st(0.0), rtmba::test::st(static_cast<double>(length_))};
  }

  [[nodiscard]] rtmba::RewardRange reward_range() const { return {-1.0, 0.0}; }

  [[nodiscard]] int max_steps() const { return 50; }

  std::vector<rtmba::Experience> seed_experiences() { return {}; }

 private:
  int length_;
  int pos_ = 0;
};

static_assert(rtmba::Environment<Walk>);

// The whole addition: one entry and the option it introduces.
rtmba::cli::Registry with_walk() {
  using namespace rtmba::cli;
  Registry r = builtin_registry();
  OptionSpec length;
  length.name = "--length";
  length.kind = OptionKind::kInt;
  length.group = "Environment";
  length.default_integer = 4;
  length.limit = rtmba::Limit<std::int64_t>{1, 20};
  length.help = "walk: cells to the goal";
  EnvEntry walk;
  walk.name = "walk";
  walk.help = "a walk to the right end";
  walk.options = {{"--length", {}, {}}};
  walk.config_fields = [](const RunConfig& cfg, nlohmann::ordered_json& j) {
    j["length"] = cfg.int32("--length");
  };
  walk.build = [](const RunConfig& cfg, std::uint64_t) {
    Walk env(cfg.int32("--length"));
    return BuiltEnv{
        AnyEnvironment(env), {{"type", "Walk"}, {"length", cfg.int32("--length")}}, std::nullopt};
  };
  r.add_env(std::move(walk), {length});
  return r;
}

int run(const rtmba::cli::Registry& r, const std::vector<std::string>& args) {
  std::vector<const char*> argv{"rtmba"};
  for (const std::string& a : args) {
    argv.push_back(a.c_str());
  }
  return rtmba::cli::run_main(r, static_cast<int>(argv.size()), argv.data());
}

}  // namespace

TEST_CASE("cli registry: a throwaway environment added in one place runs like a built-in one",
          "[cli]") {
  ScratchDir dir("registry_walk");
  const auto registry = with_walk();
  const std::string out = (dir.path() / "w.jsonl").string();
  REQUIRE(run(registry, {"run", "--agent", "dyna", "--env", "walk", "--length", "6", "--episodes",
                         "3", "--nstates", "7", "--k", "20", "--seed", "5", "--out", out}) == 0);
  const auto lines = read_lines(out);
  REQUIRE(lines.size() == 4);
  const auto config = nlohmann::json::parse(lines[0]);
  CHECK(config["env"] == "walk");
  CHECK(config["length"] == 6);
  CHECK(config["settings"]["env"]["type"] == "Walk");
  CHECK(config["settings"]["agent"]["type"] == "SequentialAgent<ExperienceMemory, Dyna>");
  CHECK(config["settings"]["agent"]["state_space"][0]["bins"] == 7);
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const auto e = nlohmann::json::parse(lines[i]);
    CHECK(e["steps"].get<int>() >= 6);  // at least the 6 steps to the goal, or the cap of 50
    CHECK(e["steps"].get<int>() <= 50);
  }
  // The model-based families run there too (an iteration budget: reproducible).
  const std::string mb = (dir.path() / "m.jsonl").string();
  REQUIRE(run(registry, {"run", "--agent", "texplore", "--env", "walk", "--planner", "uct",
                         "--rollouts", "5", "--episodes", "1", "--out", mb}) == 0);
  CHECK(nlohmann::json::parse(read_lines(mb)[0])["settings"]["agent"]["type"] ==
        "SequentialAgent<RandomForest, UCT>");
}

TEST_CASE("cli registry: an entry's option is validated and refused for the other entries",
          "[cli]") {
  ScratchDir dir("registry_refuse");
  const auto registry = with_walk();
  const std::string out = (dir.path() / "r.jsonl").string();
  // Out of its range, on another environment, and another environment's option on it.
  CHECK(run(registry,
            {"run", "--agent", "qlearner", "--env", "walk", "--length", "0", "--out", out}) == 2);
  CHECK(run(registry,
            {"run", "--agent", "qlearner", "--env", "mcar", "--length", "3", "--out", out}) == 2);
  CHECK(run(registry, {"run", "--agent", "qlearner", "--env", "walk", "--lag", "--out", out}) == 2);
  // The PID needs the car's state layout, which the walk does not declare.
  CHECK(run(registry, {"run", "--agent", "pid", "--env", "walk", "--out", out}) == 2);
  CHECK_FALSE(std::filesystem::exists(out));
  CHECK_THROWS_AS(rtmba::cli::validate(registry,
                                       [&] {
                                         rtmba::cli::RunConfig cfg =
                                             rtmba::cli::default_config(registry.options);
                                         cfg.agent = "qlearner";
                                         cfg.env = "mcar";
                                         cfg.given.insert("--length");
                                         return cfg;
                                       }()),
                  rtmba::cli::UsageError);
  CHECK(registry.accepted_by("--length") == "--env walk");
  CHECK(registry.accepted_by("--k") == "--agent dyna");
}

TEST_CASE("cli registry: the built-in entries", "[cli]") {
  const auto r = rtmba::cli::builtin_registry();
  std::vector<std::string> families{"qlearner",   "dyna",  "texplore", "rmax",
                                    "modelbased", "sarsa", "pid",      "savedpolicy"};
  std::vector<std::string> envs{"mcar",      "car2to7",  "car7to2",   "carrandom",
                                "taxi",      "tworooms", "fourrooms", "energy",
                                "fuelworld", "cartpole", "stocks",    "lightworld"};
#ifdef RTMBA_MUJOCO_DATA_DIR  // built with the MuJoCo component (docs/mujoco.md)
  families.emplace_back("mjcontrol");
  envs.insert(envs.end(), {"mujoco-pendulum", "mujoco-cartpole", "mujoco-cartpole-swingup",
                           "mujoco-acrobot", "mujoco-reacher", "mujoco"});
#endif
  CHECK(r.family_names() == families);
  CHECK(r.env_names() == envs);
  // A second entry of the same name, or one that accepts an undeclared option, is a bug.
  auto copy = r;
  rtmba::cli::EnvEntry dup;
  dup.name = "mcar";
  CHECK_THROWS_AS(copy.add_env(dup), std::logic_error);
  rtmba::cli::EnvEntry undeclared;
  undeclared.name = "other";
  undeclared.options = {{"--no-such-option", {}, {}}};
  CHECK_THROWS_AS(copy.add_env(undeclared), std::logic_error);
}
