// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief One way to assemble an agent: the paper's TEXPLORE stack (random forest + UCT, run by
/// ThreadedRTMBA or by SequentialAgent) from a description of the task and a seed, and the
/// seed-stream layout every assembled agent follows.
///
/// Seed streams (docs/seeds.md). An experiment seed S gives trial t two seeds:
/// `derive_seed(S, 2t)` for the environment and `derive_seed(S, 2t + 1)` for the agent
/// (trial_seeds()). An agent seed A gives each component its own stream:
/// - `derive_seed(A, kAgentSeedStream)` (stream 0): the agent's config seed (SequentialAgent's
///   generator; ThreadedRTMBA's action thread and planning threads);
/// - `derive_seed(A, kModelSeedStream)` (stream 1): the model (the forest's bagging and splits);
/// - `derive_seed(A, kPlannerSeedStream)` (stream 2): the planner (UCT's or value iteration's
///   initial values).
/// The factories below, the `rtmba` command, the examples and the tests all use this layout, so
/// an agent built from the same agent seed makes the same draws wherever it is built.

#include <chrono>
#include <concepts>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/model/exploration.hpp>
#include <rtmba/model/known_reward.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>

namespace rtmba {

/// @brief Stream of an agent seed that seeds the agent itself (see the file comment).
inline constexpr std::uint64_t kAgentSeedStream = 0;
/// @brief Stream of an agent seed that seeds the model.
inline constexpr std::uint64_t kModelSeedStream = 1;
/// @brief Stream of an agent seed that seeds the planner.
inline constexpr std::uint64_t kPlannerSeedStream = 2;

/// @brief The seeds of one trial of an experiment.
struct TrialSeeds {
  std::uint64_t env = 0;    ///< the environment's own generator
  std::uint64_t agent = 0;  ///< the agent seed A, split into streams by the factories
};

/// @brief The seeds of trial `trial` (from 0) of experiment seed `seed`: environment
/// derive_seed(seed, 2 trial), agent derive_seed(seed, 2 trial + 1).
/// @throws std::invalid_argument if trial < 0.
[[nodiscard]] inline TrialSeeds trial_seeds(std::uint64_t seed, int trial) {
  if (trial < 0) {
    throw std::invalid_argument("trial_seeds: trial is " + std::to_string(trial) +
                                ", expected at least 0");
  }
  const auto t = static_cast<std::uint64_t>(trial);
  return TrialSeeds{derive_seed(seed, 2 * t), derive_seed(seed, 2 * t + 1)};
}

/// @brief What an agent needs to know about its task before it acts: the state bounds, the
/// reward range, the actions and the grid its planner and tabular parts discretize with.
/// The number of features is that of the bounds.
struct TaskDescription {
  FeatureBounds bounds;  ///< per-feature bounds of the state
  RewardRange rewards;   ///< one-step reward range
  int num_actions = 0;   ///< actions are [0, num_actions)
  StateSpace grid;       ///< the planning grid
  /// An upper bound on the discounted return from a state under any policy, given the state
  /// and the discount (CarVelocity::return_bound), when the task knows one, else empty;
  /// InitialValues::kReturnBound needs it. describe_task() takes the environment's.
  ReturnBound return_bound{};

