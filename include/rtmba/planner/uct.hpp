// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief UCT: the TEXPLORE/RTMBA variant of UCT(lambda) with one value per discretized state.
///
/// Lock order: UCT has the locks of its detail::GridPlanner base: the mutex of the model
/// SnapshotSlot and the ValueTable's striped cell locks. No thread ever holds two of them at once:
/// a rollout copies the snapshot pointer under the slot's mutex and releases it, then takes one
/// cell stripe at a time for a few arithmetic operations.

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/planner/detail/grid_planner.hpp>
#include <rtmba/planner/detail/root_returns.hpp>
#include <rtmba/planner/detail/root_turns.hpp>
#include <rtmba/planner/value_table.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/checkpoint_settings.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Which state a rollout carries from step to step.
enum class RolloutState {
  /// @brief The real-valued state, moved by the model's predicted change (the reference's
  /// "actual" variant, which RTMBA uses).
  kActual,
  /// @brief The centre of the current cell (the reference without trackActual).
  kDiscrete,
};

/// @brief Where the model is queried during a rollout.
///
/// kActual is the default: at the cell centre the rollout's dynamics, its terminations and its
/// rewards are those of a state up to half a cell away, a bias that grows with the cell. On
/// stochastic Mountain Car with 10 bins per feature the centre's predicted change is off by 62 %
/// of the engine's force per step on average, the rollouts stop reaching the goal (they run to
/// the depth limit) and so does the agent; queried at the rollout's own state it learns
/// (docs/reference.md#uct-options-rtmba-adds).
enum class QueryPoint {
  /// @brief At the centre of the current cell, as the reference does; with RolloutState::kActual
  /// the predicted change `sample - centre` is added to the real-valued state.
  kCellCenter,
  /// @brief At the real-valued rollout state itself; the sample is the next state (the default).
  kActual,
};

/// @brief What a rollout does with a predicted next state outside the state space's bounds.
enum class OutOfBounds {
  /// @brief Beyond the bounds by more than UCTConfig::bounds_margin_bins bin widths on any
  /// feature, the rollout stays where it was (a self-loop), as the reference. A model that has
  /// never seen the edge of the state space (Mountain Car's left wall) predicts states beyond
  /// it, and the self-loop then costs a reward per step to the depth limit, so the planner
  /// learns to keep away from the edge whatever is there.
  kSelfLoop,
  /// @brief Every feature is clamped to its bounds (the bounds are the task's: no state lies
  /// outside them), so a rollout that runs into the edge stops at it and goes on from there.
  kClamp,
};

