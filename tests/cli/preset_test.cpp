// SPDX-License-Identifier: MIT
// The presets of `rtmba run --preset` (paper, car, car-lag, many-features): the committed paper and
// benchmark runs' config lines are reproduced value for value, the best measured preset is the
// default for its task, an explicit option overrides a preset's value, and the library's
// TexploreOptions constructors agree with the CLI's presets.
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <rtmba/agent/texplore.hpp>

#include "cli/app.hpp"
#include "cli/cli_helpers.hpp"
#include "cli/output.hpp"
#include "cli/registry.hpp"
#include "cli/trial.hpp"

using rtmba::test::check_usage_error;
using rtmba::test::CliResult;
using rtmba::test::ScratchDir;

namespace {

using Json = nlohmann::json;

// Committed config lines (the first line of each file), without the fields the command adds
// beside config_json (out, save, checkpoint_every, loaded_from, and the segment runner's
// "segments"):
// benchmarks/paper/results/car_2to7/rtmba_20hz.t0.jsonl (the paper figure, commit 01bdae6),
const char* const k2to7 =
    R"json({"type":"config","version":"0.1.0","commit":"01bdae62a1dbce2aef6bf7d0172076742722bc6c","dirty":true,"command":"run","agent":"texplore","env":"car2to7","episodes":10,"trials":1,"seed":1,"seeds":"trial t: env derive_seed(seed, 2t), agent derive_seed(seed, 2t+1)","clock":"realtime","clock_hz":20.0,"speedup":1.0,"trace":null,"lag":false,"hz":20.0,"start_velocity":2.0,"target_velocity":7.0,"model":"forest","planner":"parallel-uct","gamma":0.99,"nstates":null,"actrate":20.0,"lambda":0.1,"rollouts":null,"nmodels":5,"threaded":true,"planner_threads":1,"settings":{"env_seed":4526406653003451538,"agent_seed":17797511264756998531,"env":{"type":"CarVelocity","task":"car2to7","start_velocity":2.0,"target_velocity":7.0,"control_hz":20.0,"episode_seconds":10.0,"brake_lag":false,"max_steps":200},"agent":{"family":"texplore","model":"forest","nmodels":5,"planner":"parallel-uct","gamma":0.99,"state_space":[{"lo":-0.25,"hi":12.25,"bins":25},{"lo":-0.05,"hi":12.05,"bins":121},{"lo":-0.05,"hi":0.45,"bins":5},{"lo":-0.05,"hi":1.05,"bins":11}],"lambda":0.1,"actrate":20.0,"type":"ThreadedRTMBA<RandomForest, UCT>","planner_threads":1}}})json";
// benchmarks/paper/results/car_decisive_known/car_random/rtmba.t0.jsonl (commit 58edf3c),
const char* const kKnown =
    R"json({"type":"config","version":"0.1.0","commit":"58edf3cadf0a3977ccf572fb3e168e3a09f33be0","dirty":false,"command":"run","agent":"texplore","env":"carrandom","episodes":200,"trials":1,"seed":1,"seeds":"trial t: env derive_seed(seed, 2t), agent derive_seed(seed, 2t+1)","clock":"realtime","clock_hz":20.0,"speedup":1.0,"trace":null,"lag":false,"hz":20.0,"start_velocity":null,"target_velocity":null,"model":"forest","planner":"parallel-uct","gamma":0.99,"nstates":null,"known_reward":true,"actrate":10.0,"lambda":0.1,"uct_query":"actual","rollouts":null,"ucb_constant":null,"nmodels":5,"max_experiences":0,"threaded":true,"planner_threads":1,"settings":{"env_seed":4526406653003451538,"agent_seed":17797511264756998531,"env":{"type":"CarVelocity","task":"carrandom","start_velocity":null,"target_velocity":null,"control_hz":20.0,"episode_seconds":10.0,"brake_lag":false,"max_steps":200},"agent":{"family":"texplore","model":"forest","known_reward":true,"nmodels":5,"max_experiences":0,"planner":"parallel-uct","gamma":0.99,"state_space":[{"lo":-0.25,"hi":12.25,"bins":25},{"lo":-0.05,"hi":12.05,"bins":121},{"lo":-0.05,"hi":0.45,"bins":5},{"lo":-0.05,"hi":1.05,"bins":11}],"lambda":0.1,"uct_query":"actual","actrate":10.0,"type":"ThreadedRTMBA<RandomForest, UCT>","planner_threads":1}}})json";
// benchmarks/paper/results/car_decisive_lag_root/car_random/rtmba_lag.t0.jsonl (commit d6a3252).
const char* const kLagRoot =
    R"json({"type":"config","version":"0.1.0","commit":"d6a32523a93048e9a29ced56519b3119c8c51081","dirty":false,"command":"run","agent":"texplore","env":"carrandom","episodes":200,"trials":1,"seed":1,"seeds":"trial t: env derive_seed(seed, 2t), agent derive_seed(seed, 2t+1)","clock":"realtime","clock_hz":20.0,"speedup":1.0,"trace":null,"lag":true,"brake_position":true,"brake_velocity":false,"hz":20.0,"start_velocity":null,"target_velocity":null,"model":"forest","planner":"parallel-uct","gamma":0.99,"nstates":null,"known_reward":true,"actrate":10.0,"lambda":0.1,"max_depth":20,"root_tries":5,"uct_query":"actual","initial_values":"bound","rollouts":null,"ucb_constant":10.0,"nmodels":5,"max_experiences":0,"threaded":true,"planner_threads":1,"settings":{"env_seed":4526406653003451538,"agent_seed":17797511264756998531,"env":{"type":"CarVelocity","task":"carrandom","start_velocity":null,"target_velocity":null,"control_hz":20.0,"episode_seconds":10.0,"brake_lag":true,"observe_brake_position":true,"observe_brake_velocity":false,"max_steps":200},"agent":{"family":"texplore","model":"forest","known_reward":true,"nmodels":5,"max_experiences":0,"planner":"parallel-uct","gamma":0.99,"state_space":[{"lo":-0.25,"hi":12.25,"bins":25},{"lo":-0.05,"hi":12.05,"bins":121},{"lo":-0.05,"hi":0.45,"bins":5},{"lo":-0.05,"hi":1.05,"bins":11},{"lo":-0.05,"hi":1.05,"bins":11}],"lambda":0.1,"max_depth":20,"root_tries":5,"uct_query":"actual","initial_values":"bound","actrate":10.0,"type":"ThreadedRTMBA<RandomForest, UCT>","planner_threads":1}}})json";

// The config line `rtmba run <args>` writes (before its first episode).
Json config_of(const std::vector<std::string>& args) {
  const rtmba::cli::Registry registry = rtmba::cli::builtin_registry();
  const rtmba::cli::RunConfig cfg = rtmba::cli::parse_run_config(registry, args);
  const rtmba::cli::Trial trial = rtmba::cli::make_trial(registry, cfg, 0);
  return Json::parse(rtmba::cli::config_json(registry, cfg, trial.settings).dump());
}

// Checks that every field of `committed` has the same value in `now`, recursively, except the
// build's commit and dirty flag (and --out, stripped above). Fields of `now` that `committed`
// lacks did not exist then (an option added since, the preset's own keys).
void check_reproduces(const Json& committed, const Json& now, const std::string& path = "") {
  if (!committed.is_object() || !now.is_object()) {
    CAPTURE(path);
    CHECK(committed == now);
    return;
  }
  for (const auto& [key, value] : committed.items()) {
    if (path.empty() && (key == "commit" || key == "dirty")) {
      continue;
    }
    const std::string sub = path + "/" + key;
    CAPTURE(sub);
    REQUIRE(now.contains(key));
    check_reproduces(value, now.at(key), sub);
  }
}

}  // namespace

