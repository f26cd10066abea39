// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief TabularModel: the R-Max style count-based model over a discretized state space.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Default discount the optimistic value of unknown pairs is computed with
/// (docs/reference.md#our-decisions).
inline constexpr double kDefaultTabularGamma = kDefaultGamma;

/// @brief Settings of a TabularModel.
struct TabularModelConfig {
  /// @brief A (cell, action) with fewer visits than this is unknown (R-Max's M); at least 1.
  int known_threshold = kDefaultKnownThreshold;
  /// @brief The largest one-step reward R-Max is optimistic with; unset = the reward range's
  /// max.
  std::optional<double> rmax;
  /// @brief The planner's discount: an unknown pair's reward is rmax / (1 - gamma).
  double gamma = kDefaultTabularGamma;
};

/// @brief R-Max's model (Brafman & Tennenholtz 2002; the reference's `--agent rmax`,
/// docs/reference.md#r-max), the exact planners' reference model in Hester, Quinlan & Stone (ICRA
/// 2012).
///
/// Counts, per discretized (cell, action): visits, terminal visits, the reward sum and how often
/// each next cell followed a non-terminal visit. A pair with at least `known_threshold` visits is
/// known and predicts the empirical distribution: the next states are the centres
/// (StateSpace::center) of the observed next cells with their frequencies among non-terminal
/// visits, the reward is the mean reward and the termination probability the fraction of terminal
/// visits. An unknown pair predicts `known = false`, reward qmax = rmax / (1 - gamma) and
/// termination probability 1 (the reference's EXPLORE_UNKNOWN form): under the backup
/// Q = R + gamma * (1 - term) * sum P max Q' this gives Q(s, a) = rmax / (1 - gamma), the
/// optimistic maximum return, whatever the values elsewhere.
///
/// A copy copies the table (O(visited pairs)); this model is for exact planners, which do not
/// copy it per step.
///
/// @par Thread safety
/// Thread-compatible: predict(), sample() (each caller with its own Rng), stats() and the other
/// const members may run concurrently; update() needs exclusive access.
///
/// @code
/// TabularModel model(env.state_space(100), env.num_actions(), env.reward_range());
/// model.update(batch);
/// Prediction p = model.predict(s, a);   // p.known == false until (s, a) has M visits
/// @endcode
class TabularModel {
 public:
  /// @brief An empty model over `space` with `num_actions` actions and rewards in `rewards`.
  /// @throws std::invalid_argument on an invalid config (threshold < 1, gamma outside [0, 1),
  /// non-finite rmax) or num_actions < 1.
  TabularModel(StateSpace space, int num_actions, RewardRange rewards, TabularModelConfig cfg = {})
      : space_(std::move(space)), num_actions_(num_actions), rewards_(rewards), cfg_(cfg) {
    if (num_actions_ < 1) {
      throw std::invalid_argument("TabularModel: num_actions is " + std::to_string(num_actions_) +
                                  ", expected at least 1");
    }
    detail::check_limit(cfg_.known_threshold, limits::kKnownThreshold, "known_threshold",
                        "TabularModel");
    detail::check_limit(cfg_.gamma, limits::kDiscountBelowOne, "gamma", "TabularModel");
    rmax_ = cfg_.rmax.value_or(rewards_.max);
    detail::check_finite(rmax_, "rmax", "TabularModel");
    qmax_ = rmax_ / (1.0 - cfg_.gamma);
  }

