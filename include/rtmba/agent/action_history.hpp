// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Planning with delays: the last N actions as part of the state (the reference's
/// delayed UCT, PO_ETUCT and PO_ParallelETUCT).
///
/// A delay of k steps between an action and its effect (a lagging actuator) or between the world
/// and its observation makes the observed state non-Markov: what happens next depends on actions
/// already taken but not yet seen. Appending the last k actions to the state makes it Markov
/// again (Hester, Quinlan & Stone, ICRA 2012, section III: TEXPLORE's model and planner take the
/// k-action history as input; docs/reference.md#delayed-uct). Three pieces:
///  - ActionHistory: the last N actions of the episode, and the states extended with them;
///  - HistoryModel: any Model over (state, one-hot history) whose predictions get the exact
///    shifted history appended, so a planner's rollouts carry the history forward;
///  - ActionHistoryAgent: any Agent (SequentialAgent, ThreadedRTMBA) that sees each observation
///    with the history appended, and the history shifted by each action it returns.

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief What of the action history the planner's value table keys on
/// (ActionHistory::extended_grid()).
enum class HistoryKey {
  /// @brief The cell of the state and every slot's action (the reference's PO_ETUCT).
  kFull,
  /// @brief The cell of the state alone: the history is the model's input only.
  kNone,
};

/// @brief The last `length` actions of an episode, oldest first, and the states extended with
/// them.
///
/// The extended state of a state s of F features is s followed by `length` features, the action
/// taken `length` steps ago first and the latest last; a slot the episode has not filled yet
/// (its first `length` steps) holds kNoAction (-1). The planner's grid gets one axis of |A| + 1
/// bins per slot (history_grid()), so a cell is a (cell of s, action sequence) pair; the model
/// gets each slot as |A| one-hot inputs, all zero for kNoAction, as the reference feeds its
/// model (one_hot_input()). A history of length 0 extends nothing.
///
/// @par Thread safety
/// Thread-compatible; the static functions are pure.
///
/// @code
/// ActionHistory h(2, 3);     // two actions of three
/// h.push(1);                 // episode's first action
/// State x = h.extend(s);     // s, -1, 1
/// @endcode
class ActionHistory {
 public:
  /// @brief The value of a slot no action has filled yet.
  static constexpr double kNoAction = -1.0;

  /// @brief The history of the last `length` of `num_actions` actions, all slots empty.
  /// @throws std::invalid_argument if length is outside limits::kHistory or num_actions < 1.
  ActionHistory(int length, int num_actions) : length_(length), num_actions_(num_actions) {
    detail::check_limit<std::int64_t>(length, limits::kHistory, "history length", "ActionHistory");
    detail::check_range(num_actions, 1, std::numeric_limits<int>::max(), "num_actions",
                        "ActionHistory");
    slots_.assign(static_cast<std::size_t>(length_), kNoAction);
  }

  /// @brief The number of actions remembered.
  [[nodiscard]] int length() const { return length_; }

  /// @brief The number of actions of the task.
  [[nodiscard]] int num_actions() const { return num_actions_; }

  /// @brief The slots, oldest first (kNoAction where empty).
  [[nodiscard]] const std::vector<double>& slots() const { return slots_; }

  /// @brief Empties every slot (the start of an episode; the reference's setFirst()).
  void reset() { std::fill(slots_.begin(), slots_.end(), kNoAction); }

  /// @brief Shifts the history by one step: the oldest action drops out, `a` comes in last.
  /// @throws std::out_of_range if a is not an action.
  void push(Action a) {
    detail::check_action(a, num_actions_, "ActionHistory::push");
    if (length_ > 0) {
      std::rotate(slots_.begin(), slots_.begin() + 1, slots_.end());
      slots_.back() = static_cast<double>(a);
    }
  }

  /// @brief `s` followed by the slots.
  [[nodiscard]] State extend(const State& s) const {
    State out(s.size() + length_);
    std::copy(s.begin(), s.end(), out.begin());
    std::copy(slots_.begin(), slots_.end(), out.begin() + s.size());
    return out;
  }