TEST_CASE("cli: --preset paper reproduces the committed paper run's config line", "[cli]") {
  // fig_car_2to7.sh's RTMBA series.
  const Json now = config_of({"--preset", "paper", "--agent", "texplore", "--actrate", "20",
                              "--env", "car2to7", "--episodes", "10", "--seed", "1"});
  CHECK(now.at("preset") == "paper");
  check_reproduces(Json::parse(k2to7), now);
  // The paper's values of every option a preset sets, on the config line: a preset that changed
  // one would change a paper figure.
  CHECK(now.at("preset_values") == Json{{"known_reward", false},
                                        {"brake_position", false},
                                        {"ucb_constant", nullptr},
                                        {"max_depth", 200},
                                        {"initial_values", "optimistic"},
                                        {"root_tries", 0},
                                        {"max_new_cells", 0},
                                        {"root_min_rollouts", 0},
                                        {"plan_ahead", false}});
  // With the known reward given, paper is the setting of the decisive known-reward run.
  const Json known = config_of({"--preset", "paper", "--known-reward", "--agent", "texplore",
                                "--env", "carrandom", "--episodes", "200", "--seed", "1"});
  check_reproduces(Json::parse(kKnown), known);
  CHECK(known.at("preset_values").contains("known_reward") == false);  // given: left out
}