  /// @brief The state size.
  [[nodiscard]] int num_features() const { return bounds.num_features(); }
};

/// @brief The description of `env` with the planning grid `grid`; with the environment's
/// return bound when it has one (`env.return_bound(state, gamma)`, e.g. CarVelocity's).
template <Environment E>
[[nodiscard]] TaskDescription describe_task(const E& env, StateSpace grid) {
  TaskDescription task{env.bounds(), env.reward_range(), env.num_actions(), std::move(grid)};
  if constexpr (requires(const State& s) {
                  { env.return_bound(s, 0.5) } -> std::convertible_to<double>;
                }) {
    task.return_bound = [env](const State& s, double gamma) { return env.return_bound(s, gamma); };
  }
  return task;
}

/// @brief The description of `env` with its own planning grid: `env.state_space()` when the
/// environment has one (Mountain Car: the paper's 100 x 100; the car: its per-feature grid),
/// else default_grid_bins(features) bins per feature over its bounds (the paper's 100 for one or
/// two features, coarser beyond).
template <Environment E>
[[nodiscard]] TaskDescription describe_task(const E& env) {
  if constexpr (requires {
                  { env.state_space() } -> std::convertible_to<StateSpace>;
                }) {
    return describe_task(env, StateSpace(env.state_space()));
  } else {
    return describe_task(
        env, StateSpace::uniform(env.bounds(), default_grid_bins(env.bounds().num_features())));
  }
}

/// @brief Where UCT's value table starts an untouched cell (TexploreOptions::initial_values).
enum class InitialValues {
  /// U(0, 0.01), as the reference: above every return when the rewards are negative, so every
  /// cell not yet visited looks best to the rollouts that reach it.
  kOptimistic,
  /// The task's upper bound on the return from the cell's centre (TaskDescription::return_bound,
  /// plus the same draw): still optimistic, so unvisited cells are still explored, but a cell far
  /// from the car's target no longer looks as good as one at it
  /// (docs/reference.md#uct-options-rtmba-adds). Needs TaskDescription::return_bound.
  kReturnBound,
  /// The task's lowest discounted return, rewards.min / (1 - gamma) (UCTConfig::q_init_lo, with
  /// the same draw above it): pessimistic, so a rollout values a state by the returns the model
  /// predicts from it, not by whether the table has seen its cell. With many features the grid
  /// has far more cells than the agent can visit, and optimistic unvisited cells draw every
  /// rollout to a new one (docs/models.md#many-features). Needs a discount below 1.
  kLowestReturn,
};

/// @brief How a model-based agent explores (the reference's `--explore`,
/// docs/reference.md#exploration).
enum class ExploreMode {
  /// Act greedily on the planner's values (TEXPLORE's default: its planner's optimistic values
  /// and UCB1 explore).
  kGreedy,
  /// Greedy, but with probability TexploreOptions::epsilon a uniformly random action (the
  /// agent's config epsilon).
  kEpsilonGreedy,
  /// R-Max style: an unknown state-action is a terminal step worth the largest reward / (1 -
  /// gamma) (an Exploration model, ExplorationBonus::kUnknown).
  kUnknown,
  /// TEXPLORE-VANIR: rewards gain v (1 - confidence) + n novelty (an Exploration model,
  /// ExplorationBonus::kVarianceNovelty); with v = n = 0 it is kGreedy, as in the reference.
  kVarianceNovelty,
};

/// @brief The settings of a TEXPLORE agent: UCT's and the forest's configs, the threaded agent's
/// and the agent seed. The sizes (features, actions) come from the task, the component seeds from
/// `seed` by the stream layout of this header.
struct TexploreOptions {
  /// UCT's settings (discount, lambda, rollout depth, root tries, exploration constant, query
  /// point, ...). Its `seed` is replaced by the planner stream of `seed`, its
  /// `default_plan_time` by seconds_per_step, and its `state_prior` by the task's return bound
  /// when initial_values is kReturnBound. Its discount must be below 1 unless ucb_constant is
  /// given (UCTConfig).
  UCTConfig uct{};
  /// Where UCT's value table starts an untouched cell (sets UCTConfig::state_prior).
  InitialValues initial_values = InitialValues::kOptimistic;
  /// UCT's planning time per step when a plan() budget sets no limit (sequential agent with
  /// Budget{}): 1/kDefaultActRate s, in limits::kSecondsPerStep.
  double seconds_per_step = 1.0 / kDefaultActRate;
  int planner_threads = kDefaultPlannerThreads;  ///< threaded agent: planning threads
  /// Threaded agent: plan from where the action taken leads (ThreadedConfig::plan_ahead); the
  /// sequential agent plans from its state before it acts there and ignores it.
  bool plan_ahead = false;
  /// The forest's settings; its `seed` is ignored (the model stream of `seed` is used).
  RandomForestConfig forest{};
  std::uint64_t seed = kDefaultExperimentSeed;  ///< the agent seed A
  /// How the agent explores (kUnknown and kVarianceNovelty with a positive weight need the model
  /// wrapped by make_exploration_model()).
  ExploreMode explore = ExploreMode::kGreedy;
  /// kEpsilonGreedy: the probability of a random action, in limits::kProbability.
  double epsilon = kDefaultQEpsilon;
  /// kVarianceNovelty: v, the weight of the trees' disagreement (ExplorationConfig).
  double variance_bonus = 0.0;
  /// kVarianceNovelty: n, the weight of the novelty (ExplorationConfig).
  double novelty_bonus = 0.0;