/// @brief Parameters of UCT (defaults: the reference, docs/reference.md#uct).
struct UCTConfig {
  /// @brief The discount factor; below 1 unless ucb_constant is given.
  double gamma = kDefaultGamma;
  /// @brief The eligibility-trace weight: a backed-up return is lambda * ret + (1 - lambda) *
  /// max_a Q(s, a). 1 gives plain Monte Carlo returns.
  double lambda = kDefaultUctLambda;
  /// @brief A rollout ends after max_depth + 1 simulated steps by bootstrapping from max Q.
  int max_depth = 200;
  /// @brief Each plan from a new state starts with this many rollouts per action whose first
  /// action is not UCB1's but each action in turn (0, 1, ..., |A| - 1, 0, ...); UCB1 chooses
  /// below the root, and at the root once they are done. With a small ucb_constant UCB1 stops
  /// trying an action whose value fell behind, and that value then stays what an older model and
  /// older values below it made it, above or below what the action is worth now; these rollouts
  /// re-estimate every action at the current state at every step
  /// (docs/reference.md#uct-options-rtmba-adds). plan() counts its own rollouts, so each
  /// call is a plan of its own; plan_step() counts the rollouts from its latest `from`, of every
  /// thread, and restarts when it is given another state (so the planning threads of a
  /// ThreadedRTMBA take the turns once in all from each new state, and one thread takes them in
  /// order). 0: UCB1 from the first rollout, as the reference. Not part of the checkpoint (a
  /// planner loads values whatever its root_tries; a loaded planner's next root is new).
  int root_tries = 0;
  /// @brief The UCB1 constant c in Q + c * sqrt(ln N(s) / N(s, a)); unset derives the reference's
  /// 2 * max(reward span, 1) / (1 - gamma).
  std::optional<double> ucb_constant;
  /// @brief The step size is step_size_offset / (N(s, a) + step_size_offset) (reference: 10).
  double step_size_offset = 10.0;
  /// @brief Q starts uniform in [q_init_lo, q_init_hi) (reference: U(0, 0.01)), a pure function
  /// of (seed, cell, action).
  double q_init_lo = 0.0;
  /// @brief See q_init_lo.
  double q_init_hi = 0.01;
  /// @brief If set, an untouched cell's values start at this function of its centre plus the
  /// U(q_init_lo, q_init_hi) draw, instead of at the draw alone (which on tasks whose rewards
  /// are negative is above every return: every unvisited cell looks as good as the goal). A pure
  /// function, safe to call concurrently, that does not throw; its values are clamped to
  /// limits::kInitialValue (NaN counts as 0). make_texplore_planner() sets it to the task's
  /// return bound for InitialValues::kReturnBound.
  std::function<double(const State&)> state_prior{};
  /// @brief On a model change N(s) is capped at visit_cap_per_action * num_actions (reference: 10).
  std::int32_t visit_cap_per_action = 10;
  /// @brief On a model change each N(s, a) is capped at this (reference MIN_VISITS: 10).
  std::int32_t action_visit_cap = 10;
  /// @brief What a rollout carries (default: the real-valued state).
  RolloutState rollout = RolloutState::kActual;
  /// @brief Where the model is queried (default: at the real-valued rollout state; the
  /// reference's cell centre is QueryPoint::kCellCenter).
  QueryPoint query = QueryPoint::kActual;
  /// @brief A simulated state outside the bounds by more than this many bin widths on any
  /// feature is replaced by the current state (a self-loop; reference ParallelETUCT: one width).
  double bounds_margin_bins = 1.0;
  /// @brief What a rollout does with a predicted state outside the bounds.
  OutOfBounds out_of_bounds = OutOfBounds::kSelfLoop;
  /// @brief plan() with a budget that sets neither limit plans this long (reference MAX_TIME:
  /// 1/actrate = 0.1 s).
  std::chrono::nanoseconds default_plan_time = std::chrono::milliseconds(100);
  /// @brief plan() without an iteration limit does at most this many rollouts (reference
  /// MAX_ITER).
  std::int64_t max_rollouts_per_plan = 500000;
  /// @brief Seeds the initial Q values.
  std::uint64_t seed = 0;
  /// @brief The most cells the value table holds (ValueTableConfig::max_cells; 0: every cell
  /// written, as the reference). Beyond, the least recently written are evicted and start again
  /// from their initial values (docs/models.md#planning-memory).
  std::int64_t max_cells = 0;
  /// @brief The most cells the rollouts from one root add to the value table (0: no limit, as
  /// the reference, whose rollouts write every state they pass). With B > 0 the first B rollouts
  /// from each root may add one cell each, the first they reach that the table does not hold,
  /// and go on through held cells; every rollout ends at a cell it may not add, bootstrapping
  /// from that cell's initial values without writing it (as tree search expands one node per
  /// simulation). The table then grows by at most B cells per agent step, however many
  /// rollouts the planning threads do (docs/models.md#planning-memory). A root is plan()'s
  /// `from`, or plan_step()'s latest (as for root_tries). Not part of the checkpoint (it
  /// changes which cells are written, not what a cell holds).
  std::int32_t max_new_cells = 0;
  /// @brief With N > 0, the greedy action at the state the planner plans from now (the root:
  /// plan()'s `from`, or plan_step()'s latest, as for root_tries) is chosen on the root's own
  /// values: an action's mean rollout return from that very state once it has at least N
  /// rollouts from it, else the cell's Q(s, a); at every other state on the cell's values (0:
  /// always the cell's, as the reference). The value table holds one Q(s, a) per cell, which
  /// every state of the cell shares; the root's own means tell apart states of one cell, such as
  /// those just short of a goal and those just past it (docs/models.md#many-features). It serves
  /// an agent that plans from a state before it acts there (SequentialAgent); ThreadedRTMBA acts
  /// at once, before any rollout from the new state, so there it applies only where a state
  /// repeats. Not part of the checkpoint (a loaded planner's next root is new).
  std::int32_t root_min_rollouts = 0;
};

