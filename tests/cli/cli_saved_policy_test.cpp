// SPDX-License-Identifier: MIT
// `rtmba run --agent savedpolicy --filename FILE`: the agent of a --save checkpoint, frozen and
// greedy. Its actions are the trained agent's greedy ones, it learns nothing, and it refuses a
// checkpoint of another environment or shape.
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>

#include "cli/app.hpp"
#include "cli/cli_helpers.hpp"
#include "cli/registry.hpp"
#include "cli/run_checkpoint.hpp"
#include "cli/trial.hpp"
#include "support/support.hpp"

using rtmba::test::check_usage_error;
using rtmba::test::read_json_lines;
using rtmba::test::ScratchDir;
using namespace rtmba;
using namespace rtmba::cli;

namespace {

// Mountain Car states across its bounds (position x velocity).
std::vector<State> probe_states() {
  std::vector<State> out;
  for (int i = 0; i < 12; ++i) {
    for (int j = 0; j < 12; ++j) {
      out.push_back(
          rtmba::test::st(-1.2 + 1.7 * (i + 0.5) / 12.0, -0.07 + 0.14 * (j + 0.5) / 12.0));
    }
  }
  return out;
}

std::vector<Action> acts(AnyAgent& agent, const std::vector<State>& states) {
  std::vector<Action> out;
  for (const State& s : states) {
    out.push_back(agent.first_action(s));
  }
  return out;
}

}  // namespace

TEST_CASE("cli savedpolicy: acts as the trained agent's greedy policy and learns nothing",
          "[cli]") {
  const ScratchDir dir("saved_policy");
  // The threaded agent's checkpoint too: its planner, restored with the threads never started.
  const std::string train =
      "run --agent " +
      GENERATE(std::string("sarsa"), "qlearner", "qlearner --threaded --clock lockstep") +
      " --env mcar --deterministic --nstates 10 --epsilon 0.3 --seed 3";
  CAPTURE(train);
  const auto trained_run = dir.run(train + " --episodes 6 --out train.jsonl --save t.ckpt");
  CAPTURE(trained_run.err);
  REQUIRE(trained_run.exit_code == 0);
  const std::string file = (dir.path() / "t.ckpt").string();

  // The trained agent, loaded from the checkpoint as --load does: its planners' greedy actions.
  const Registry registry = builtin_registry();
  std::vector<std::string> train_args;
  {
    std::istringstream in(train + " --episodes 1");
    for (std::string w; in >> w;) {
      train_args.push_back(w);
    }
  }
  train_args.erase(train_args.begin());  // "run"
  const RunConfig train_cfg = parse_run_config(registry, train_args);
  Trial trained = make_trial(registry, train_cfg, 0);
  const RunCheckpoint saved = decode(read_file(file, kMaxCheckpointBytes), "t.ckpt");
  trained.agent->restore(saved.agent, "t.ckpt");
  const std::vector<State> states = probe_states();
  std::vector<Action> greedy;
  for (const State& s : states) {
    greedy.push_back(trained.agent->greedy_action(s));
  }

  const RunConfig frozen_cfg =
      parse_run_config(registry, {"--agent", "savedpolicy", "--env", "mcar", "--deterministic",
                                  "--episodes", "2", "--filename", file});
  Trial frozen = make_trial(registry, frozen_cfg, 0);
  CHECK(frozen.settings.at("agent").at("type") == "FrozenPolicy");
  CHECK(acts(*frozen.agent, states) == greedy);
  // Episodes with rewards change nothing: the same actions after them.
  frozen.run(TrialHooks{});
  CHECK(acts(*frozen.agent, states) == greedy);
  CHECK(!frozen.agent->checkpointable());

  // Greedy and frozen: two runs of the deterministic task write the same episodes.
  const std::string act =
      "run --agent savedpolicy --env mcar --deterministic --policy t.ckpt "
      "--episodes 2 --seed 9";
  REQUIRE(dir.run(act + " --out a.jsonl").exit_code == 0);
  REQUIRE(dir.run(act + " --out b.jsonl").exit_code == 0);
  const auto a = read_json_lines(dir.path() / "a.jsonl");
  const auto b = read_json_lines(dir.path() / "b.jsonl");
  REQUIRE(a.size() == 3);  // the config line and two episodes
  REQUIRE(b.size() == 3);
  CHECK(a[0].at("settings").at("agent").at("type") == "FrozenPolicy");
  for (std::size_t i = 1; i < 3; ++i) {
    CHECK(a[i].at("steps") == b[i].at("steps"));
    CHECK(a[i].at("return") == b[i].at("return"));
    CHECK(a[i].at("steps") == a[1].at("steps"));  // the same start, the same greedy path
  }

  check_usage_error(dir, "run --agent savedpolicy --env carrandom --filename t.ckpt --episodes 1",
                    "t.ckpt is a checkpoint of --env mcar, but this run is --env carrandom");
  check_usage_error(dir, "run --agent savedpolicy --env mcar --episodes 1",
                    "--agent savedpolicy needs --filename FILE");
  check_usage_error(dir, "run --agent savedpolicy --env mcar --filename none.ckpt --episodes 1",
                    "--filename none.ckpt");
  check_usage_error(dir, "run --agent savedpolicy --env mcar --filename train.jsonl --episodes 1",
                    "not an rtmba run checkpoint");
  check_usage_error(dir, "run --agent savedpolicy --env mcar --filename t.ckpt --epsilon 0.1",
                    "--epsilon applies only to");
}

TEST_CASE("cli savedpolicy: refuses a checkpoint of another shape or with an action history",
          "[cli]") {
  const ScratchDir dir("saved_policy_shape");
  const std::string car = " --env carrandom --hz 2 --clock lockstep --episodes 1";
  REQUIRE(dir.run("run --agent qlearner --nstates 3" + car + " --save q.ckpt --out q.jsonl")
              .exit_code == 0);
  // The brake's position as a fifth feature: another state size.
  check_usage_error(dir, "run --agent savedpolicy --filename q.ckpt --brake-position" + car,
                    "state size");
  REQUIRE(dir.run("run --agent savedpolicy --filename q.ckpt --out p.jsonl" + car).exit_code == 0);
  REQUIRE(dir.run("run --agent qlearner --nstates 3 --threaded" + car +
                  " --save th.ckpt --out th.jsonl")
              .exit_code == 0);
  REQUIRE(dir.run("run --agent savedpolicy --filename th.ckpt --out tp.jsonl" + car).exit_code ==
          0);
  CHECK(read_json_lines(dir.path() / "tp.jsonl").size() == 2);
  // Delayed UCT's planner keys on the state and the last actions, which the frozen policy does
  // not keep.
  REQUIRE(dir.run("run --agent texplore --planner delayed-uct --history 1 --nstates 4 --nmodels 1 "
                  "--rollouts 10 --max-depth 5" +
                  car + " --save d.ckpt --out d.jsonl")
              .exit_code == 0);
  check_usage_error(dir, "run --agent savedpolicy --filename d.ckpt" + car,
                    "holds a SequentialAgent agent of --planner delayed-uct, whose states carry "
                    "its action history");
}