  /// @brief The reference's agent, as the paper evaluates it: the defaults above (`rtmba run
  /// --preset paper`).
  [[nodiscard]] static TexploreOptions paper() { return TexploreOptions{}; }

  /// @brief The best setting measured on the car without the brake lag (`--preset car`): the
  /// reference's options, planning with the task's own reward instead of the learned one. That
  /// part is the model's, not an option: wrap the forest in KnownReward with the car's reward,
  /// `KnownReward(make_texplore_model(task, o), [](const State& s, Action) { return
  /// CarVelocity::reward_of(s); })`, and give UCT a model of that type.
  [[nodiscard]] static TexploreOptions car() { return paper(); }

  /// @brief For a task of many state features (more than four; `--preset many-features`): the
  /// reference's options with the initial values of kLowestReturn, rollouts that add at most
  /// 100 cells per step to the value table (UCTConfig::max_new_cells) and a small novelty bonus
  /// (kVarianceNovelty, n = 0.05: until a goal is known the bonus is all that tells one path
  /// from another, so the agent goes where it has not been), measured on planar arms of 3, 5 and
  /// 7 joints (6, 10 and 14 features, docs/models.md#many-features). The bonus needs the model
  /// wrapped by make_exploration_model(): make_exploring_texplore_threaded() and
  /// make_exploring_texplore_sequential() build the agent.
  [[nodiscard]] static TexploreOptions many_features() {
    TexploreOptions o = paper();
    o.initial_values = InitialValues::kLowestReturn;
    o.uct.max_new_cells = 100;
    o.explore = ExploreMode::kVarianceNovelty;
    o.novelty_bonus = 0.05;
    return o;
  }

  /// @brief The best setting measured on the car with the brake lag (`--preset car-lag`): a
  /// small exploration constant (10), rollouts of 21 steps, initial values from the task's bound
  /// on the return (the task needs TaskDescription::return_bound: describe_task() takes the
  /// car's) and 5 tries of each action at every new root. Like car(), it plans with the car's own
  /// reward (wrap the model in KnownReward), and it observes the brake's position: build the car
  /// with CarVelocityConfig::observe_brake_position = true (with the lag the brake trails its
  /// target, so the pedal target alone hides where the brake is).
  [[nodiscard]] static TexploreOptions car_lag() {
    TexploreOptions o;
    o.uct.ucb_constant = 10.0;
    o.uct.max_depth = 20;
    o.initial_values = InitialValues::kReturnBound;
    o.uct.root_tries = 5;
    return o;
  }
};

/// @brief The epsilon of the agent's config: options.epsilon under kEpsilonGreedy, else 0 (no
/// draw).
/// @throws std::invalid_argument if options.epsilon is outside limits::kProbability.
[[nodiscard]] inline double agent_epsilon(const TexploreOptions& options) {
  detail::check_limit(options.epsilon, limits::kProbability, "epsilon", "agent_epsilon");
  return options.explore == ExploreMode::kEpsilonGreedy ? options.epsilon : 0.0;
}

/// @brief Whether `options` explore with an exploration reward, so the model must be wrapped
/// by make_exploration_model(): kUnknown, and kVarianceNovelty with v or n above 0.
[[nodiscard]] inline bool needs_exploration_model(const TexploreOptions& options) {
  return options.explore == ExploreMode::kUnknown ||
         (options.explore == ExploreMode::kVarianceNovelty &&
          (options.variance_bonus > 0.0 || options.novelty_bonus > 0.0));
}

/// @brief `inner` with the exploration reward of `options` (kUnknown: the value of an unknown
/// state-action is the task's largest reward / (1 - options.uct.gamma)).
/// @throws std::invalid_argument if options.explore is neither kUnknown nor kVarianceNovelty, on
/// a bad weight, or on a discount of 1 with kUnknown.
template <Model M>
[[nodiscard]] Exploration<M> make_exploration_model(M inner,
                                                    const TaskDescription& task,
                                                    const TexploreOptions& options) {
  ExplorationConfig ec;
  if (options.explore == ExploreMode::kUnknown) {
    detail::check_limit(options.uct.gamma, limits::kDiscountBelowOne, "gamma",
                        "make_exploration_model");
    ec.bonus = ExplorationBonus::kUnknown;
    ec.unknown_value = task.rewards.max / (1.0 - options.uct.gamma);
  } else if (options.explore == ExploreMode::kVarianceNovelty) {
    ec.bonus = ExplorationBonus::kVarianceNovelty;
    ec.variance_bonus = options.variance_bonus;
    ec.novelty_bonus = options.novelty_bonus;
  } else {
    throw std::invalid_argument(
        "make_exploration_model: explore mode greedy or epsilon-greedy adds no exploration "
        "reward (expected unknown or variance-novelty)");
  }
  return Exploration<M>(std::move(inner), ec, task.bounds, task.num_actions);
}

/// @brief The TEXPLORE random forest for `task`, seeded by the model stream of `options.seed`.
[[nodiscard]] inline RandomForest make_texplore_model(const TaskDescription& task,
                                                      const TexploreOptions& options) {
  RandomForestConfig fc = options.forest;
  fc.seed = derive_seed(options.seed, kModelSeedStream);
  return {task.num_features(), task.num_actions, task.bounds, task.rewards, fc};
}

/// @brief UCT(lambda) over `task`'s grid for a model `M`, seeded by the planner stream.
template <Model M>
[[nodiscard]] UCT<M> make_texplore_planner(const TaskDescription& task,
                                           const TexploreOptions& options) {
  UCTConfig uc = options.uct;
  if (options.initial_values == InitialValues::kReturnBound) {
    if (!task.return_bound) {
      throw std::invalid_argument(
          "make_texplore_planner: initial values kReturnBound need the task's return bound "
          "(TaskDescription::return_bound is empty)");
    }
    detail::check_limit(uc.gamma, limits::kDiscountBelowOne, "gamma", "make_texplore_planner");
    uc.state_prior = [bound = task.return_bound, gamma = uc.gamma](const State& s) {
      return bound(s, gamma);
    };
  }
  if (options.initial_values == InitialValues::kLowestReturn) {
    detail::check_limit(uc.gamma, limits::kDiscountBelowOne, "gamma", "make_texplore_planner");
    const double lowest = task.rewards.min / (1.0 - uc.gamma);
    uc.q_init_hi = lowest + (uc.q_init_hi - uc.q_init_lo);
    uc.q_init_lo = lowest;
  }
  uc.seed = derive_seed(options.seed, kPlannerSeedStream);
  detail::check_limit(options.seconds_per_step, limits::kSecondsPerStep, "seconds_per_step",
                      "make_texplore_planner");
  uc.default_plan_time = std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::duration<double>(options.seconds_per_step));
  return UCT<M>(task.grid, task.num_actions, task.rewards, uc);
}