  /// @brief Counts a batch of experiences. Every experience is checked first; on bad input
  /// nothing is counted (strong guarantee).
  /// @return true iff the batch was not empty (every visit changes some count).
  /// @throws std::invalid_argument on a non-finite value or wrong state size,
  /// std::out_of_range on an action outside [0, num_actions).
  bool update(std::span<const Experience> batch) {
    const int nf = space_.num_features();
    for (const Experience& e : batch) {
      detail::check_experience(e, nf, num_actions_, "TabularModel::update");
    }
    if (batch.empty()) {
      return false;
    }
    // Work on copies of the touched entries and commit them at the end (strong guarantee).
    std::unordered_map<std::int64_t, Entry> touched;
    std::vector<std::int64_t> cells;
    for (const Experience& e : batch) {
      const std::int64_t cell = space_.index_unchecked(e.state);
      const std::int64_t k = key(cell, e.action);
      auto it = touched.find(k);
      if (it == touched.end()) {
        const auto old = table_.find(k);
        it = touched.emplace(k, old == table_.end() ? Entry{} : old->second).first;
      }
      Entry& en = it->second;
      ++en.visits;
      en.reward_sum += e.reward;
      if (e.terminal) {
        ++en.terminals;
      } else {
        const std::int64_t next = space_.index_unchecked(e.next);
        auto pos = std::lower_bound(en.next.begin(), en.next.end(), next,
                                    [](const std::pair<std::int64_t, std::uint32_t>& x,
                                       std::int64_t c) { return x.first < c; });
        if (pos != en.next.end() && pos->first == next) {
          ++pos->second;
        } else {
          en.next.insert(pos, {next, 1U});
        }
      }
      cells.push_back(cell);
    }
    std::sort(cells.begin(), cells.end());
    cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
    ChangeSet cs;
    cs.all = false;
    cs.regions.reserve(cells.size());
    for (const std::int64_t c : cells) {
      cs.regions.push_back(cell_box(c));
    }
    // Commit: create the missing entries first (the only step that can throw, undone on
    // failure), then swap the new counts in, which cannot throw.
    std::vector<std::int64_t> inserted;
    inserted.reserve(touched.size());
    try {
      for (const auto& [k, en] : touched) {
        if (table_.try_emplace(k).second) {
          inserted.push_back(k);
        }
      }
    } catch (...) {
      for (const std::int64_t k : inserted) {
        table_.erase(k);
      }
      throw;
    }
    for (auto& [k, en] : touched) {
      std::swap(table_.find(k)->second, en);
    }
    experiences_ += batch.size();
    last_changes_ = std::move(cs);
    ++version_;
    return true;
  }

  /// @brief The model's prediction for (s, a) (see the class comment).
  /// @throws std::invalid_argument / std::out_of_range on a bad state or action.
  [[nodiscard]] Prediction predict(const State& s, Action a) const {
    detail::check_state(s, space_.num_features(), "TabularModel::predict");
    detail::check_action(a, num_actions_, "TabularModel::predict");
    Prediction p;
    const Entry* en = find(s, a);
    if (en == nullptr || en->visits < static_cast<std::uint32_t>(cfg_.known_threshold)) {
      p.reward = qmax_;
      p.termination = 1.0;
      p.confidence = 0.0;
      p.known = false;
      return p;
    }
    const auto visits = static_cast<double>(en->visits);
    p.reward = en->reward_sum / visits;
    p.termination = static_cast<double>(en->terminals) / visits;
    p.confidence = 1.0;
    p.known = true;
    const auto continuing = static_cast<double>(en->visits - en->terminals);
    p.outcomes.reserve(en->next.size());
    for (const auto& [cell, count] : en->next) {
      p.outcomes.push_back(
          Transition{space_.center(cell), static_cast<double>(count) / continuing});
    }
    return p;
  }

  /// @brief One outcome for (s, a): for a known pair, terminal with the empirical termination
  /// probability, otherwise a next cell centre drawn with its frequency, and the mean reward;
  /// for an unknown pair {s, qmax, terminal}. Does not allocate.
  /// @throws std::invalid_argument / std::out_of_range on a bad state or action.
  [[nodiscard]] Outcome sample(const State& s, Action a, Rng& rng) const {
    detail::check_state(s, space_.num_features(), "TabularModel::sample");
    detail::check_action(a, num_actions_, "TabularModel::sample");
    const Entry* en = find(s, a);
    if (en == nullptr || en->visits < static_cast<std::uint32_t>(cfg_.known_threshold)) {
      return Outcome{s, qmax_, true};
    }
    Outcome o;
    o.reward = en->reward_sum / static_cast<double>(en->visits);
    std::uint64_t r = uniform_index(rng, en->visits);
    if (r < en->terminals) {
      o.next = s;
      o.terminal = true;
      return o;
    }
    r -= en->terminals;
    for (const auto& [cell, count] : en->next) {
      if (r < count) {
        o.next = space_.center(cell);
        return o;
      }
      r -= count;
    }
    o.next = space_.center(en->next.back().first);  // unreachable: the counts sum up
    return o;
  }