TEST_CASE("cli: texplore on the car runs the best measured preset unless told --preset", "[cli]") {
  // No tuning flags: the decisive benchmarks' settings, value for value.
  const Json car =
      config_of({"--agent", "texplore", "--env", "carrandom", "--episodes", "200", "--seed", "1"});
  CHECK(car.at("preset") == "car");
  check_reproduces(Json::parse(kKnown), car);
  CHECK(car.at("preset_values").at("known_reward") == true);
  const Json lag = config_of(
      {"--agent", "texplore", "--env", "carrandom", "--lag", "--episodes", "200", "--seed", "1"});
  CHECK(lag.at("preset") == "car-lag");
  check_reproduces(Json::parse(kLagRoot), lag);
  CHECK(lag.at("preset_values") == Json{{"known_reward", true},
                                        {"brake_position", true},
                                        {"ucb_constant", 10.0},
                                        {"max_depth", 20},
                                        {"initial_values", "bound"},
                                        {"root_tries", 5},
                                        {"max_new_cells", 0},
                                        {"root_min_rollouts", 0},
                                        {"plan_ahead", false}});
  // Elsewhere, and for the agents the car presets were not measured with: paper.
  CHECK(config_of({"--agent", "texplore", "--env", "mcar"}).at("preset") == "paper");
  const Json pid = config_of({"--agent", "pid", "--env", "carrandom", "--lag"});
  CHECK(pid.at("preset") == "paper");
  CHECK(pid.at("brake_position") == false);
  const Json q = config_of({"--agent", "qlearner", "--env", "car2to7", "--lag"});
  CHECK(q.at("preset") == "paper");
  CHECK(q.at("preset_values") == Json{{"brake_position", false}});
}