/// @brief Runs any model and planner for `task` as a ThreadedRTMBA: the sizes come from the
/// task and `config.seed` is replaced by the agent stream of `agent_seed`; the other fields of
/// `config` (planner threads, priorities, error callback) are kept.
///
/// The agent is returned by value, constructed in place (C++17 guaranteed copy elision): hold
/// it in a variable, `auto agent = assemble_threaded(...)`.
template <Model M, PlannerFor<M> P>
[[nodiscard]] ThreadedRTMBA<M, P> assemble_threaded(M model,
                                                    P planner,
                                                    const TaskDescription& task,
                                                    std::uint64_t agent_seed,
                                                    ThreadedConfig config = {}) {
  config.num_features = task.num_features();
  config.num_actions = task.num_actions;
  config.seed = derive_seed(agent_seed, kAgentSeedStream);
  return ThreadedRTMBA<M, P>(std::move(model), std::move(planner), std::move(config));
}

/// @brief Runs any model and planner for `task` as a SequentialAgent planning `budget` per step;
/// the sizes come from the task and the seed from the agent stream of `agent_seed`.
/// `epsilon` is the config's (SequentialAgentConfig::epsilon; agent_epsilon()).
template <Model M, PlannerFor<M> P>
[[nodiscard]] SequentialAgent<M, P> assemble_sequential(M model,
                                                        P planner,
                                                        const TaskDescription& task,
                                                        std::uint64_t agent_seed,
                                                        Budget budget,
                                                        double epsilon = 0.0) {
  SequentialAgentConfig config{task.num_features(), task.num_actions, budget,
                               derive_seed(agent_seed, kAgentSeedStream)};
  config.epsilon = epsilon;
  return SequentialAgent<M, P>(std::move(model), std::move(planner), std::move(config));
}