  /// @brief The extended state after action `a` from extended state `x` whose last `length`
  /// features are the history: the history part shifted by `a`, the first `features` features
  /// taken from `next` (the next state of the task, of `features` features or more).
  [[nodiscard]] static State shifted(
      const State& next, const State& x, int features, int length, Action a) {
    State out(features + length);
    std::copy(next.begin(), next.begin() + features, out.begin());
    for (int i = 0; i + 1 < length; ++i) {
      out[features + i] = x[features + i + 1];
    }
    if (length > 0) {
      out[features + length - 1] = static_cast<double>(a);
    }
    return out;
  }

  /// @brief The model's input for extended state `x` (of features + length features): the
  /// first `features` features, then each slot as `num_actions` one-hot values (all 0 for an
  /// empty slot; a slot's value is rounded to the nearest action, so a grid cell's centre is
  /// its action).
  [[nodiscard]] static State one_hot_input(const State& x,
                                           int features,
                                           int length,
                                           int num_actions) {
    State out(features + length * num_actions);
    std::copy(x.begin(), x.begin() + features, out.begin());
    std::fill(out.begin() + features, out.end(), 0.0);
    for (int i = 0; i < length; ++i) {
      const int a = slot_action(x[features + i], num_actions);
      if (a >= 0) {
        out[features + i * num_actions + a] = 1.0;
      }
    }
    return out;
  }

  /// @brief The action of a slot value (rounded to the nearest integer, clamped to [-1, |A| -
  /// 1]); -1 for an empty slot.
  [[nodiscard]] static int slot_action(double v, int num_actions) {
    const double r = std::clamp(std::round(v), -1.0, static_cast<double>(num_actions - 1));
    return static_cast<int>(r);
  }

  /// @brief The bounds of the extended state: `b`, then [-1, |A| - 1] per slot.
  [[nodiscard]] static FeatureBounds extended_bounds(const FeatureBounds& b,
                                                     int length,
                                                     int num_actions) {
    return {append(b.min, length, kNoAction), append(b.max, length, num_actions - 1.0)};
  }

  /// @brief The bounds of the model's input: `b`, then [0, 1] per one-hot value.
  [[nodiscard]] static FeatureBounds input_bounds(const FeatureBounds& b,
                                                  int length,
                                                  int num_actions) {
    return {append(b.min, length * num_actions, 0.0), append(b.max, length * num_actions, 1.0)};
  }

  /// @brief The planning grid of the extended state: `grid`'s axes, then one axis per slot.
  ///
  /// With HistoryKey::kFull (the reference's PO_ETUCT) a slot's axis has a bin for each action
  /// and one for the empty slot (bins centred on -1, 0, ..., |A| - 1), so the value table keys
  /// on the cell of s and the action sequence. With HistoryKey::kNone each slot's axis is one
  /// bin: the table keys on the cell of s alone, its values averaged over the histories, while
  /// the model still sees the history (docs/reference.md#delayed-uct). A one-bin axis's centre
  /// is no action, so plan on such a grid from the actual states (UCTConfig's defaults,
  /// RolloutState::kActual and QueryPoint::kActual), not from cell centres.
  /// @throws std::invalid_argument if the grid gets more than 2^40 cells or kMaxFeatures axes.
  [[nodiscard]] static StateSpace extended_grid(const StateSpace& grid,
                                                int length,
                                                int num_actions,
                                                HistoryKey key = HistoryKey::kFull) {
    std::vector<Axis> axes;
    axes.reserve(static_cast<std::size_t>(grid.num_features()) + static_cast<std::size_t>(length));
    for (int i = 0; i < grid.num_features(); ++i) {
      axes.push_back(grid.axis(i));
    }
    const int bins = key == HistoryKey::kFull ? num_actions + 1 : 1;
    for (int i = 0; i < length; ++i) {
      axes.push_back(Axis{kNoAction - 0.5, num_actions - 0.5, bins});
    }
    return StateSpace(std::move(axes));
  }

  /// @brief A grid of the model's input (input_bounds()): `grid`'s axes, then two bins per
  /// one-hot value, centred on 0 and 1 (for a model that keys on cells, the tabular one).
  [[nodiscard]] static StateSpace input_grid(const StateSpace& grid, int length, int num_actions) {
    std::vector<Axis> axes;
    axes.reserve(static_cast<std::size_t>(grid.num_features()) +
                 static_cast<std::size_t>(length) * static_cast<std::size_t>(num_actions));
    for (int i = 0; i < grid.num_features(); ++i) {
      axes.push_back(grid.axis(i));
    }
    for (int i = 0; i < length * num_actions; ++i) {
      axes.push_back(Axis{-0.5, 1.5, 2});
    }
    return StateSpace(std::move(axes));
  }