/// @brief UCT(lambda) planning on samples of a model, with one Q(s, a) per StateSpace cell shared
/// across depths and across time steps.
///
/// The planner of RTMBA (Hester, Quinlan & Stone, ICRA 2012, sections III and IV-A): Monte Carlo
/// tree search with UCB1 action selection (Kocsis & Szepesvari 2006), eligibility traces and values
/// generalised across depths. Each rollout starts from the given real-valued state and follows
/// UCB1, `argmax_a Q(s, a) + c * sqrt(ln N(s) / N(s, a))` (exact ties broken at random), for up to
/// max_depth + 1 model samples (with UCTConfig::root_tries, a plan's first rollouts take each
/// root action in turn instead). Going back up, the first (outermost) occurrence of each cell on
/// the path updates `Q(s, a) += alpha * (ret - Q(s, a))` with alpha = 10 / (N(s, a) + 10) and
/// passes up `lambda * ret + (1 - lambda) * max_a Q(s, a)`; a terminal step updates towards its
/// reward. The values are never reset: on a model change (set_model() with a new snapshot) the
/// visit counts are capped at 10 |A| and 10, lazily, the next time each cell is touched. The table
/// is bounded by the grid (the reference keeps an entry per float vector), and the loop guard
/// is per rollout, so several threads can plan at once (the reference's per-state `visited`
/// counter is only correct with one planning thread). The value queries (best_action(),
/// select_action(), values(), value()), model(), space(), num_features() and num_actions() are
/// those of detail::GridPlanner, shared with ValueIteration.
///
/// @par Thread safety
/// Thread-compatible, plus: best_action(), select_action(), values(), value(), visits(),
/// action_visits() and stats() may run on any thread while the other members run
/// (kConcurrentQueries), and plan_step(), plan() and set_model() may run on several threads at
/// once, each plan_step() with its own Rng (kParallelPlanSteps). observe() does nothing.
/// Copying gives an independent planner with the same values, visit counts, settings, statistics
/// and model snapshot (the locks are fresh), and may run while other threads plan on and query
/// the original (each cell is copied whole under its stripe); with a copy of the Rng the copy
/// plans on bit for bit as the original would. Assigning to a planner and moving from one need
/// exclusive access to it.
///
/// @code
/// UCT<RandomForest> uct(StateSpace::uniform(env.bounds(), 100), env.num_actions(),
///                       env.reward_range(), {.seed = 7});
/// uct.set_model(snapshot);
/// uct.plan(state, Budget::seconds(0.1), rng);            // or Budget::iterations_only(1000)
/// Action a = uct.select_action(state, rng);
/// @endcode
template <Model M>
class UCT : public detail::GridPlanner<M> {
  using Base = detail::GridPlanner<M>;

 public:
  /// @brief best_action() and friends may run concurrently with the mutating members.
  static constexpr bool kConcurrentQueries = true;
  /// @brief plan_step() (and set_model()) may run on several threads at once.
  static constexpr bool kParallelPlanSteps = true;

  /// @brief A planner for `num_actions` actions over the cells of `space`, for rewards in
  /// `rewards`.
  /// @throws std::invalid_argument on gamma outside [0, 1) (or [0, 1] with an explicit constant),
  /// lambda outside [0, 1], max_depth < 0, a non-positive step-size offset, caps below 1, a
  /// negative margin, a bad reward range or a bad table setting.
  UCT(StateSpace space, int num_actions, RewardRange rewards, UCTConfig cfg = {})
      : Base("UCT",
             std::move(space),
             num_actions,
             cfg.bounds_margin_bins,
             ValueTableConfig{cfg.q_init_lo, cfg.q_init_hi, cfg.seed, 1,
                              clamped_prior(cfg.state_prior), cfg.max_cells}),
        cfg_(cfg) {
    constexpr const char* kWhere = "UCT";
    constexpr double kBig = std::numeric_limits<double>::max();
    // The derived exploration constant 2 * span / (1 - gamma) needs gamma < 1.
    detail::check_limit(cfg_.gamma,
                        cfg_.ucb_constant ? limits::kDiscount : limits::kDiscountBelowOne, "gamma",
                        kWhere);
    detail::check_range(cfg_.lambda, 0.0, 1.0, "lambda", kWhere);
    if (cfg_.ucb_constant) {
      detail::check_limit(*cfg_.ucb_constant, limits::kUcbConstant, "ucb_constant", kWhere);
    }
    detail::check_limit(cfg_.max_depth, limits::kRolloutDepth, "max_depth", kWhere);
    detail::check_limit(cfg_.root_tries, limits::kRootTries, "root_tries", kWhere);
    detail::check_limit(cfg_.root_min_rollouts, limits::kRootMinRollouts, "root_min_rollouts",
                        kWhere);
    detail::check_range(cfg_.step_size_offset, std::numeric_limits<double>::min(), kBig,
                        "step_size_offset", kWhere);
    detail::check_range(cfg_.visit_cap_per_action, 1.0, 1e6, "visit_cap_per_action", kWhere);
    detail::check_range(cfg_.action_visit_cap, 1.0, 1e6, "action_visit_cap", kWhere);
    detail::check_limit(std::chrono::duration<double>(cfg_.default_plan_time).count(),
                        limits::kPlanSeconds, "default_plan_time (s)", kWhere);
    detail::check_limit(cfg_.max_rollouts_per_plan, limits::kRolloutsPerStep,
                        "max_rollouts_per_plan", kWhere);
    detail::check_limit(cfg_.max_new_cells, limits::kNewCellsPerRoot, "max_new_cells", kWhere);
    detail::check_finite(rewards.min, "reward_range.min", kWhere);
    detail::check_finite(rewards.max, "reward_range.max", kWhere);
    detail::check_range(rewards.span(), 0.0, kBig, "reward span", kWhere);
    ucb_ = cfg_.ucb_constant ? *cfg_.ucb_constant
                             : 2.0 * std::max(rewards.span(), 1.0) / (1.0 - cfg_.gamma);
    detail::check_range(ucb_, 0.0, kBig, "ucb_constant", kWhere);
    std::size_t cap = 16;
    while (cap < 2 * static_cast<std::size_t>(cfg_.max_depth + 2)) {
      cap *= 2;
    }
    seen_capacity_ = cap;
  }