TEST_CASE("cli: a preset sets only what the run accepts, and an explicit option wins", "[cli]") {
  // rmax plans with value iteration: car-lag's UCT values do not apply to it.
  const Json rmax = config_of({"--agent", "rmax", "--env", "car2to7", "--lag", "--preset",
                               "car-lag", "--hz", "1", "--clock", "lockstep"});
  CHECK(rmax.at("preset_values") == Json{{"known_reward", true}, {"brake_position", true}});
  CHECK(rmax.contains("root_tries") == false);
  // An explicit option keeps its value, and preset_values leaves it out.
  const Json lag = config_of({"--agent", "texplore", "--env", "carrandom", "--lag", "--root-tries",
                              "2", "--ucb-constant", "3"});
  CHECK(lag.at("preset") == "car-lag");
  CHECK(lag.at("root_tries") == 2);
  CHECK(lag.at("ucb_constant") == 3.0);
  CHECK(lag.at("max_depth") == 20);
  CHECK(lag.at("preset_values").contains("root_tries") == false);
  CHECK(lag.at("preset_values").contains("ucb_constant") == false);
  CHECK(lag.at("preset_values").at("max_depth") == 20);
  // A flag given off (--flag=false) is off, and the preset leaves it off.
  const Json off =
      config_of({"--agent", "texplore", "--env", "carrandom", "--lag", "--brake-position=false"});
  CHECK(off.at("preset") == "car-lag");
  CHECK(off.at("brake_position") == false);
  CHECK(off.at("preset_values").contains("brake_position") == false);
  CHECK(off.at("settings").at("agent").at("state_space").size() == 4);
  const Json on =
      config_of({"--agent", "texplore", "--env", "carrandom", "--lag", "--brake-position=true"});
  CHECK(on.at("brake_position") == true);
  CHECK(on.at("settings").at("agent").at("state_space").size() == 5);
  // --preset paper on the lagged car: the reference's agent, the brake's position unobserved.
  const Json paper =
      config_of({"--agent", "texplore", "--env", "carrandom", "--lag", "--preset", "paper"});
  CHECK(paper.at("known_reward") == false);
  CHECK(paper.at("brake_position") == false);
  CHECK(paper.at("ucb_constant").is_null());
  CHECK(paper.at("root_tries") == 0);
  CHECK(paper.at("settings").at("agent").at("state_space").size() == 4);
}

TEST_CASE("cli: many-features explores with the novelty bonus where the model is the forest",
          "[cli]") {
  const auto explore_of = [](const Json& j) { return j.at("settings").at("agent").at("explore"); };
  const Json many = config_of(
      {"--agent", "texplore", "--env", "mcar", "--preset", "many-features", "--planner", "uct"});
  CHECK(explore_of(many) == "variancenovelty");
  CHECK(many.at("settings").at("agent").at("n") == 0.05);
  CHECK(many.at("settings").at("agent").at("v") == 0.0);
  CHECK(many.at("preset_values").at("explore") == "variancenovelty");
  CHECK(many.at("preset_values").at("n") == 0.05);
  // The other presets leave the agent's own exploration.
  const Json paper =
      config_of({"--agent", "texplore", "--env", "mcar", "--preset", "paper", "--planner", "uct"});
  CHECK(explore_of(paper) == "greedy");
  CHECK_FALSE(paper.at("preset_values").contains("explore"));
  // R-Max's tabular model explores as R-Max does; the bonus is not set on it.
  const Json rmax = config_of({"--agent", "rmax", "--env", "mcar", "--preset", "many-features"});
  CHECK(explore_of(rmax) == "unknown");
  CHECK_FALSE(rmax.at("preset_values").contains("explore"));
  CHECK_FALSE(rmax.at("preset_values").contains("n"));
  // An explicit --explore wins, and the bonus weights then do not apply.
  const Json greedy = config_of({"--agent", "texplore", "--env", "mcar", "--preset",
                                 "many-features", "--planner", "uct", "--explore", "greedy"});
  CHECK(explore_of(greedy) == "greedy");
  CHECK_FALSE(greedy.at("preset_values").contains("explore"));
  CHECK_FALSE(greedy.at("preset_values").contains("n"));
}