  /// @brief Writes the length, the action count and the slots.
  void save(BinaryWriter& w) const {
    w.i64(length_);
    w.i64(num_actions_);
    for (const double v : slots_) {
      w.i32(static_cast<std::int32_t>(v));
    }
  }

  /// @brief Reads what save() wrote into a history of the same length and action count.
  /// @throws CheckpointError naming both values on a mismatch or a slot outside [-1, |A| - 1].
  [[nodiscard]] static ActionHistory load(BinaryReader& r, int length, int num_actions) {
    r.same_i64("action history length", length);
    r.same_i64("action history actions", num_actions);
    ActionHistory h(length, num_actions);
    for (double& v : h.slots_) {
      v = r.i32_in("action history slot", -1, num_actions - 1);
    }
    return h;
  }

 private:
  static State append(const State& s, int n, double v) {
    State out(s.size() + n);
    std::copy(s.begin(), s.end(), out.begin());
    std::fill(out.begin() + s.size(), out.end(), v);
    return out;
  }

  int length_ = 0;
  int num_actions_ = 1;
  std::vector<double> slots_;
};

namespace detail {

// "History<" + name + ">" as a constant of static storage.
template <std::string_view const& Name>
struct HistoryTypeName {
  static constexpr std::size_t kSize = Name.size() + 9;
  static constexpr std::array<char, kSize> kChars = [] {
    std::array<char, kSize> c{};
    constexpr std::string_view kHead = "History<";
    std::copy(kHead.begin(), kHead.end(), c.begin());
    std::copy(Name.begin(), Name.end(), c.begin() + kHead.size());
    c[kSize - 1] = '>';
    return c;
  }();
  static constexpr std::string_view kValue{kChars.data(), kSize};
};

}  // namespace detail

/// @brief A model of the extended states of ActionHistory: the inner model `M` learns the next
/// state from the state and the one-hot history (ActionHistory::one_hot_input()), and every
/// prediction and sample gets the history shifted by its action appended, exactly (the
/// reference's PO_ETUCT: the model sees the history as input, the planner appends the new one).
///
/// The inner model has features + length * |A| inputs and predicts all of them; the history
/// part of each experience's next state it learns is the input's own one-hot history (no
/// change, which the forest's relative predictions learn as a single leaf) and what it predicts
/// there is dropped. With length 0 every call is the inner model's.
///
/// @par Thread safety
/// As M's.
template <Model M>
class HistoryModel {
 public:
  /// @brief Wraps `inner`, a model of `features + length * num_actions` features.
  /// @throws std::invalid_argument on a bad length or action count, or features outside [1,
  /// kMaxFeatures] (with the history: at most kMaxFeatures model inputs).
  HistoryModel(M inner, int features, int length, int num_actions)
      : inner_(std::move(inner)), history_(length, num_actions), features_(features) {
    constexpr const char* kWhere = "HistoryModel";
    detail::check_range(features, 1, kMaxFeatures, "features", kWhere);
    detail::check_range(features + length * num_actions, 1, kMaxFeatures,
                        "model inputs (features + history length * actions)", kWhere);
    if constexpr (requires(const M& m) { m.num_features(); }) {
      const int expected = features + length * num_actions;
      if (static_cast<int>(inner_.num_features()) != expected) {
        throw std::invalid_argument(
            std::string(kWhere) + ": the inner model has " + std::to_string(inner_.num_features()) +
            " features, expected " + std::to_string(expected) + " (" + std::to_string(features) +
            " + " + std::to_string(length) + " x " + std::to_string(num_actions) + ")");
      }
    }
  }

