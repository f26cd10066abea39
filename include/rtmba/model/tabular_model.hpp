// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief TabularModel: the R-Max style count-based model over a discretized state space.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <limits>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/model/detail/bounded.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/checkpoint_settings.hpp>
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
  /// @brief The most experiences the counts are made of; 0: no limit (R-Max counts every
  /// visit). With a limit the model remembers each counted experience (its pair, next cell and
  /// reward, 24 bytes) and an update that leaves more than max_experiences takes the oldest
  /// out of the counts, down to max_experiences - max_experiences / 16
  /// (docs/models.md#bounded-memory).
  std::size_t max_experiences = 0;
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
/// Rewards are learned clamped to the reward range and states fall in the edge cells of the
/// space (docs/models.md#bounded-models), so every prediction is finite; the experiences whose
/// reward was clamped are counted (model_clamped_rewards).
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
    // Entries are keyed cell * num_actions + action in 64 bits.
    if (space_.size() > std::numeric_limits<std::int64_t>::max() / num_actions_) {
      throw std::invalid_argument(
          "TabularModel: " + std::to_string(space_.size()) + " cells x " +
          std::to_string(num_actions_) + " actions do not fit the 64-bit entry key (at most " +
          std::to_string(std::numeric_limits<std::int64_t>::max() / num_actions_) +
          " cells with this many actions)");
    }
    detail::check_limit(cfg_.known_threshold, limits::kKnownThreshold, "known_threshold",
                        "TabularModel");
    detail::check_limit(cfg_.gamma, limits::kDiscountBelowOne, "gamma", "TabularModel");
    constexpr double kMag = detail::kMaxDeclaredMagnitude;
    detail::check_range(rewards_.min, -kMag, kMag, "rewards.min", "TabularModel");
    detail::check_range(rewards_.max, rewards_.min, kMag, "rewards.max", "TabularModel");
    rmax_ = cfg_.rmax.value_or(rewards_.max);
    detail::check_range(rmax_, -kMag, kMag, "rmax", "TabularModel");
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
    std::vector<Counted> counted;
    std::uint64_t clamped = 0;
    for (const Experience& e : batch) {
      const std::int64_t cell = space_.index_unchecked(e.state);
      const std::int64_t k = key(cell, e.action);
      bool clamped_reward = false;
      const double reward =
          detail::clamp_into(e.reward, rewards_.min, rewards_.max, clamped_reward);
      clamped += clamped_reward ? 1U : 0U;
      auto it = touched.find(k);
      if (it == touched.end()) {
        const auto old = table_.find(k);
        it = touched.emplace(k, old == table_.end() ? Entry{} : old->second).first;
      }
      Entry& en = it->second;
      ++en.visits;
      en.reward_sum += reward;
      std::int64_t next = -1;
      if (e.terminal) {
        ++en.terminals;
      } else {
        next = space_.index_unchecked(e.next);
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
      if (cfg_.max_experiences > 0) {
        counted.push_back(Counted{k, next, reward});
      }
    }
    // Commit: create the missing entries first (the only step that can throw, undone on
    // failure), then swap the new counts in, which cannot throw.
    std::vector<std::int64_t> inserted;
    inserted.reserve(touched.size());
    std::size_t queued = 0;
    try {
      for (const auto& [k, en] : touched) {
        if (table_.try_emplace(k).second) {
          inserted.push_back(k);
        }
      }
      for (const Counted& c : counted) {
        history_.push_back(c);
        ++queued;
      }
    } catch (...) {
      for (const std::int64_t k : inserted) {
        table_.erase(k);
      }
      history_.erase(history_.end() - static_cast<std::ptrdiff_t>(queued), history_.end());
      throw;
    }
    for (auto& [k, en] : touched) {
      std::swap(table_.find(k)->second, en);
    }
    experiences_ += batch.size();
    clamped_rewards_ += clamped;
    // Forget the oldest counted experiences under the cap (nothing here allocates or throws
    // but the change list, built last).
    const std::size_t keep = detail::experiences_to_keep(history_.size(), cfg_.max_experiences);
    std::vector<std::int64_t> forgotten_cells;
    while (history_.size() > keep) {
      forgotten_cells.push_back(history_.front().key / num_actions_);
      uncount(history_.front());
      history_.pop_front();
      --experiences_;
      ++forgotten_;
    }
    cells.insert(cells.end(), forgotten_cells.begin(), forgotten_cells.end());
    std::sort(cells.begin(), cells.end());
    cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
    ChangeSet cs;
    cs.all = false;
    cs.regions.reserve(cells.size());
    for (const std::int64_t c : cells) {
      cs.regions.push_back(cell_box(c));
    }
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

  /// @brief model_experiences (counted now), model_forgotten, model_clamped_rewards,
  /// model_bytes (an estimate), model_state_actions (visited pairs), model_known (known pairs),
  /// model_version.
  [[nodiscard]] Stats stats() const {
    double known_pairs = 0.0;
    for (const auto& [k, en] : table_) {
      known_pairs += en.visits >= static_cast<std::uint32_t>(cfg_.known_threshold) ? 1.0 : 0.0;
    }
    const std::size_t bytes =
        sizeof(TabularModel) + history_.size() * sizeof(Counted) +
        table_.size() * (sizeof(std::pair<const std::int64_t, Entry>) + 2 * sizeof(void*));
    std::size_t next_entries = 0;
    for (const auto& [k, en] : table_) {
      next_entries += en.next.capacity();
    }
    return Stats{
        {"model_experiences", static_cast<double>(experiences_)},
        {"model_forgotten", static_cast<double>(forgotten_)},
        {"model_clamped_rewards", static_cast<double>(clamped_rewards_)},
        {"model_bytes", static_cast<double>(
                            bytes + next_entries * sizeof(std::pair<std::int64_t, std::uint32_t>))},
        {"model_state_actions", static_cast<double>(table_.size())},
        {"model_known", known_pairs},
        {"model_version", static_cast<double>(version_)}};
  }

  /// @brief The number of updates that changed the model (every non-empty batch).
  [[nodiscard]] std::uint64_t version() const { return version_; }

  /// @brief The cells (boxes, any action) of the latest update's experiences.
  [[nodiscard]] const ChangeSet& last_changes() const { return last_changes_; }

  /// @brief The name of this model type in checkpoints.
  static constexpr std::string_view kCheckpointType = "TabularModel";

  /// @brief Writes the settings (checked on load), every (cell, action) entry in key order,
  /// the experience count, the version and the last change set (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    SettingsCoder settings_out("TabularModel", w);
    settings(settings_out);
    std::vector<std::int64_t> keys;
    keys.reserve(table_.size());
    for (const auto& [k, en] : table_) {
      keys.push_back(k);
    }
    std::sort(keys.begin(), keys.end());
    w.size(keys.size());
    for (const std::int64_t k : keys) {
      const Entry& en = table_.at(k);
      w.i64(k);
      w.u32(en.visits);
      w.u32(en.terminals);
      w.f64(en.reward_sum);
      w.size(en.next.size());
      for (const auto& [cell, count] : en.next) {
        w.i64(cell);
        w.u32(count);
      }
    }
    w.size(experiences_);
    w.u64(forgotten_);
    w.u64(clamped_rewards_);
    w.size(history_.size());
    for (const Counted& c : history_) {
      w.i64(c.key);
      w.i64(c.next);
      w.f64(c.reward);
    }
    w.u64(version_);
    write_changes(w, last_changes_);
  }

  /// @brief Replaces the counts with what save() wrote; the settings must equal this model's.
  /// @throws CheckpointError naming both values on a mismatch, or the value and the limit on
  /// corruption (keys out of range or unordered, counts that do not add up); then this model
  /// is unchanged.
  void load(BinaryReader& r) {
    SettingsCoder settings_in("TabularModel", r);
    settings(settings_in);
    const std::int64_t cells = space_.size();
    const std::int64_t max_key = cells * num_actions_ - 1;
    const std::size_t n =
        r.count("TabularModel entries", static_cast<std::uint64_t>(max_key + 1), 8 + 4 + 4 + 8 + 8);
    std::unordered_map<std::int64_t, Entry> table;
    table.reserve(n);
    std::int64_t last = -1;
    for (std::size_t i = 0; i < n; ++i) {
      const std::int64_t k = r.i64_in("TabularModel entry key", last + 1, max_key);
      last = k;
      Entry en;
      en.visits = r.u32("TabularModel visits");
      en.terminals = r.u32("TabularModel terminals");
      en.reward_sum = r.finite("TabularModel reward sum");
      const std::size_t m = r.count("TabularModel successors", en.visits, 12);
      std::uint64_t total = en.terminals;
      std::int64_t prev = -1;
      en.next.reserve(m);
      for (std::size_t j = 0; j < m; ++j) {
        const std::int64_t cell = r.i64_in("TabularModel successor cell", prev + 1, cells - 1);
        prev = cell;
        const std::uint32_t count = r.u32("TabularModel successor count");
        if (count == 0) {
          r.fail("TabularModel successor count is 0, expected at least 1");
        }
        total += count;
        en.next.emplace_back(cell, count);
      }
      if (en.visits == 0 || total != en.visits) {
        r.fail("TabularModel entry " + std::to_string(k) + " has " + std::to_string(en.visits) +
               " visits but " + std::to_string(total) +
               " terminals and successors, expected equal and at least 1");
      }
      table.emplace(k, std::move(en));
    }
    const std::size_t experiences =
        r.count("TabularModel experiences", std::numeric_limits<std::uint64_t>::max(), 0);
    std::uint64_t visits = 0;
    for (const auto& [k, en] : table) {
      visits += en.visits;
    }
    if (visits != experiences) {
      r.fail("TabularModel experiences is " + std::to_string(experiences) +
             ", expected the entries' visits " + std::to_string(visits));
    }
    const std::uint64_t forgotten = r.u64("TabularModel forgotten");
    const std::uint64_t clamped_rewards = r.u64("TabularModel clamped rewards");
    if (clamped_rewards > forgotten && clamped_rewards - forgotten > experiences) {
      r.fail("TabularModel clamped rewards is " + std::to_string(clamped_rewards) +
             ", expected at most the " + std::to_string(experiences) + " + " +
             std::to_string(forgotten) + " experiences counted");
    }
    std::deque<Counted> history = read_history(r, table, experiences, cells, max_key);
    const std::uint64_t version = r.u64("TabularModel version");
    ChangeSet changes =
        read_changes(r, space_.num_features(), static_cast<std::size_t>(max_key + 1));
    table_ = std::move(table);
    experiences_ = experiences;
    forgotten_ = forgotten;
    clamped_rewards_ = clamped_rewards;
    history_ = std::move(history);
    version_ = version;
    last_changes_ = std::move(changes);
  }

 private:
  void settings(SettingsCoder& s) const {
    s.grid(space_, num_actions_);
    s.i64("known_threshold", cfg_.known_threshold);
    s.f64("rmax", rmax_);
    s.f64("gamma", cfg_.gamma);
    s.f64("rewards.min", rewards_.min);
    s.f64("rewards.max", rewards_.max);
    s.u64("max_experiences", cfg_.max_experiences);
  }

  struct Entry {
    std::uint32_t visits = 0;
    std::uint32_t terminals = 0;
    double reward_sum = 0.0;
    std::vector<std::pair<std::int64_t, std::uint32_t>> next;  // next cell -> count, sorted
  };

  // One counted experience, remembered under a max_experiences cap.
  struct Counted {
    std::int64_t key = 0;    // key(cell, action)
    std::int64_t next = -1;  // the next cell, -1 for a terminal experience
    double reward = 0.0;     // as counted (clamped)
  };

  // Reads the counted experiences of a capped model (none without a cap): every one within the
  // grid and its counts together exactly those of `table` (so that forgetting each takes it out
  // of an entry that holds it).
  [[nodiscard]] std::deque<Counted> read_history(
      BinaryReader& r,
      const std::unordered_map<std::int64_t, Entry>& table,
      std::size_t experiences,
      std::int64_t cells,
      std::int64_t max_key) const {
    const std::size_t n = r.count("TabularModel history", cfg_.max_experiences, 8 + 8 + 8);
    if (cfg_.max_experiences > 0 && n != experiences) {
      r.fail("TabularModel history holds " + std::to_string(n) +
             " experiences, expected the experiences counted, " + std::to_string(experiences));
    }
    std::deque<Counted> history;
    // What the history has not yet matched of each entry's counts.
    std::unordered_map<std::int64_t, Entry> left;
    for (std::size_t i = 0; i < n; ++i) {
      Counted c;
      c.key = r.i64_in("TabularModel history key", 0, max_key);
      c.next = r.i64_in("TabularModel history next cell", -1, cells - 1);
      c.reward = r.finite("TabularModel history reward");
      bool outside = false;
      (void)detail::clamp_into(c.reward, rewards_.min, rewards_.max, outside);
      if (outside) {
        r.fail("TabularModel history reward is " + std::to_string(c.reward) +
               ", outside the reward range widened by its width");
      }
      const auto it = table.find(c.key);
      if (it == table.end()) {
        r.fail("TabularModel history key " + std::to_string(c.key) + " has no entry");
      }
      const auto lit = left.try_emplace(c.key, it->second).first;
      Entry& en = lit->second;
      if (en.visits == 0) {
        r.fail("TabularModel history has more experiences of key " + std::to_string(c.key) +
               " than its " + std::to_string(it->second.visits) + " visits");
      }
      --en.visits;
      if (c.next < 0) {
        if (en.terminals == 0) {
          r.fail("TabularModel history has more terminal experiences of key " +
                 std::to_string(c.key) + " than its " + std::to_string(it->second.terminals));
        }
        --en.terminals;
      } else {
        auto pos = std::lower_bound(en.next.begin(), en.next.end(), c.next,
                                    [](const std::pair<std::int64_t, std::uint32_t>& x,
                                       std::int64_t v) { return x.first < v; });
        if (pos == en.next.end() || pos->first != c.next || pos->second == 0) {
          r.fail("TabularModel history has more experiences of key " + std::to_string(c.key) +
                 " to cell " + std::to_string(c.next) + " than its successor counts");
        }
        --pos->second;
      }
      history.push_back(c);
    }
    // n == experiences == the sum of the visits, and no count went below zero: every count of
    // the table is matched exactly.
    return history;
  }

  // Takes a counted experience out of its entry's counts (erasing an entry left with no visit).
  // Allocates nothing.
  void uncount(const Counted& c) {
    const auto it = table_.find(c.key);
    Entry& en = it->second;
    --en.visits;
    en.reward_sum -= c.reward;
    if (c.next < 0) {
      --en.terminals;
    } else {
      auto pos = std::lower_bound(en.next.begin(), en.next.end(), c.next,
                                  [](const std::pair<std::int64_t, std::uint32_t>& x,
                                     std::int64_t v) { return x.first < v; });
      if (--pos->second == 0) {
        en.next.erase(pos);
      }
    }
    if (en.visits == 0) {
      table_.erase(it);
    }
  }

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
  std::size_t experiences_ = 0;        // experiences counted now
  std::uint64_t forgotten_ = 0;        // experiences taken out of the counts under the cap
  std::uint64_t clamped_rewards_ = 0;  // experiences counted with the reward clamped
  std::deque<Counted> history_;        // the counted experiences, oldest first, under a cap
  std::uint64_t version_ = 0;
  ChangeSet last_changes_;
};

static_assert(Model<TabularModel>, "TabularModel must satisfy rtmba::Model");
static_assert(ReportsChanges<TabularModel>, "TabularModel must satisfy rtmba::ReportsChanges");

}  // namespace rtmba