namespace detail {
inline void require_plain_model(const TexploreOptions& options, const char* where) {
  if (needs_exploration_model(options)) {
    throw std::invalid_argument(std::string(where) +
                                ": explore mode unknown or variance-novelty with a bonus needs "
                                "the model wrapped by make_exploration_model() (use "
                                "make_exploring_texplore_threaded or "
                                "make_exploring_texplore_sequential)");
  }
}

// The threaded agent's config from the options: planner threads, epsilon, plan_ahead.
inline ThreadedConfig threaded_config(const TexploreOptions& options) {
  ThreadedConfig config;
  config.planner_threads = options.planner_threads;
  config.epsilon = agent_epsilon(options);
  config.plan_ahead = options.plan_ahead;
  return config;
}
}  // namespace detail

/// @brief The threaded TEXPLORE agent the paper evaluates (RTMBA): random forest + UCT(lambda)
/// in a ThreadedRTMBA with options.planner_threads planning threads, greedy or epsilon-greedy
/// (options.explore).
/// @throws std::invalid_argument if options.explore needs an exploration model
/// (needs_exploration_model(): wrap the forest with make_exploration_model() and use
/// assemble_threaded()).
///
/// @code
/// MountainCar env(MountainCarConfig{.seed = seeds.env});
/// auto agent = make_texplore_threaded(describe_task(env), {.seed = seeds.agent});
/// NoObserver none;
/// run_episodes(env, agent, RunnerConfig{.episodes = 10}, none, FixedRate(25.0));
/// @endcode
[[nodiscard]] inline ThreadedRTMBA<RandomForest, UCT<RandomForest>> make_texplore_threaded(
    const TaskDescription& task, const TexploreOptions& options) {
  detail::require_plain_model(options, "make_texplore_threaded");
  return assemble_threaded(make_texplore_model(task, options),
                           make_texplore_planner<RandomForest>(task, options), task, options.seed,
                           detail::threaded_config(options));
}

/// @brief The sequential TEXPLORE agent: the same forest and UCT, planning `budget` per step on
/// the caller's thread (Budget::iterations_only(n) makes the run reproducible bit for bit).
/// @throws std::invalid_argument as make_texplore_threaded().
[[nodiscard]] inline SequentialAgent<RandomForest, UCT<RandomForest>> make_texplore_sequential(
    const TaskDescription& task, const TexploreOptions& options, Budget budget) {
  detail::require_plain_model(options, "make_texplore_sequential");
  return assemble_sequential(make_texplore_model(task, options),
                             make_texplore_planner<RandomForest>(task, options), task, options.seed,
                             budget, agent_epsilon(options));
}

/// @brief The forest of make_exploring_texplore_threaded() and
/// make_exploring_texplore_sequential(): TEXPLORE's random forest with an exploration reward.
using ExploringForest = Exploration<RandomForest>;

/// @brief make_texplore_threaded() for options that explore with an exploration reward
/// (needs_exploration_model(): explore mode kUnknown, or kVarianceNovelty, as
/// TexploreOptions::many_features()): the forest wrapped by make_exploration_model().
/// @throws std::invalid_argument if options.explore is kGreedy or kEpsilonGreedy, or as
/// make_exploration_model() and make_texplore_threaded().
[[nodiscard]] inline ThreadedRTMBA<ExploringForest, UCT<ExploringForest>>
make_exploring_texplore_threaded(const TaskDescription& task, const TexploreOptions& options) {
  return assemble_threaded(
      make_exploration_model(make_texplore_model(task, options), task, options),
      make_texplore_planner<ExploringForest>(task, options), task, options.seed,
      detail::threaded_config(options));
}

/// @brief make_texplore_sequential() for options that explore with an exploration reward, as
/// make_exploring_texplore_threaded().
/// @throws std::invalid_argument as make_exploring_texplore_threaded().
[[nodiscard]] inline SequentialAgent<ExploringForest, UCT<ExploringForest>>
make_exploring_texplore_sequential(const TaskDescription& task,
                                   const TexploreOptions& options,
                                   Budget budget) {
  return assemble_sequential(
      make_exploration_model(make_texplore_model(task, options), task, options),
      make_texplore_planner<ExploringForest>(task, options), task, options.seed, budget,
      agent_epsilon(options));
}

}  // namespace rtmba