  /// @brief Learns a batch of experiences of extended states (see the class comment).
  /// @throws std::invalid_argument / std::out_of_range on a bad experience (nothing learned).
  bool update(std::span<const Experience> batch) {
    std::vector<Experience> inner;
    inner.reserve(batch.size());
    for (const Experience& e : batch) {
      detail::check_experience(e, num_features(), num_actions(), "HistoryModel::update");
      Experience x;
      x.state = input(e.state);
      x.action = e.action;
      x.reward = e.reward;
      x.terminal = e.terminal;
      if (!e.terminal || e.next.size() != 0) {
        x.next = x.state;  // the history part: no change
        std::copy(e.next.begin(), e.next.begin() + features_, x.next.begin());
      }
      inner.push_back(std::move(x));
    }
    return inner_.update(inner);
  }

  /// @brief The inner model's prediction at the one-hot input, each next state extended with
  /// the shifted history.
  [[nodiscard]] Prediction predict(const State& s, Action a) const {
    Prediction p = inner_.predict(input(s), a);
    for (Transition& t : p.outcomes) {
      t.next = ActionHistory::shifted(t.next, s, features_, length(), a);
    }
    return p;
  }

  /// @brief The inner model's sample at the one-hot input, its next state extended with the
  /// shifted history.
  [[nodiscard]] Outcome sample(const State& s, Action a, Rng& rng) const {
    Outcome o = inner_.sample(input(s), a, rng);
    if (o.next.size() >= features_) {
      o.next = ActionHistory::shifted(o.next, s, features_, length(), a);
    }
    return o;
  }

  /// @brief The inner model's stats.
  [[nodiscard]] Stats stats() const { return inner_.stats(); }

  /// @brief The extended state's size: features + length.
  [[nodiscard]] int num_features() const { return features_ + length(); }

  /// @brief The number of actions.
  [[nodiscard]] int num_actions() const { return history_.num_actions(); }

  /// @brief The number of actions remembered.
  [[nodiscard]] int length() const { return history_.length(); }

  /// @brief "History<" + the inner model's type + ">".
  static constexpr std::string_view kCheckpointType =
      detail::HistoryTypeName<M::kCheckpointType>::kValue;

  /// @brief Writes the sizes (checked on load), then the inner model.
  void save(BinaryWriter& w) const {
    w.i64(features_);
    w.i64(length());
    w.i64(num_actions());
    inner_.save(w);
  }

  /// @brief Replaces the inner model's learned state (all or nothing).
  /// @throws CheckpointError naming both values on a size mismatch.
  void load(BinaryReader& r) {
    r.same_i64("history model features", features_);
    r.same_i64("history model length", length());
    r.same_i64("history model actions", num_actions());
    inner_.load(r);
  }

  /// @brief The wrapped model.
  [[nodiscard]] const M& inner() const { return inner_; }

 private:
  [[nodiscard]] State input(const State& s) const {
    return length() == 0 ? s : ActionHistory::one_hot_input(s, features_, length(), num_actions());
  }

  // All set at construction, immutable after (the inner model is M's).
  M inner_;
  ActionHistory history_;  // only its sizes: the slots live in the states
  int features_ = 0;
};

/// @brief An agent `A` (SequentialAgent or ThreadedRTMBA over a HistoryModel, with a planner on
/// ActionHistory::extended_grid()) fed the extended states of an ActionHistory it keeps: each
/// observation gets the last `length` actions this agent returned appended, and each action it
/// returns is pushed. The history is emptied at every first_action() (the reference's
/// setFirst()); seed experiences are extended with the current history (empty before the first
/// episode), as the reference seeds its model.
///
/// The history is agent state: save_state() writes it before the inner agent's payload. The
/// checkpoint's kind, model and planner are the inner agent's (the model's type says History<>),
/// its sizes the extended state's.
///
/// @par Thread safety
/// As A's protocol calls: one caller at a time; stats() and health() as A's.
template <Agent A>
class ActionHistoryAgent {
 public:
  /// @brief The inner agent answers at once when A does (the real-time runner's caller).
  static constexpr bool kAnswersAtOnce = answers_at_once_v<A>;

