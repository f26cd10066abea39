// SPDX-License-Identifier: MIT
#pragma once
// The `rtmba run` configuration: every option of the command, with its default, in one struct,
// and the checks that refuse a bad one before anything is built or written.

#include <cstdint>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/model/tabular_model.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/q_learning.hpp>
#include <rtmba/planner/uct.hpp>

namespace rtmba::cli {

/// Bad command-line input: main() prints the message and exits with kExitUsage.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

inline constexpr int kExitUsage = 2;    ///< bad input: nothing was run or written
inline constexpr int kExitFailure = 1;  ///< the run failed after it started

inline constexpr int kDefaultEpisodes = 1000;     ///< the reference's --nepisodes default
inline constexpr int kDefaultTrials = 1;          ///< the reference runs one trial
inline constexpr std::uint64_t kDefaultSeed = 1;  ///< the reference's --seed default
inline constexpr int kDefaultMcarBins = 100;      ///< the paper's 100 x 100 Mountain Car grid
inline constexpr double kDefaultCarHz = 20.0;     ///< the paper's 20 Hz, 200 steps per episode
inline constexpr double kReferenceCarHz = 10.0;   ///< the reference's 10 Hz, 100 steps
inline constexpr double kDefaultActRate = 10.0;   ///< the reference's --actrate default
inline constexpr double kMaxActRate = 100000.0;   ///< FixedRate's upper limit

/// Every option of `rtmba run`. `given` holds the long names of the options that were given on
/// the command line, for the checks that an option applies to the chosen agent and environment.
struct RunConfig {
  std::string agent;  ///< qlearner | dyna | pid
  std::string env;    ///< mcar | car2to7 | car7to2 | carrandom

  // environment
  bool stochastic = true;     ///< mcar: the reference's default (rl.cc: stochastic = true)
  int delay = 0;              ///< mcar observation delay
  bool lag = false;           ///< car: brake lag
  double hz = kDefaultCarHz;  ///< car control rate

  // tabular learners (qlearner, dyna)
  std::optional<int> nstates;  ///< bins per feature; unset: 100 (mcar) or the car's own grid
  double alpha = kDefaultQAlpha;
  double epsilon = kDefaultQEpsilon;
  double gamma = kDefaultGamma;
  double initial_value = kDefaultQInitialValue;
  std::int64_t k = kDefaultDynaBackups;  ///< dyna backups per step

  // model-based learners (texplore, modelbased, rmax) and the threaded architecture
  std::string model;                     ///< forest | tabular; empty: the agent's default
  std::string planner;                   ///< vi | uct | parallel-uct; empty: the agent's default
  double actrate = kDefaultActRate;      ///< Hz: UCT's time per step, and a threaded agent's rate
  std::optional<std::int64_t> rollouts;  ///< UCT rollouts per step instead of 1/actrate seconds
  double lambda = UCTConfig{}.lambda;    ///< UCT eligibility-trace lambda
  int nmodels = kDefaultNumTrees;        ///< trees per forest
  int m = kDefaultKnownThreshold;        ///< tabular: visits before a state-action is known
  bool threaded = false;                 ///< run the agent as ThreadedRTMBA
  int planner_threads = kDefaultPlannerThreads;  ///< planning threads of a threaded agent

  // experiment
  int episodes = kDefaultEpisodes;
  int trials = kDefaultTrials;
  std::int64_t seed = static_cast<std::int64_t>(kDefaultSeed);  ///< at least 0
  std::string out = "-";                                        ///< "-" = stdout
  std::string trace;                                            ///< empty = no trace

  std::set<std::string> given;

  [[nodiscard]] bool has(const std::string& option) const { return given.count(option) > 0; }

  [[nodiscard]] bool is_car() const { return env != "mcar"; }

  [[nodiscard]] bool is_model_based() const {
    return agent == "texplore" || agent == "modelbased" || agent == "rmax";
  }

  /// The model actually used: --model, else the agent's default (rmax: tabular, else forest).
  [[nodiscard]] std::string effective_model() const;

  /// The planner actually used, canonical (vi, uct or parallel-uct): --planner with the
  /// reference's aliases resolved, else the agent's default (texplore: parallel-uct, as the
  /// reference's texplore agent; modelbased and rmax: vi).
  [[nodiscard]] std::string effective_planner() const;

  /// true if the agent runs as ThreadedRTMBA: --threaded, or --planner parallel-uct.
  [[nodiscard]] bool runs_threaded() const;
};

/// The names `--agent` accepts, in help order.
inline const std::vector<std::string>& agent_names() {
  static const std::vector<std::string> names{"qlearner", "dyna",       "texplore",
                                              "rmax",     "modelbased", "pid"};
  return names;
}

/// The names `--env` accepts, in help order.
inline const std::vector<std::string>& env_names() {
  static const std::vector<std::string> names{"mcar", "car2to7", "car7to2", "carrandom"};
  return names;
}

/// The names `--model` accepts.
inline const std::vector<std::string>& model_names() {
  static const std::vector<std::string> names{"forest", "tabular"};
  return names;
}

/// The names `--planner` accepts: vi, uct, parallel-uct and the reference's aliases
/// (docs/reference.md#experiment-runner).
inline const std::vector<std::string>& planner_names() {
  static const std::vector<std::string> names{
      "vi", "valueiteration", "uct", "parallel-uct", "paralleluct", "realtimeuct", "realtime-uct"};
  return names;
}

/// Throws UsageError naming the value and the limit for anything out of range or inconsistent.
void validate(const RunConfig& cfg);

}  // namespace rtmba::cli