  /// @brief Hands over a new model snapshot; a different snapshot than the current one counts as
  /// a model change (the visit counts get capped). This member function is thread-safe.
  void set_model(std::shared_ptr<const M> model) { model_slot().store(std::move(model)); }

  /// @brief Does nothing: UCT learns only from its model. Checks the experience all the same.
  void observe(const Experience& e) const {
    detail::check_experience(e, this->num_features(), this->num_actions(), "UCT::observe");
  }

  /// @brief One rollout from `from`, drawing from `rng`. A no-op before the first set_model().
  /// With UCTConfig::root_tries, the first root_tries x |A| rollouts from a new `from` (one
  /// that differs from the previous plan step's) start with each action in turn.
  /// Thread-safe (kParallelPlanSteps).
  /// @throws std::invalid_argument on a bad `from`, or if the model samples a next state of the
  /// wrong size or a non-finite value (nothing of that rollout is backed up).
  void plan_step(const State& from, Rng& rng) {
    detail::check_state(from, this->num_features(), "UCT::plan_step");
    const auto [model, changes] = model_slot().load_with_changes();
    if (model) {
      const bool counted = cfg_.root_tries > 0 || cfg_.max_new_cells > 0;
      const std::uint64_t nth = counted ? roots_.next(from) : kNoTurn;
      rollout_from_root(*model, static_cast<std::uint32_t>(changes), from, rng, nth);
    }
  }

  /// @brief One rollout from where `taken` leads from `from` (ThreadedConfig::plan_ahead): its
  /// first action is `taken`, and it backs up from the model's next state on, writing nothing at
  /// `from` itself, so the values it leaves are those of the states after the action. `from` is
  /// the root for root_tries (which it then ignores) and max_new_cells. Thread-safe
  /// (kParallelPlanSteps). @throws std::invalid_argument on a bad `from` or `taken`, or as
  /// plan_step().
  void plan_step_after(const State& from, Action taken, Rng& rng) {
    detail::check_state(from, this->num_features(), "UCT::plan_step_after");
    if (taken < 0 || taken >= this->num_actions()) {
      throw std::invalid_argument("UCT::plan_step_after: the action is " + std::to_string(taken) +
                                  ", expected 0 to " + std::to_string(this->num_actions() - 1));
    }
    const auto [model, changes] = model_slot().load_with_changes();
    if (model) {
      const std::uint64_t nth = cfg_.max_new_cells > 0 ? roots_.next(from) : kNoTurn;
      rollout(*model, static_cast<std::uint32_t>(changes), from, rng, taken, new_cells(nth),
              /*ahead=*/true);
    }
  }

