// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The limits of rtmba's numeric settings, in one table: each is a Limit (lowest and
/// highest value, each end inclusive or exclusive) in namespace rtmba::limits, checked by the
/// components' config checks (detail::check_limit) and by the `rtmba` command's options alike, so
/// that both refuse the same values with the same message, "gamma is 1, expected a value in
/// [0, 1)". Every limit also excludes the values that cannot finish: a discount of 1 where a
/// planner needs less, a per-step budget that does not fit the clock, counts that overflow or
/// exhaust memory. docs/limits.md lists the table.

#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <type_traits>

#include <rtmba/defaults.hpp>
#include <rtmba/types.hpp>

namespace rtmba {

/// @brief The accepted values of one numeric setting: from `lo` to `hi`, each end included
/// unless marked open.
template <class T>
struct Limit {
  static_assert(std::is_arithmetic_v<T>, "a Limit bounds a number");
  T lo{};                ///< the lowest accepted value (excluded if lo_open)
  T hi{};                ///< the highest accepted value (excluded if hi_open)
  bool lo_open = false;  ///< lo itself is refused
  bool hi_open = false;  ///< hi itself is refused

  /// @brief Whether `x` is inside (NaN never is).
  [[nodiscard]] constexpr bool contains(T x) const {
    return (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
  }
};

/// @brief `x` as rtmba's messages print it: integers in full ("18446744073709551615",
/// "100000"), other numbers in their shortest form that reads back exactly ("0.99", "1e-12").
template <class T>
[[nodiscard]] std::string format_number(T x) {
  if constexpr (std::is_integral_v<T>) {
    return std::to_string(x);
  } else {
    if (std::isfinite(x) && x == std::trunc(x) && std::fabs(x) < 1e15) {
      return std::to_string(static_cast<std::int64_t>(x));
    }
    if (std::isnan(x)) {
      return "nan";
    }
    if (std::isinf(x)) {
      return x > 0 ? "inf" : "-inf";
    }
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, x);
    return std::string(buf, r.ptr);
  }
}

/// @brief The interval of `limit` in mathematical notation: "[0, 1)", "(0, 100000]".
template <class T>
[[nodiscard]] std::string describe(const Limit<T>& limit) {
  // Appended piece by piece: g++ 12 at -O3 reports a false -Wrestrict for `"(" + std::string&&`.
  std::string s(limit.lo_open ? "(" : "[");
  s += format_number(limit.lo);
  s += ", ";
  s += format_number(limit.hi);
  s += limit.hi_open ? ")" : "]";
  return s;
}

/// @brief The message for a value outside its limit: "<what> is <x>, expected a value in
/// <interval>", e.g. "gamma is 1, expected a value in [0, 1)".
template <class T>
[[nodiscard]] std::string limit_message(std::string_view what, T x, const Limit<T>& limit) {
  return std::string(what) + " is " + format_number(x) + ", expected a value in " + describe(limit);
}

namespace detail {

/// @brief Throws std::invalid_argument "<where>: <limit_message>" unless `limit` contains `x`.
/// `x` converts to the limit's type without narrowing (an int to an int64 limit).
template <class T>
void check_limit(std::type_identity_t<T> x,
                 const Limit<T>& limit,
                 std::string_view what,
                 std::string_view where) {
  if (!limit.contains(x)) {
    throw std::invalid_argument(std::string(where) + ": " + limit_message(what, x, limit));
  }
}

}  // namespace detail

/// @brief The table of limits. Each names the settings it bounds; the `rtmba` option of the same
/// setting uses the same limit (docs/limits.md).
namespace limits {

// ---- discounts, rates and probabilities --------------------------------------------------------

/// @brief A discount factor where a planner stops without one below 1 (Q-learning, Dyna, UCT
/// with an explicit exploration constant): QLearningConfig::gamma, UCTConfig::gamma.
inline constexpr Limit<double> kDiscount{0.0, 1.0};
/// @brief A discount factor where the planner needs one below 1 to converge or to bound its
/// values: ValueIterationConfig::gamma, TabularModelConfig::gamma, UCTConfig::gamma with the
/// derived exploration constant (2 * span / (1 - gamma)); `rtmba run --gamma` of the model-based
/// families.
inline constexpr Limit<double> kDiscountBelowOne{0.0, 1.0, false, true};
/// @brief Q-learning's step size alpha (0 would learn nothing): QLearningConfig::alpha, --alpha.
inline constexpr Limit<double> kStepSize{0.0, 1.0, true, false};
/// @brief A probability or a fraction: epsilon (--epsilon), UCT's lambda (--lambda), the forest's
/// instance probability and tolerances.
inline constexpr Limit<double> kProbability{0.0, 1.0};

/// @brief The largest magnitude of an initial value (QLearningConfig::initial_value,
/// --initialvalue; ValueTable's q_init_lo and q_init_hi): any larger and one backup with a large
/// reward could overflow.
inline constexpr double kMaxInitialMagnitude = 1e12;
/// @brief An initial value.
inline constexpr Limit<double> kInitialValue{-kMaxInitialMagnitude, kMaxInitialMagnitude};
/// @brief UCT's exploration constant when given (UCTConfig::ucb_constant, --ucb-constant): as
/// large as an initial value, so that Q + c sqrt(ln N / n) stays finite.
inline constexpr Limit<double> kUcbConstant{0.0, kMaxInitialMagnitude};

/// @brief An exploration bonus weight (ExplorationConfig's v and n, `--v`, `--b`, `--n`): a
/// reward per step, so bounded like an initial value.
inline constexpr Limit<double> kExplorationBonus{0.0, kMaxInitialMagnitude};

// ---- work per step -----------------------------------------------------------------------------

/// @brief Dyna's replayed backups per step (DynaConfig::backups, --k): ten million take about a
/// second.
inline constexpr Limit<std::int64_t> kDynaBackups{0, 10'000'000};
/// @brief Dyna's backups per plan_step() (DynaConfig::batch).
inline constexpr Limit<std::int64_t> kDynaBatch{1, 10'000'000};
/// @brief UCT's rollouts per plan() (UCTConfig::max_rollouts_per_plan) and per step
/// (--rollouts).
inline constexpr Limit<std::int64_t> kRolloutsPerStep{1, 10'000'000};
/// @brief UCT's rollout depth (UCTConfig::max_depth): a rollout is max_depth + 1 model samples.
inline constexpr Limit<std::int64_t> kRolloutDepth{0, 100'000};
/// @brief UCT's rollouts per action that start each plan from a new state with the root's
/// action taken in turn (UCTConfig::root_tries, --root-tries): a million per action is more than
/// the largest per-step budget, and each such rollout is an ordinary one.
inline constexpr Limit<std::int64_t> kRootTries{0, 1'000'000};
/// @brief The rollouts of every action from the agent's real-valued state before it acts on their
/// mean returns (UCTConfig::root_min_rollouts, --root-min-rollouts); 0: act on the cell's values,
/// as the reference. A million per action is more than the largest per-step budget.
inline constexpr Limit<std::int64_t> kRootMinRollouts{0, 1'000'000};
/// @brief The actions a delayed-UCT state remembers (ActionHistory, --history): each one
/// multiplies the planning grid by |A| + 1 and adds |A| inputs to the model (the grid's own limit
/// of 2^40 cells may refuse a long history first).
inline constexpr Limit<std::int64_t> kHistory{0, 10};
/// @brief Value iteration's sweeps per plan() (ValueIterationConfig::max_sweeps).
inline constexpr Limit<std::int64_t> kSweeps{1, 1'000'000'000};

/// @brief The longest planning time of one step, in seconds (Budget::kMaxSeconds): 1/kActRate.lo.
inline constexpr double kMaxSecondsPerStep = 100.0;
/// @brief The planning time of one step, in seconds (TexploreOptions::seconds_per_step,
/// UCTConfig::default_plan_time): from one tick of the fastest clock to 100 s.
inline constexpr Limit<double> kSecondsPerStep{1.0 / kMaxClockHz, kMaxSecondsPerStep};
/// @brief A planner's default planning time per plan() in seconds (UCTConfig::default_plan_time).
inline constexpr Limit<double> kPlanSeconds{0.0, kMaxSecondsPerStep};
/// @brief A clock's rate in ticks per (wall) second: FixedRate's hz, RealTime's hz * speedup.
/// Its period must fit the clock's nanoseconds, and a step must finish.
inline constexpr Limit<double> kClockHz{1.0 / kMaxSecondsPerStep, kMaxClockHz};
/// @brief Actions per second of a real-time agent (--actrate): a sequential UCT agent plans
/// 1/actrate s per step, a paced clock ticks at this rate.
inline constexpr Limit<double> kActRate = kClockHz;
/// @brief How many times faster than wall time a paced world runs (RealTime's speedup,
/// --speedup).
inline constexpr Limit<double> kSpeedup{0.01, 1000.0};

// ---- sizes -------------------------------------------------------------------------------------

/// @brief Bins per feature of a uniform grid (--nstates); the grid as a whole is bounded by
/// StateSpace (2^63 - 1 cells) and by its users' tables (the planners' value tables hold only the
/// cells written, QLearning's table is dense).
inline constexpr Limit<std::int64_t> kGridBins{1, 1'000'000};
/// @brief Cells a planner's value table holds (ValueTableConfig::max_cells, UCTConfig::max_cells,
/// --max-cells); 0 holds every cell written, beyond the least recently written are evicted.
inline constexpr Limit<std::int64_t> kMaxCells{0, std::int64_t{1} << 40};
/// @brief Cells UCT's rollouts from one root add to its value table (UCTConfig::max_new_cells,
/// --max-new-cells); 0: every cell they pass, as the reference.
inline constexpr Limit<std::int64_t> kNewCellsPerRoot{0, 1'000'000};
/// @brief Trees per random forest (RandomForestConfig::num_trees, --nmodels).
inline constexpr Limit<std::int64_t> kForestTrees{1, 100};
/// @brief Visits before a (cell, action) of R-Max's tabular model is known
/// (TabularModelConfig::known_threshold, --m).
inline constexpr Limit<std::int64_t> kKnownThreshold{1, 1'000'000'000};
/// @brief Experiences a model keeps (RandomForestConfig::max_experiences,
/// TabularModelConfig::max_experiences, --max-experiences); 0 keeps all, as in the paper. The
/// forest numbers its experiences with 31-bit ids, so no cap above that can be reached.
inline constexpr Limit<std::int64_t> kMaxExperiences{0, 2'147'483'647};
/// @brief Planning threads of a ThreadedRTMBA (ThreadedConfig::planner_threads,
/// --planner-threads).
inline constexpr Limit<std::int64_t> kPlannerThreads{1, kMaxPlannerThreads};

// ---- experiments -------------------------------------------------------------------------------

/// @brief Steps of one episode (MountainCarConfig::max_steps, the car's episode_seconds *
/// control_hz, RunnerConfig::max_steps): a step count that fits an int.
inline constexpr Limit<std::int64_t> kEpisodeSteps{1, std::numeric_limits<int>::max()};
/// @brief Mountain Car's observation delay and two rooms' action delay in steps
/// (MountainCarConfig::delay, TwoRoomsConfig::delay, --delay), and the fault wrapper's observation
/// delay (FaultConfig::delay, --obs-delay): at most ten default episodes (each keeps that many
/// states or actions).
inline constexpr Limit<std::int64_t> kObservationDelay{0, 10'000};
/// @brief Sensor noise of the fault wrapper (FaultConfig::noise_fraction, --sensor-noise): the
/// standard deviation as a fraction of each feature's range, at most the whole range.
inline constexpr Limit<double> kSensorNoise{0.0, 1.0};
/// @brief Probability that a reading is dropped (FaultConfig::drop_rate, --drop-rate): below 1,
/// so that some reading gets through.
inline constexpr Limit<double> kDropRate{0.0, 1.0, false, true};
/// @brief Jitter of the real-time clock's period (BasicRealTime::set_period_jitter,
/// --period-jitter): each period is drawn uniformly within this fraction of the nominal one,
/// below 1 so that a period stays positive.
inline constexpr Limit<double> kPeriodJitter{0.0, 1.0, false, true};
/// @brief The SCHED_FIFO priority of the real-time runner's world thread
/// (BasicRealTime::set_thread_priority, RealtimePriority, --rt-priority): 0 leaves the thread's
/// policy alone, 1 to 99 are Linux's real-time priorities.
inline constexpr Limit<std::int64_t> kRealtimePriority{0, 99};
/// @brief Sectors of the stocks domain (StocksConfig::sectors, --nsectors): one action each, plus
/// one to do nothing. Value iteration's work per step grows with the actions: with the random
/// forest, 4 sectors of 3 stocks take about 7 minutes per 1000-step episode, 8 of 1 (the same
/// 16 features) over a minute per step.
inline constexpr Limit<std::int64_t> kStockSectors{1, 4};
/// @brief Stocks per sector of the stocks domain (StocksConfig::stocks_per_sector, --nstocks).
inline constexpr Limit<std::int64_t> kStocksPerSector{1, 15};
/// @brief Binary features of the stocks domain, sectors x (stocks per sector + 1): its grid has
/// 2^features cells (at most 65,536, the order of fuel world's 40,362).
inline constexpr Limit<std::int64_t> kStockFeatures{2, 16};
/// @brief Episodes of one run_episodes() call (RunnerConfig::episodes), which keeps one record
/// per episode in memory (with the agent's stats, about a kilobyte): at most about a gigabyte.
inline constexpr Limit<std::int64_t> kEpisodes{0, 1'000'000};
/// @brief Episodes per trial of `rtmba run` (--episodes).
inline constexpr Limit<std::int64_t> kRunEpisodes{1, kEpisodes.hi};
/// @brief Trials of `rtmba run` (--trials).
inline constexpr Limit<std::int64_t> kTrials{1, 1'000'000};
/// @brief Episodes between two checkpoints of `rtmba run` (--checkpoint-every).
inline constexpr Limit<std::int64_t> kCheckpointEvery{1, kEpisodes.hi};
/// @brief An experiment seed (--seed): every 64-bit value.
inline constexpr Limit<std::uint64_t> kSeed{0, std::numeric_limits<std::uint64_t>::max()};
/// @brief A fixed start or target velocity of the car's tasks in m/s
/// (CarVelocityConfig::start_velocity and target_velocity, --start-velocity, --target-velocity).
inline constexpr Limit<double> kCarVelocity{0.0, 11.0};
/// @brief The car's control rate in Hz (--hz): a 10-s episode has at least one step, and the
/// clock accepts the rate.
inline constexpr Limit<double> kCarControlHz{0.1, kMaxClockHz};

}  // namespace limits
}  // namespace rtmba