  /// @brief Visits of the cell of s with action a.
  [[nodiscard]] int visits(const State& s, Action a) const {
    detail::check_state(s, space_.num_features(), "TabularModel::visits");
    detail::check_action(a, num_actions_, "TabularModel::visits");
    const Entry* en = find(s, a);
    return en == nullptr ? 0 : static_cast<int>(en->visits);
  }

  /// @brief true if the cell of s with action a has at least known_threshold visits.
  [[nodiscard]] bool known(const State& s, Action a) const {
    return visits(s, a) >= cfg_.known_threshold;
  }

  /// @brief The optimistic value of unknown pairs, rmax / (1 - gamma).
  [[nodiscard]] double qmax() const { return qmax_; }

  /// @brief The state space the model counts over.
  [[nodiscard]] const StateSpace& space() const { return space_; }

  /// @brief The number of state features (the state space's axes).
  [[nodiscard]] int num_features() const { return space_.num_features(); }

  /// @brief The number of actions.
  [[nodiscard]] int num_actions() const { return num_actions_; }

  /// @brief model_experiences, model_state_actions (visited pairs), model_known (known pairs),
  /// model_version.
  [[nodiscard]] Stats stats() const {
    double known_pairs = 0.0;
    for (const auto& [k, en] : table_) {
      known_pairs += en.visits >= static_cast<std::uint32_t>(cfg_.known_threshold) ? 1.0 : 0.0;
    }
    return Stats{{"model_experiences", static_cast<double>(experiences_)},
                 {"model_state_actions", static_cast<double>(table_.size())},
                 {"model_known", known_pairs},
                 {"model_version", static_cast<double>(version_)}};
  }

  /// @brief The number of updates that changed the model (every non-empty batch).
  [[nodiscard]] std::uint64_t version() const { return version_; }

  /// @brief The cells (boxes, any action) of the latest update's experiences.
  [[nodiscard]] const ChangeSet& last_changes() const { return last_changes_; }

 private:
  struct Entry {
    std::uint32_t visits = 0;
    std::uint32_t terminals = 0;
    double reward_sum = 0.0;
    std::vector<std::pair<std::int64_t, std::uint32_t>> next;  // next cell -> count, sorted
  };

  [[nodiscard]] std::int64_t key(std::int64_t cell, Action a) const {
    return cell * num_actions_ + a;
  }

  [[nodiscard]] const Entry* find(const State& s, Action a) const {
    const auto it = table_.find(key(space_.index_unchecked(s), a));
    return it == table_.end() ? nullptr : &it->second;
  }

  // The box of cell c: [lo + b w, lo + (b + 1) w] per feature.
  [[nodiscard]] Region cell_box(std::int64_t c) const {
    const State centre = space_.center(c);
    Region r{centre, centre};
    for (int i = 0; i < space_.num_features(); ++i) {
      const double half = 0.5 * space_.axis(i).width();
      r.lo[i] = centre[i] - half;
      r.hi[i] = centre[i] + half;
    }
    return r;
  }

  StateSpace space_;
  int num_actions_;
  RewardRange rewards_;
  TabularModelConfig cfg_;
  double rmax_ = 0.0;
  double qmax_ = 0.0;
  std::unordered_map<std::int64_t, Entry> table_;
  std::size_t experiences_ = 0;
  std::uint64_t version_ = 0;
  ChangeSet last_changes_;
};

static_assert(Model<TabularModel>, "TabularModel must satisfy rtmba::Model");
static_assert(ReportsChanges<TabularModel>, "TabularModel must satisfy rtmba::ReportsChanges");

}  // namespace rtmba
