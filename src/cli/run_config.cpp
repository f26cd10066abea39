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
  only_for(cfg, {"--nstates", "--alpha", "--epsilon", "--gamma", "--initialvalue"}, tabular,
           "--agent qlearner or dyna");
  only_for(cfg, {"--k"}, cfg.agent == "dyna", "--agent dyna");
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