  /// @brief Rollouts from `from` until the budget is spent (at least one when a time limit is
  /// set). The iteration unit is one rollout; UCT never reports converged. Without an iteration
  /// limit at most max_rollouts_per_plan rollouts are done; a budget with neither limit means
  /// default_plan_time (the reference's time-based planning; only an iteration budget makes a run
  /// reproducible).
  PlanReport plan(const State& from, const Budget& requested, Rng& rng) {
    detail::check_state(from, this->num_features(), "UCT::plan");
    Budget budget = requested;
    if (!budget.time && !budget.iterations) {
      budget.time = cfg_.default_plan_time;
    }
    PlanReport report;
    if (!model_slot().load()) {
      return report;
    }
    const auto start = std::chrono::steady_clock::now();
    const std::int64_t limit = budget.iterations.value_or(cfg_.max_rollouts_per_plan);
    while (report.iterations < limit) {
      const auto [model, changes] = model_slot().load_with_changes();
      if (model) {
        const auto nth = static_cast<std::uint64_t>(report.iterations);
        rollout_from_root(*model, static_cast<std::uint32_t>(changes), from, rng, nth);
      }
      ++report.iterations;
      if (budget.time && std::chrono::steady_clock::now() - start >= *budget.time) {
        break;
      }
    }
    return report;
  }

  /// @brief N(s), with the cap of a pending model change applied. Thread-safe.
  [[nodiscard]] std::int32_t visits(const State& s) const {
    const std::uint32_t epoch = current_epoch();
    return table().inspect(this->space().index(s), [&](const ConstCellView& c) {
      return c.epoch == epoch ? c.visits : std::min(c.visits, visit_cap());
    });
  }

  /// @brief N(s, a), with the cap of a pending model change applied. Thread-safe.
  /// @throws std::out_of_range if a is not an action.
  [[nodiscard]] std::int32_t action_visits(const State& s, Action a) const {
    detail::check_action(a, this->num_actions(), "UCT::action_visits");
    const std::uint32_t epoch = current_epoch();
    return table().inspect(this->space().index(s), [&](const ConstCellView& c) {
      const std::int32_t n = c.action_visits[static_cast<std::size_t>(a)];
      return c.epoch == epoch ? n : std::min(n, cfg_.action_visit_cap);
    });
  }

  /// @brief Work counters: rollouts, rollout_steps (model samples), model_changes, table_cells
  /// (cells held), table_bytes and table_evicted (cells evicted under max_cells). Thread-safe.
  [[nodiscard]] Stats stats() const {
    return Stats{{"rollouts", static_cast<double>(rollouts_.load())},
                 {"rollout_steps", static_cast<double>(steps_.load())},
                 {"model_changes", static_cast<double>(model_slot().changes())},
                 {"table_cells", static_cast<double>(table().allocated_cells())},
                 {"table_bytes", static_cast<double>(table().memory_bytes())},
                 {"table_evicted", static_cast<double>(table().evicted_cells())}};
  }

  /// @brief The UCB1 constant in use.
  /// @brief The name of this planner type in checkpoints.
  static constexpr std::string_view kCheckpointType = "UCT";

  /// @brief Writes the settings (checked on load), every value and visit count, the visit cap
  /// epoch and the statistics (docs/checkpoints.md). Concurrent plan steps leave every cell
  /// whole but not the table consistent as a whole: pause them for a consistent cut.
  void save(BinaryWriter& w) const {
    SettingsCoder settings_out("UCT", w);
    settings(settings_out);
    this->save_grid(w);
    w.i64(rollouts_.load());
    w.i64(steps_.load());
  }

  /// @brief Replaces the values, visit counts and statistics with what save() wrote; the model
  /// snapshot is kept (set it with adopt_model()). The settings must equal this planner's.
  /// Needs exclusive access.
  /// @throws CheckpointError naming both values on a mismatch; then this planner is unchanged.
  void load(BinaryReader& r) {
    SettingsCoder settings_in("UCT", r);
    settings(settings_in);
    auto grid = this->load_grid(r);
    const std::int64_t rollouts =
        r.i64_in("UCT rollouts", 0, std::numeric_limits<std::int64_t>::max());
    const std::int64_t steps =
        r.i64_in("UCT rollout steps", 0, std::numeric_limits<std::int64_t>::max());
    this->commit_grid(std::move(grid));
    rollouts_.store(rollouts);
    steps_.store(steps);
    roots_.reset();
    root_returns_.reset();
  }

