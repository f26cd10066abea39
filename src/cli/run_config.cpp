// SPDX-License-Identifier: MIT
#include "cli/run_config.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace rtmba::cli {
namespace {

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) {
    out += (out.empty() ? "" : ", ") + n;
  }
  return out;
}

template <class T>
std::string str(T x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

void at_least(double x, double lo, const std::string& option) {
  if (!(x >= lo)) {
    throw UsageError(option + " is " + str(x) + ", expected at least " + str(lo));
  }
}

void in_range(double x, double lo, double hi, const std::string& option, bool open_low = false) {
  if (!(open_low ? x > lo : x >= lo) || !(x <= hi)) {
    throw UsageError(option + " is " + str(x) + ", expected a value in " + (open_low ? "(" : "[") +
                     str(lo) + ", " + str(hi) + "]");
  }
}

// Refuses each given option that does not apply to what was chosen.
void only_for(const RunConfig& cfg,
              const std::vector<std::string>& options,
              bool applies,
              const std::string& where) {
  for (const std::string& o : options) {
    if (cfg.has(o) && !applies) {
      throw UsageError(o + " applies only to " + where + " (got --agent " + cfg.agent + " --env " +
                       cfg.env + ")");
    }
  }
}

}  // namespace

std::string RunConfig::effective_model() const {
  if (!model.empty()) {
    return model;
  }
  return agent == "rmax" ? "tabular" : "forest";
}

std::string RunConfig::effective_planner() const {
  if (planner.empty()) {
    return agent == "texplore" ? "parallel-uct" : "vi";
  }
  if (planner == "valueiteration") {
    return "vi";
  }
  if (planner == "paralleluct" || planner == "realtimeuct" || planner == "realtime-uct") {
    return "parallel-uct";
  }
  return planner;
}

bool RunConfig::runs_threaded() const {
  return threaded || (is_model_based() && effective_planner() == "parallel-uct");
}

void validate(const RunConfig& cfg) {
  const auto& agents = agent_names();
  if (std::find(agents.begin(), agents.end(), cfg.agent) == agents.end()) {
    throw UsageError("--agent is '" + cfg.agent + "', expected one of " + join(agents));
  }
  const auto& envs = env_names();
  if (std::find(envs.begin(), envs.end(), cfg.env) == envs.end()) {
    throw UsageError("--env is '" + cfg.env + "', expected one of " + join(envs));
  }
  if (cfg.agent == "pid" && !cfg.is_car()) {
    throw UsageError(
        "--agent pid is the car's PID baseline: expected --env car2to7, car7to2 or "
        "carrandom, got --env " +
        cfg.env);
  }
  const bool tabular = cfg.agent == "qlearner" || cfg.agent == "dyna";
  const bool model_based = cfg.is_model_based();
  only_for(cfg, {"--alpha", "--epsilon", "--initialvalue"}, tabular, "--agent qlearner or dyna");
  only_for(cfg, {"--nstates", "--gamma"}, tabular || model_based,
           "the learning agents (qlearner, dyna, texplore, modelbased, rmax)");
  only_for(cfg, {"--k"}, cfg.agent == "dyna", "--agent dyna");
  only_for(cfg, {"--model", "--planner"}, model_based, "--agent texplore, modelbased or rmax");
  only_for(cfg, {"--threaded", "--planner-threads"}, tabular || model_based,
           "the learning agents (qlearner, dyna, texplore, modelbased, rmax)");
  if (model_based) {
    const auto& models = model_names();
    if (std::find(models.begin(), models.end(), cfg.effective_model()) == models.end()) {
      throw UsageError("--model is '" + cfg.model + "', expected one of " + join(models));
    }
    const auto& planners = planner_names();
    if (!cfg.planner.empty() &&
        std::find(planners.begin(), planners.end(), cfg.planner) == planners.end()) {
      throw UsageError("--planner is '" + cfg.planner + "', expected one of " + join(planners));
    }
  }
  const bool uct = model_based && cfg.effective_planner() != "vi";
  const bool forest = model_based && cfg.effective_model() == "forest";
  const bool paced = cfg.runs_threaded() || uct;
  only_for(cfg, {"--actrate"}, paced, "UCT planners and threaded agents");
  only_for(cfg, {"--lambda"}, uct, "the UCT planners (--planner uct or parallel-uct)");
  only_for(cfg, {"--rollouts"}, uct && !cfg.runs_threaded(),
           "the sequential UCT planner (--planner uct; a threaded agent plans for 1/actrate s)");
  only_for(cfg, {"--nmodels"}, forest, "--model forest");
  only_for(cfg, {"--m"}, model_based && cfg.effective_model() == "tabular", "--model tabular");
  if (!cfg.runs_threaded()) {
    only_for(cfg, {"--planner-threads"}, false, "threaded agents (--threaded or parallel-uct)");
  }
  in_range(cfg.actrate, 0.0, kMaxActRate, "--actrate", /*open_low=*/true);
  if (cfg.rollouts) {
    at_least(static_cast<double>(*cfg.rollouts), 1, "--rollouts");
  }
  in_range(cfg.lambda, 0.0, 1.0, "--lambda");
  in_range(cfg.nmodels, 1, 100, "--nmodels");
  at_least(cfg.m, 1, "--m");
  in_range(cfg.planner_threads, 1, kMaxPlannerThreads, "--planner-threads");
  only_for(cfg, {"--deterministic", "--stochastic", "--delay"}, !cfg.is_car(), "--env mcar");
  only_for(cfg, {"--lag", "--nolag", "--hz", "--reference-timing"}, cfg.is_car(),
           "the car environments (car2to7, car7to2, carrandom)");

  if (cfg.nstates) {
    at_least(*cfg.nstates, 1, "--nstates");
  }
  in_range(cfg.alpha, 0.0, 1.0, "--alpha", /*open_low=*/true);
  in_range(cfg.epsilon, 0.0, 1.0, "--epsilon");
  in_range(cfg.gamma, 0.0, 1.0, "--gamma");
  if (!std::isfinite(cfg.initial_value)) {
    throw UsageError("--initialvalue is " + str(cfg.initial_value) + ", expected a finite number");
  }
  at_least(static_cast<double>(cfg.k), 0, "--k");
  at_least(cfg.delay, 0, "--delay");
  if (!(std::isfinite(cfg.hz) && cfg.hz > 0.0)) {
    throw UsageError("--hz is " + str(cfg.hz) + ", expected a positive finite number");
  }
  at_least(cfg.episodes, 1, "--episodes");
  at_least(cfg.trials, 1, "--trials");
  if (cfg.seed < 0) {
    throw UsageError("--seed is " + str(cfg.seed) + ", expected at least 0");
  }
  if (cfg.out.empty()) {
    throw UsageError("--out is empty, expected a file name or - for stdout");
  }
  if (!cfg.trace.empty() && (cfg.trace == cfg.out || cfg.trace == "-")) {
    throw UsageError("--trace is '" + cfg.trace + "', expected a file other than --out (" +
                     cfg.out + ") and other than stdout");
  }
}

}  // namespace rtmba::cli