TEST_CASE("cli: a preset's exploration mode is set where the configuration explores that way",
          "[cli]") {
  rtmba::cli::Registry registry = rtmba::cli::builtin_registry();
  rtmba::TexploreOptions eps = rtmba::TexploreOptions::paper();
  eps.explore = rtmba::ExploreMode::kEpsilonGreedy;
  eps.epsilon = 0.25;
  rtmba::TexploreOptions unknown = rtmba::TexploreOptions::paper();
  unknown.explore = rtmba::ExploreMode::kUnknown;
  registry.add_preset({"eps", "test", rtmba::cli::texplore_preset_values(false, false, eps), {}});
  registry.add_preset(
      {"unknown", "test", rtmba::cli::texplore_preset_values(false, false, unknown), {}});
  const auto agent_of = [&registry](const std::vector<std::string>& args) {
    const rtmba::cli::RunConfig cfg = rtmba::cli::parse_run_config(registry, args);
    const rtmba::cli::Trial trial = rtmba::cli::make_trial(registry, cfg, 0);
    return Json::parse(rtmba::cli::config_json(registry, cfg, trial.settings).dump());
  };
  const Json texplore_eps =
      agent_of({"--agent", "texplore", "--env", "mcar", "--preset", "eps", "--planner", "uct"});
  CHECK(texplore_eps.at("settings").at("agent").at("explore") == "epsilongreedy");
  CHECK(texplore_eps.at("settings").at("agent").at("epsilon") == 0.25);
  CHECK(texplore_eps.at("preset_values").at("epsilon") == 0.25);
  // The tabular model explores only as R-Max does: epsilon-greedy is not set on it, its own
  // mode is.
  const Json rmax_eps = agent_of({"--agent", "rmax", "--env", "mcar", "--preset", "eps"});
  CHECK(rmax_eps.at("settings").at("agent").at("explore") == "unknown");
  CHECK_FALSE(rmax_eps.at("preset_values").contains("explore"));
  CHECK_FALSE(rmax_eps.at("preset_values").contains("epsilon"));
  const Json rmax_unknown = agent_of({"--agent", "rmax", "--env", "mcar", "--preset", "unknown"});
  CHECK(rmax_unknown.at("preset_values").at("explore") == "unknown");
  // R-Max-style exploration is a bonus, which both forests take through an Exploration model.
  for (const char* model : {"forest", "m5tree"}) {
    CAPTURE(model);
    const Json j = agent_of({"--agent", "texplore", "--env", "mcar", "--preset", "unknown",
                             "--planner", "uct", "--model", model});
    CHECK(j.at("settings").at("agent").at("explore") == "unknown");
    CHECK(j.at("preset_values").at("explore") == "unknown");
    CHECK(j.at("settings").at("agent").at("type") ==
          std::string("SequentialAgent<Exploration<") +
              (std::string(model) == "forest" ? "RandomForest" : "M5Forest") + ">, UCT>");
  }
  // An explicit --explore the tabular model cannot take is refused, with the usual message.
  CHECK_THROWS_WITH(
      agent_of({"--agent", "rmax", "--env", "mcar", "--explore", "epsilongreedy"}),
      Catch::Contains("--explore epsilongreedy: --model tabular explores as R-Max does"));
}