  /// @brief The greedy action at `s`, ties to the lowest index: at the root, with
  /// UCTConfig::root_min_rollouts, on the root's own values (see there); else the cell's.
  /// Thread-safe and wait-free.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] Action best_action(const State& s) const {
    std::array<double, ValueTable::kMaxActions> mean{};
    if (root_means(s, mean, "UCT::best_action")) {
      const auto na = static_cast<std::ptrdiff_t>(this->num_actions());
      return static_cast<Action>(std::max_element(mean.begin(), mean.begin() + na) - mean.begin());
    }
    return Base::best_action(s);
  }

  /// @brief A greedy action at `s`: at the root, with UCTConfig::root_min_rollouts, uniform among
  /// the actions within ValueTable::kTieTolerance of the best of the root's own values (see
  /// there); else the cell's (GridPlanner::select_action()). Thread-safe and wait-free.
  /// @throws std::invalid_argument on a bad state.
  [[nodiscard]] Action select_action(const State& s, Rng& rng) const {
    std::array<double, ValueTable::kMaxActions> mean{};
    if (root_means(s, mean, "UCT::select_action")) {
      return ValueTable::random_max(
          std::span<const double>(mean.data(), static_cast<std::size_t>(this->num_actions())),
          ValueTable::kTieTolerance, rng);
    }
    return Base::select_action(s, rng);
  }

  [[nodiscard]] double ucb_constant() const { return ucb_; }

  /// @brief The parameters.
  [[nodiscard]] const UCTConfig& config() const { return cfg_; }

 private:
  // No turn at the root (root_tries 0).
  static constexpr std::uint64_t kNoTurn = std::numeric_limits<std::uint64_t>::max();
  // rollout(): no action given for the root.
  static constexpr Action kNoAction = -1;
  // rollout(): no limit on the cells added.
  static constexpr std::int32_t kAnyCells = -1;

  // The cells the `nth` rollout (from 0) from a root may add (max_new_cells).
  [[nodiscard]] std::int32_t new_cells(std::uint64_t nth) const {
    if (cfg_.max_new_cells == 0) {
      return kAnyCells;
    }
    return nth < static_cast<std::uint64_t>(cfg_.max_new_cells) ? 1 : 0;
  }

  // The root action of the `nth` rollout (from 0) of a plan: the first root_tries x |A| take
  // action nth mod |A|, the others UCB1's (kNoAction).
  [[nodiscard]] Action root_action(std::uint64_t nth) const {
    const auto na = static_cast<std::uint64_t>(this->num_actions());
    const bool turn = nth < static_cast<std::uint64_t>(cfg_.root_tries) * na;
    return turn ? static_cast<Action>(nth % na) : kNoAction;
  }

  struct Step {
    std::int64_t cell;
    Action action;
    bool terminal;
    bool first;  // the outermost occurrence of `cell` on this rollout's path
    double reward;
  };

  using Base::in_bounds;
  using Base::model_slot;
  using Base::table;

  void settings(SettingsCoder& s) const {
    s.grid(this->space(), this->num_actions());
    s.f64("gamma", cfg_.gamma);
    s.f64("lambda", cfg_.lambda);
    s.i64("max_depth", cfg_.max_depth);
    s.f64("ucb_constant", ucb_);
    s.f64("step_size_offset", cfg_.step_size_offset);
    s.i64("visit_cap_per_action", cfg_.visit_cap_per_action);
    s.i64("action_visit_cap", cfg_.action_visit_cap);
    s.f64("q_init_lo", cfg_.q_init_lo);
    s.f64("q_init_hi", cfg_.q_init_hi);
    // Since checkpoint format version 2; a version-1 file has no prior.
    const std::int64_t prior = cfg_.state_prior ? 1 : 0;
    const BinaryReader* r = s.reader();
    if (r == nullptr || r->format_version() == 0 || r->format_version() >= 2) {
      s.i64("state_prior", prior);
    } else if (prior != 0) {
      r->mismatch(s.name("state_prior"),
                  "absent (format version " + std::to_string(r->format_version()) + ")", "1");
    }
    s.i64("rollout", static_cast<std::int64_t>(cfg_.rollout));
    s.i64("query", static_cast<std::int64_t>(cfg_.query));
    s.i64("seed", static_cast<std::int64_t>(cfg_.seed));
  }

  // Clamps every feature of `s` to the state space's bounds.
  void clamp_to_bounds(State& s) const {
    const StateSpace& sp = this->space();
    for (int i = 0; i < sp.num_features(); ++i) {
      const Axis& ax = sp.axis(i);
      s[i] = std::clamp(s[i], ax.lo, ax.hi);
    }
  }

  // UCTConfig::state_prior with its values clamped to limits::kInitialValue (empty stays empty).
  [[nodiscard]] static std::function<double(const State&)> clamped_prior(
      std::function<double(const State&)> prior) {
    if (!prior) {
      return {};
    }
    return [prior = std::move(prior)](const State& s) {
      const double v = prior(s);
      return std::isnan(v) ? 0.0
                           : std::clamp(v, limits::kInitialValue.lo, limits::kInitialValue.hi);
    };
  }

  [[nodiscard]] std::int32_t visit_cap() const {
    return cfg_.visit_cap_per_action * this->num_actions();
  }

  // The epoch of the cells' visit caps: the number of model changes (wraps like the cells' tag).
  [[nodiscard]] std::uint32_t current_epoch() const {
    return static_cast<std::uint32_t>(model_slot().changes());
  }

  // Applies the visit caps of a model change this cell has not seen yet.
  void catch_up(CellView& c, std::uint32_t epoch) const {
    if (c.epoch != epoch) {
      c.visits = std::min(c.visits, visit_cap());
      for (std::int32_t& n : c.action_visits) {
        n = std::min(n, cfg_.action_visit_cap);
      }
      c.epoch = epoch;
    }
  }

  // UCB1 at `cell`; exact ties are broken uniformly with `rng`.
  Action select_ucb(std::int64_t cell, std::uint32_t epoch, Rng& rng) {
    std::array<double, ValueTable::kMaxActions> score{};
    const auto na = static_cast<std::size_t>(this->num_actions());
    table().update(cell, [&](CellView c) {
      catch_up(c, epoch);
      const double log_n = std::log(static_cast<double>(c.visits));
      for (std::size_t a = 0; a < na; ++a) {
        score[a] = c.q[a] + ucb_ * std::sqrt(log_n / static_cast<double>(c.action_visits[a]));
      }
    });
    return ValueTable::random_max(std::span<const double>(score.data(), na), 0.0, rng);
  }

  // The backup of one step; returns max_a Q(cell, a) after it.
  double backup(std::int64_t cell, Action a, double target, std::uint32_t epoch) {
    return table().update(cell, [&](CellView c) {
      catch_up(c, epoch);
      double& q = c.q[static_cast<std::size_t>(a)];
      std::int32_t& n = c.action_visits[static_cast<std::size_t>(a)];
      const double alpha = cfg_.step_size_offset / (static_cast<double>(n) + cfg_.step_size_offset);
      q += alpha * (target - q);
      ++n;
      ++c.visits;
      return *std::max_element(c.q.begin(), c.q.end());
    });
  }

  // Inserts `cell` into the open-addressing set `seen`; true if it was not there.
  static bool insert_once(std::vector<std::int64_t>& seen, std::int64_t cell) {
    const std::size_t mask = seen.size() - 1;
    for (std::size_t i =
             static_cast<std::size_t>(splitmix64(static_cast<std::uint64_t>(cell))) & mask;
         ; i = (i + 1) & mask) {
      if (seen[i] == cell) {
        return false;
      }
      if (seen[i] < 0) {
        seen[i] = cell;
        return true;
      }
    }
  }

  // The root's own values (UCTConfig::root_min_rollouts) into `out`, if that is on and `s` is
  // the root. Checks `s` as the cell queries do, naming `where`.
  bool root_means(const State& s,
                  std::array<double, ValueTable::kMaxActions>& out,
                  std::string_view where) const {
    detail::check_state(s, this->num_features(), where);
    return cfg_.root_min_rollouts > 0 &&
           root_returns_.values(
               s, cfg_.root_min_rollouts,
               std::span<double>(out.data(), static_cast<std::size_t>(this->num_actions())));
  }

  // The `nth` rollout from the root `from` (kNoTurn: not counted), its return recorded for the
  // root's means when root_min_rollouts is on.
  void rollout_from_root(
      const M& model, std::uint32_t epoch, const State& from, Rng& rng, std::uint64_t nth) {
    if (cfg_.root_min_rollouts == 0) {
      rollout(model, epoch, from, rng, root_action(nth), new_cells(nth));
      return;
    }
    const std::uint64_t generation = root_returns_.begin(from);
    const RootReturn r = rollout(model, epoch, from, rng, root_action(nth), new_cells(nth));
    if (r.action != kNoAction) {
      std::array<double, ValueTable::kMaxActions> q{};
      const std::span<double> cell_q(q.data(), static_cast<std::size_t>(this->num_actions()));
      table().read_values(this->space().index_unchecked(from), cell_q);
      root_returns_.add(generation, r.action, r.value, cell_q);
    }
  }

  // What a rollout returned from its root: its first action (kNoAction if it took none) and
  // its return from there.
  struct RootReturn {
    Action action = kNoAction;
    double value = 0.0;
  };

  // One rollout from `from`; its first action is `root` unless that is kNoAction (then UCB1's).
  // It adds at most `may_add` cells to the table (kAnyCells: no limit) and ends at the first
  // cell beyond them that the table does not hold. With `ahead` (plan_step_after) nothing is
  // written at `from` and it returns RootReturn{}.
  RootReturn rollout(const M& model,
                     std::uint32_t epoch,
                     const State& from,
                     Rng& rng,
                     Action root,
                     std::int32_t may_add,
                     bool ahead = false) {
    const StateSpace& sp = this->space();
    const bool discrete = cfg_.rollout == RolloutState::kDiscrete;
    std::vector<Step> path;
    path.reserve(static_cast<std::size_t>(cfg_.max_depth) + 1);
    std::vector<std::int64_t> seen(seen_capacity_, -1);  // the per-rollout loop guard

    std::int64_t cell = sp.index_unchecked(from);
    State x = discrete ? sp.center(cell) : from;
    double leaf = 0.0;
    for (int depth = 0;; ++depth) {
      if (depth > cfg_.max_depth) {
        leaf = table().max_value(cell);
        break;
      }
      if (may_add != kAnyCells && !(ahead && depth == 0) && !table().holds(cell)) {
        if (may_add == 0) {
          leaf = table().max_value(cell);  // its initial values: nothing is written
          break;
        }
        --may_add;
      }
      const Action a = depth == 0 && root != kNoAction ? root : select_ucb(cell, epoch, rng);
      const bool first = !(ahead && depth == 0) && insert_once(seen, cell);
      const State query = cfg_.query == QueryPoint::kCellCenter ? sp.center(cell) : x;
      const Outcome o = model.sample(query, a, rng);
      steps_.add(1);
      detail::check_finite(o.reward, "sampled reward", "UCT::plan_step");
      if (o.terminal) {
        path.push_back(Step{cell, a, true, first, o.reward});
        break;
      }
      detail::check_state(o.next, this->num_features(), "UCT::plan_step");
      State next =
          discrete || cfg_.query == QueryPoint::kActual ? o.next : State(x + (o.next - query));
      if (cfg_.out_of_bounds == OutOfBounds::kClamp) {
        clamp_to_bounds(next);
      } else if (!in_bounds(next)) {
        next = x;  // as the reference: a state far out of bounds is a self-loop
      }
      path.push_back(Step{cell, a, false, first, o.reward});
      cell = sp.index_unchecked(next);
      x = discrete ? sp.center(cell) : next;
    }

    double ret = leaf;
    RootReturn from_root;  // path[0]'s action and return
    for (std::size_t i = path.size(); i-- > 0;) {
      const Step& st = path[i];
      if (ahead && i == 0) {
        // The step to the state after the action: nothing is written, and the root's means
        // take nothing from it.
        from_root = RootReturn{};
        break;
      }
      if (st.terminal) {
        backup(st.cell, st.action, st.reward, epoch);  // as the reference, even on a repeat
        ret = st.reward;
        from_root = RootReturn{st.action, ret};
        continue;
      }
      const double target = st.reward + cfg_.gamma * ret;
      ret = target;
      from_root = RootReturn{st.action, target};
      if (st.first) {
        const double best = backup(st.cell, st.action, target, epoch);
        if (cfg_.lambda < 1.0) {
          ret = cfg_.lambda * target + (1.0 - cfg_.lambda) * best;
        }
      }
    }
    rollouts_.add(1);
    return from_root;
  }

  // cfg_, ucb_ and seen_capacity_: set at construction (or by a copy, a move or an assignment,
  // with exclusive access), read-only after, so any thread reads them without a lock. The values,
  // the snapshot and its change count (the visit caps' epoch) live in the base.
  UCTConfig cfg_;
  double ucb_ = 0.0;
  std::size_t seen_capacity_ = 0;

  // Statistics, written by plan_step(), read by stats() on any thread (relaxed atomics).
  detail::RelaxedAtomic<std::int64_t> rollouts_;
  detail::RelaxedAtomic<std::int64_t> steps_;

  // plan_step()'s count from its latest root (root_tries): its own mutex.
  detail::RootTurns roots_;
  // The mean returns from the latest root (root_min_rollouts): its own mutex for the writers,
  // atomics for the readers.
  detail::RootReturns<ValueTable::kMaxActions> root_returns_;
};

}  // namespace rtmba