  /// @brief An agent for states of `features` features remembering `history`'s actions, around
  /// the agent `make_inner()` returns (built in place: a threaded agent does not move).
  /// @throws std::invalid_argument if features is outside [1, kMaxFeatures].
  template <class MakeInner>
  ActionHistoryAgent(int features, ActionHistory history, MakeInner&& make_inner)
      : history_(std::move(history)), features_(features), inner_(make_inner()) {
    detail::check_range(features, 1, kMaxFeatures, "features", "ActionHistoryAgent");
    const int expected = features + history_.length();
    if (inner_.config().num_features != expected) {
      throw std::invalid_argument("ActionHistoryAgent: the inner agent takes states of " +
                                  std::to_string(inner_.config().num_features) +
                                  " features, expected " + std::to_string(expected) + " (" +
                                  std::to_string(features) + " + history " +
                                  std::to_string(history_.length()) + ")");
    }
  }

  /// @brief The inner agent's seed() with each experience's states extended by the current
  /// history. @throws as A's seed(), and std::invalid_argument on a state of the wrong size.
  void seed(std::span<const Experience> seeds) {
    std::vector<Experience> extended;
    extended.reserve(seeds.size());
    for (const Experience& e : seeds) {
      check(e.state, "ActionHistoryAgent::seed");
      const bool has_next = !e.terminal || e.next.size() != 0;
      if (has_next) {
        check(e.next, "ActionHistoryAgent::seed");
      }
      extended.push_back(Experience{history_.extend(e.state), e.action, e.reward,
                                    has_next ? history_.extend(e.next) : State{}, e.terminal});
    }
    inner_.seed(extended);
  }

  /// @brief Empties the history, then the inner agent's first_action() on the extended state;
  /// pushes the action.
  Action first_action(const State& s) {
    check(s, "ActionHistoryAgent::first_action");
    ActionHistory h = history_;
    h.reset();
    const Action a = inner_.first_action(h.extend(s));
    h.push(a);
    history_ = std::move(h);
    return a;
  }

  /// @brief The inner agent's next_action() on the extended state; pushes the action.
  Action next_action(double reward, const State& s) {
    check(s, "ActionHistoryAgent::next_action");
    const Action a = inner_.next_action(reward, history_.extend(s));
    history_.push(a);
    return a;
  }

  /// @brief The inner agent's last_action().
  void last_action(double reward) { inner_.last_action(reward); }

  /// @brief The inner agent's stats.
  [[nodiscard]] Stats stats() const { return inner_.stats(); }

  /// @brief The inner agent's health (when it has one).
  [[nodiscard]] auto health() const requires requires(const A& a) { a.health(); }

  { return inner_.health(); }

  /// @brief The inner agent's wait_learned().
  [[nodiscard]] bool wait_learned(std::chrono::nanoseconds timeout) const requires
      requires(const A& a) {
    a.wait_learned(timeout);
  }

  { return inner_.wait_learned(timeout); }

  /// @brief The history.
  [[nodiscard]] const ActionHistory& history() const { return history_; }

  /// @brief The wrapped agent.
  [[nodiscard]] const A& inner() const { return inner_; }

  /// @brief The inner agent's configuration (its sizes are the extended state's).
  [[nodiscard]] decltype(auto) config() const { return inner_.config(); }

  /// @brief The inner agent's checkpoint kind.
  static constexpr std::string_view kCheckpointKind = A::kCheckpointKind;

  /// @brief The inner agent's model type.
  static constexpr std::string_view checkpoint_model() { return A::checkpoint_model(); }

  /// @brief The inner agent's planner type.
  static constexpr std::string_view checkpoint_planner() { return A::checkpoint_planner(); }

  /// @brief Writes the history, then the inner agent's payload.
  void save_state(BinaryWriter& w) const requires requires(const A& a, BinaryWriter& bw) {
    a.save_state(bw);
  }

  {
    history_.save(w);
    inner_.save_state(w);
  }

  /// @brief Reads what save_state() wrote: all or nothing.
  /// @throws CheckpointError as A's load_state() and on a history of another size.
  void load_state(BinaryReader& r) requires requires(A& a, BinaryReader& br) { a.load_state(br); }

  {
    ActionHistory h = ActionHistory::load(r, history_.length(), history_.num_actions());
    inner_.load_state(r);
    history_ = std::move(h);
  }

 private:
  void check(const State& s, std::string_view where) const {
    detail::check_state(s, features_, where);
  }

  // Touched by the protocol calls only (one caller at a time, as A's).
  ActionHistory history_;
  int features_ = 0;
  A inner_;
};

}  // namespace rtmba
