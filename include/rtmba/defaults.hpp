// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The default parameters of rtmba's components, each defined once, in a header that
/// includes nothing heavy: the components' config structs take their defaults from here, and so
/// do the `rtmba` command's help text and its validation.
///
/// Unless noted, a default is the value of the authors' reference implementation of Hester,
/// Quinlan & Stone (ICRA 2012) or of the paper itself.

#include <cstdint>

namespace rtmba {

/// @brief The discount factor gamma of every learner and planner.
inline constexpr double kDefaultGamma = 0.99;

/// @brief Q-learning's step size alpha.
inline constexpr double kDefaultQAlpha = 0.3;
/// @brief The exploration rate epsilon of the epsilon-greedy behaviour policy.
inline constexpr double kDefaultQEpsilon = 0.1;
/// @brief The initial value Q0 of every (state, action) of Q-learning and Dyna.
inline constexpr double kDefaultQInitialValue = 0.0;

/// @brief Sarsa's eligibility-trace decay lambda (the reference's agent default, as UCT's).
inline constexpr double kDefaultSarsaLambda = 0.1;

/// @brief Dyna's k: replayed backups per plan() without an iteration budget.
inline constexpr std::int64_t kDefaultDynaBackups = 1000;
/// @brief Dyna's backups per plan_step().
inline constexpr std::int64_t kDefaultDynaBatch = 64;

/// @brief Trees per random forest (TEXPLORE's nmodels).
inline constexpr int kDefaultNumTrees = 5;
/// @brief Visits after which a (cell, action) of the tabular R-Max model is known (R-Max's M).
inline constexpr int kDefaultKnownThreshold = 5;

/// @brief UCT's eligibility-trace weight lambda.
inline constexpr double kDefaultUctLambda = 0.1;
/// @brief Actions per second of the reference's real-time agents (its `--actrate`): UCT plans
/// 1/kDefaultActRate s per step unless told otherwise.
inline constexpr double kDefaultActRate = 10.0;

/// @brief Planning threads of a ThreadedRTMBA (the paper runs one).
inline constexpr int kDefaultPlannerThreads = 1;
/// @brief The most planning threads a ThreadedRTMBA accepts.
inline constexpr int kMaxPlannerThreads = 64;

/// @brief Bins per feature of a uniform planning grid (the paper's 100 x 100 Mountain Car grid).
inline constexpr int kDefaultGridBins = 100;
/// @brief The fewest bins per feature default_grid_bins() gives.
inline constexpr int kMinDefaultGridBins = 5;

/// @brief Bins per feature of the default grid of an environment without its own grid, by its
/// number of features: kDefaultGridBins (the paper's) for one or two, else the most bins that
/// keep the grid within 10^4 cells, at least kMinDefaultGridBins (3 features: 21, 4: 10, 5: 6,
/// 6 and more: 5). A coarser grid generalises over more of the state space, which is what lets
/// the agent reach its goal at all beyond four features (docs/models.md#planning-memory).
[[nodiscard]] constexpr int default_grid_bins(int features) {
  if (features <= 2) {
    return kDefaultGridBins;
  }
  int bins = kMinDefaultGridBins;
  for (int b = bins + 1;; ++b) {
    std::int64_t cells = 1;
    for (int i = 0; i < features && cells <= 10'000; ++i) {
      cells *= b;
    }
    if (cells > 10'000) {
      break;
    }
    bins = b;
  }
  return bins;
}

static_assert(default_grid_bins(3) == 21 && default_grid_bins(4) == 10 &&
              default_grid_bins(5) == 6 && default_grid_bins(6) == 5 &&
              default_grid_bins(14) == 5 && default_grid_bins(2) == 100);
/// @brief The car's control rate in Hz (the paper's 20 Hz; the reference simulates 10 Hz).
inline constexpr double kDefaultCarHz = 20.0;

/// @brief The fastest rate a FixedRate clock accepts, in Hz.
inline constexpr double kMaxClockHz = 100000.0;

/// @brief The experiment seed of a run unless told otherwise (the reference's `--seed`).
inline constexpr std::uint64_t kDefaultExperimentSeed = 1;

}  // namespace rtmba