TEST_CASE("cli: the CLI's presets are the library's TexploreOptions constructors", "[cli]") {
  const auto check = [](const std::string& preset, const rtmba::TexploreOptions& o) {
    CAPTURE(preset);
    const Json j = config_of({"--agent", "texplore", "--env", "carrandom", "--lag", "--preset",
                              preset, "--planner", "uct"});
    if (o.uct.ucb_constant) {
      CHECK(j.at("ucb_constant") == *o.uct.ucb_constant);
    } else {
      CHECK(j.at("ucb_constant").is_null());
    }
    CHECK(j.at("max_depth") == o.uct.max_depth);
    CHECK(j.at("root_tries") == o.uct.root_tries);
    CHECK(j.at("max_new_cells") == o.uct.max_new_cells);
    CHECK(j.at("root_min_rollouts") == o.uct.root_min_rollouts);
    CHECK(j.at("initial_values") ==
          (o.initial_values == rtmba::InitialValues::kReturnBound    ? "bound"
           : o.initial_values == rtmba::InitialValues::kLowestReturn ? "lowest"
                                                                     : "optimistic"));
    CHECK(j.at("lambda") == o.uct.lambda);
    CHECK(j.at("gamma") == o.uct.gamma);
    CHECK(j.at("uct_query") ==
          (o.uct.query == rtmba::QueryPoint::kCellCenter ? "center" : "actual"));
    CHECK(j.at("nmodels") == o.forest.num_trees);
  };
  check("paper", rtmba::TexploreOptions::paper());
  check("car", rtmba::TexploreOptions::car());
  check("car-lag", rtmba::TexploreOptions::car_lag());
  check("many-features", rtmba::TexploreOptions::many_features());
  // plan_ahead is the threaded agent's, and no preset sets it (docs/models.md#many-features).
  for (const auto& [preset, o] :
       {std::pair{"paper", rtmba::TexploreOptions::paper()},
        std::pair{"many-features", rtmba::TexploreOptions::many_features()}}) {
    CAPTURE(preset);
    const Json j = config_of(
        {"--agent", "texplore", "--env", "mcar", "--preset", preset, "--planner", "parallel-uct"});
    CHECK(j.at("threaded") == true);
    CHECK(j.at("plan_ahead") == o.plan_ahead);
    CHECK(j.at("preset_values").at("plan_ahead") == false);
  }
  CHECK_FALSE(rtmba::TexploreOptions::many_features().plan_ahead);
  CHECK_FALSE(rtmba::TexploreOptions::paper().plan_ahead);
  // The reference's defaults are the paper's.
  CHECK(rtmba::TexploreOptions::paper().uct.max_depth == rtmba::UCTConfig{}.max_depth);
  CHECK(rtmba::TexploreOptions::car_lag().uct.root_tries == 5);
}

TEST_CASE("cli: --preset names a preset, --help lists them and --help-all the study options",
          "[cli]") {
  ScratchDir dir("preset");
  const CliResult bad =
      check_usage_error(dir, "run --agent texplore --env mcar --preset fast",
                        "--preset is 'fast', expected one of paper, car, car-lag, many-features");
  CHECK(bad.out.empty());
  const CliResult help = dir.run("run --help");
  REQUIRE(help.exit_code == 0);
  CHECK(help.out.find("--preset NAME") != std::string::npos);
  for (const char* name : {"paper:", "car:", "car-lag:", "many-features:", "--help-all"}) {
    CAPTURE(name);
    CHECK(help.out.find(name) != std::string::npos);
  }
  const CliResult all = dir.run("run --help-all");
  REQUIRE(all.exit_code == 0);
  CHECK(all.out.find("Study options") != std::string::npos);
  for (const char* knob :
       {"--brake-velocity", "--uct-query", "--initial-values", "--max-depth", "--root-tries"}) {
    CAPTURE(knob);
    CHECK(help.out.find("  " + std::string(knob) + " ") == std::string::npos);
    CHECK(all.out.find("  " + std::string(knob) + " ") != std::string::npos);
  }
  CHECK(help.out.find("Study options") == std::string::npos);
  CHECK(all.out.find("car_study") == std::string::npos);
}

TEST_CASE("cli: a checkpoint resumes when the values match, whichever preset set them", "[cli]") {
  ScratchDir dir("preset_checkpoint");
  const std::string run =
      "run --agent texplore --planner uct --rollouts 5 --env carrandom --hz 2 --clock lockstep "
      "--seed 4 --episodes 1";
  REQUIRE(dir.run(run + " --save c.ckpt --out a.jsonl").exit_code == 0);  // preset car
  // paper with the known reward given is the same run.
  CHECK(dir.run(run + " --preset paper --known-reward --load c.ckpt --out b.jsonl").exit_code == 0);
  check_usage_error(dir, run + " --preset paper --load c.ckpt --out d.jsonl",
                    "known_reward is true in the checkpoint but false in this run");
}
