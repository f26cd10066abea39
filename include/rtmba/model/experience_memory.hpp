// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief ExperienceMemory: the "model" of Dyna, a list of every real transition.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/model/detail/bounded.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/experience_io.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Remembers every real transition in arrival order, so a planner can replay them.
///
/// This is Dyna's model (Sutton 1990; the paper's Dyna baseline, docs/reference.md#dyna): not a
/// learned distribution but the stored samples themselves. Dyna draws an index uniformly from
/// [0, size()) and replays `operator[](i)`; unlike the reference (whose generator can return
/// `size()`, docs/reference.md#random-numbers) rtmba's `uniform_index` never leaves the range.
///
/// Copies are cheap, because the threaded agent copies the model before every update:
/// experiences are kept in full chunks of kChunkSize, immutable and shared between copies through
/// `std::shared_ptr<const ...>` (the list of chunks is itself shared), plus a private tail of fewer
/// than kChunkSize experiences. A copy therefore costs one reference count and at most
/// kChunkSize - 1 experience copies, whatever size() is; appending costs O(1) amortized (and
/// O(size() / kChunkSize) pointer copies once every kChunkSize appends, when a chunk fills and the
/// shared chunk list is extended copy-on-write). Shared chunks are never written, so a copy may be
/// updated while the original is read on another thread.
///
/// `predict(s, a)` is the empirical distribution of the stored transitions whose state and action
/// are exactly `s` and `a` (identical doubles): termination = the fraction of terminal ones,
/// reward = their mean reward, outcomes = their distinct non-terminal next states, each with its
/// share of the non-terminal ones. `sample(s, a)` returns one of those transitions uniformly. Both
/// scan the whole memory (O(size())); Dyna uses neither. With no matching transition, `predict`
/// returns `known == false` and `sample` a self-loop (next = s, reward 0, not terminal). The
/// mean reward is computed so that it stays finite for any finite rewards.
///
/// With `max_experiences` > 0, an update that leaves more than that many experiences forgets the
/// oldest, down to max_experiences - max_experiences / 16 (docs/models.md#bounded-memory):
/// indices then count from the oldest experience kept, and chunks holding only forgotten
/// experiences are freed once no copy shares them.
///
/// @par Thread safety
/// Thread-compatible: const members (including a copy) may run on several threads at once.
///
/// @code
/// ExperienceMemory memory(2, 3);                 // Mountain Car: 2 features, 3 actions
/// memory.update(std::span(&experience, 1));      // true: there is one more transition to replay
/// const Experience& e = memory[uniform_index(rng, memory.size())];
/// @endcode
class ExperienceMemory {
 public:
  /// @brief The number of experiences in one shared, immutable chunk.
  static constexpr std::size_t kChunkSize = 256;

  /// @brief An empty memory for states of `num_features` features and `num_actions` actions,
  /// holding at most `max_experiences` experiences (0: no limit, the paper's Dyna).
  /// @throws std::invalid_argument if num_features is outside [1, kMaxFeatures] or
  /// num_actions < 1.
  ExperienceMemory(int num_features, int num_actions, std::size_t max_experiences = 0)
      : num_features_(num_features),
        num_actions_(num_actions),
        max_experiences_(max_experiences),
        chunks_(std::make_shared<const ChunkList>()) {
    detail::check_range(num_features, 1, kMaxFeatures, "num_features", "ExperienceMemory");
    if (num_actions < 1) {
      throw std::invalid_argument("ExperienceMemory: num_actions is " +
                                  std::to_string(num_actions) + ", expected at least 1");
    }
    tail_.reserve(kChunkSize);
  }

  /// @brief Appends every experience of `batch`; returns true iff the batch was not empty.
  /// @throws std::invalid_argument / std::out_of_range (naming the value and the limit) if an
  /// experience has a state of the wrong size, a non-finite feature or reward, or an action
  /// outside [0, num_actions()); then nothing is appended.
  bool update(std::span<const Experience> batch) {
    for (const Experience& e : batch) {
      detail::check_experience(e, num_features_, num_actions_, "ExperienceMemory::update");
    }
    for (const Experience& e : batch) {
      append(e);
    }
    const std::size_t keep = detail::experiences_to_keep(size(), max_experiences_);
    if (keep < size()) {
      forget_oldest(size() - keep);
    }
    return !batch.empty();
  }

  /// @brief The number of stored experiences.
  [[nodiscard]] std::size_t size() const {
    return chunks_->size() * kChunkSize + tail_.size() - front_;
  }

  /// @brief The cap on stored experiences (0: none).
  [[nodiscard]] std::size_t max_experiences() const { return max_experiences_; }

  /// @brief The number of experiences forgotten under the cap so far.
  [[nodiscard]] std::uint64_t forgotten() const { return forgotten_; }

  /// @brief true if nothing is stored.
  [[nodiscard]] bool empty() const { return size() == 0; }

  /// @brief The i-th stored experience (arrival order); no range check.
  [[nodiscard]] const Experience& operator[](std::size_t index) const {
    const std::size_t i = index + front_;
    const std::size_t chunk = i / kChunkSize;
    if (chunk < chunks_->size()) {
      return (*(*chunks_)[chunk])[i % kChunkSize];
    }
    return tail_[i - chunks_->size() * kChunkSize];
  }

  /// @brief The i-th stored experience.
  /// @throws std::out_of_range if i >= size().
  [[nodiscard]] const Experience& at(std::size_t i) const {
    if (i >= size()) {
      throw std::out_of_range("ExperienceMemory::at: index " + std::to_string(i) +
                              " is outside [0, " + std::to_string(size()) + ")");
    }
    return (*this)[i];
  }

  /// @brief The empirical distribution of the stored transitions from exactly (s, a).
  /// @throws std::invalid_argument / std::out_of_range on a bad state or action.
  [[nodiscard]] Prediction predict(const State& s, Action a) const {
    detail::check_state(s, num_features_, "ExperienceMemory::predict");
    detail::check_action(a, num_actions_, "ExperienceMemory::predict");
    Prediction p;
    std::size_t matches = 0;
    for_each_match(s, a, [&](const Experience& /*e*/) { ++matches; });
    if (matches == 0) {
      return p;
    }
    // The mean of the rewards divided by their count: finite for any finite rewards.
    std::size_t terminals = 0;
    double reward_mean = 0.0;
    for_each_match(s, a, [&](const Experience& e) {
      reward_mean += e.reward / static_cast<double>(matches);
      if (e.terminal) {
        ++terminals;
        return;
      }
      for (Transition& t : p.outcomes) {
        if (t.next == e.next) {
          t.probability += 1.0;
          return;
        }
      }
      p.outcomes.push_back(Transition{e.next, 1.0});
    });
    const std::size_t non_terminal = matches - terminals;
    for (Transition& t : p.outcomes) {
      t.probability /= static_cast<double>(non_terminal);
    }
    p.reward = detail::saturate(reward_mean);
    p.termination = static_cast<double>(terminals) / static_cast<double>(matches);
    p.confidence = 1.0;
    p.known = true;
    return p;
  }

  /// @brief One stored transition from exactly (s, a), chosen uniformly (one draw of `rng`), or a
  /// self-loop with reward 0 if there is none (then `rng` is not used).
  /// @throws std::invalid_argument / std::out_of_range on a bad state or action.
  [[nodiscard]] Outcome sample(const State& s, Action a, Rng& rng) const {
    detail::check_state(s, num_features_, "ExperienceMemory::sample");
    detail::check_action(a, num_actions_, "ExperienceMemory::sample");
    std::size_t matches = 0;
    for_each_match(s, a, [&](const Experience& /*e*/) { ++matches; });
    if (matches == 0) {
      return Outcome{s, 0.0, false};
    }
    std::size_t pick = uniform_index(rng, matches);
    Outcome out{s, 0.0, false};
    for_each_match(s, a, [&](const Experience& e) {
      if (pick-- == 0) {
        out = Outcome{e.terminal ? s : e.next, e.reward, e.terminal};
      }
    });
    return out;
  }

  /// @brief {"experiences": size(), "forgotten": forgotten(), "model_bytes": an estimate of the
  /// bytes the experiences use}.
  [[nodiscard]] Stats stats() const {
    const std::size_t per =
        sizeof(Experience) + 2 * static_cast<std::size_t>(num_features_) * sizeof(double);
    const std::size_t held = chunks_->size() * kChunkSize + tail_.capacity();
    return Stats{{"experiences", static_cast<double>(size())},
                 {"forgotten", static_cast<double>(forgotten_)},
                 {"model_bytes", static_cast<double>(held * per)}};
  }

  /// @brief The name of this model type in checkpoints.
  static constexpr std::string_view kCheckpointType = "ExperienceMemory";

  /// @brief The largest number of experiences a checkpoint may hold.
  static constexpr std::uint64_t kMaxCheckpointExperiences = std::uint64_t{1} << 32U;

  /// @brief Writes the sizes, the cap, the forgotten count, the chunk layout and every
  /// experience (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.i64(num_features_);
    w.i64(num_actions_);
    w.size(max_experiences_);
    w.u64(forgotten_);
    w.size(front_);
    w.size(size());
    for (std::size_t i = 0; i < size(); ++i) {
      write_experience(w, (*this)[i]);
    }
  }

  /// @brief Replaces the content with what save() wrote; the sizes and the cap must be this
  /// memory's.
  /// @throws CheckpointError (or std::invalid_argument for an invalid experience) on any
  /// mismatch or corruption; then this memory is unchanged.
  void load(BinaryReader& r) {
    r.same_i64("ExperienceMemory num_features", num_features_);
    r.same_i64("ExperienceMemory num_actions", num_actions_);
    r.same_u64("ExperienceMemory max_experiences", max_experiences_);
    const std::uint64_t forgotten = r.u64("ExperienceMemory forgotten");
    const std::uint64_t front = r.u64("ExperienceMemory front");
    if (front >= kChunkSize) {
      r.fail("ExperienceMemory front is " + std::to_string(front) + ", expected below " +
             std::to_string(kChunkSize));
    }
    const std::size_t n = r.count("ExperienceMemory experiences", kMaxCheckpointExperiences,
                                  experience_min_bytes(num_features_));
    // A partly forgotten first chunk is a full one: front + n must reach past it.
    if (front > 0 && front + n < kChunkSize) {
      r.fail("ExperienceMemory front is " + std::to_string(front) + " with " + std::to_string(n) +
             " experiences, expected front + experiences of at least " +
             std::to_string(kChunkSize));
    }
    if (max_experiences_ > 0 && n > max_experiences_) {
      r.fail("ExperienceMemory experiences is " + std::to_string(n) + ", expected at most " +
             "max_experiences " + std::to_string(max_experiences_));
    }
    ExperienceMemory fresh(num_features_, num_actions_, max_experiences_);
    fresh.forgotten_ = forgotten;
    for (std::size_t i = 0; i < n; ++i) {
      const Experience e = read_experience(r, num_features_, num_actions_, "experience", i);
      if (i == 0) {
        // The forgotten slots of the first chunk, rebuilt so that the chunks are laid out (and
        // later forgotten, and counted in model_bytes) as in the memory that was saved.
        for (std::uint64_t j = 0; j < front; ++j) {
          fresh.append(e);
        }
      }
      fresh.append(e);
    }
    fresh.front_ = static_cast<std::size_t>(front);
    *this = std::move(fresh);
  }

  /// @brief The number of state features.
  [[nodiscard]] int num_features() const { return num_features_; }

  /// @brief The number of actions.
  [[nodiscard]] int num_actions() const { return num_actions_; }

 private:
  using Chunk = std::vector<Experience>;
  using ChunkList = std::vector<std::shared_ptr<const Chunk>>;

  void append(const Experience& e) {
    tail_.push_back(e);
    if (tail_.size() == kChunkSize) {
      // Seal the tail into an immutable chunk; extend a copy of the shared chunk list, so other
      // copies of this memory keep seeing exactly their own experiences.
      auto chunk = std::make_shared<const Chunk>(std::move(tail_));
      auto list = std::make_shared<ChunkList>();
      list->reserve(chunks_->size() + 1);
      *list = *chunks_;
      list->push_back(std::move(chunk));
      chunks_ = std::move(list);
      tail_ = Chunk();
      tail_.reserve(kChunkSize);
    }
  }

  // Forgets the k <= size() oldest experiences: whole chunks leave the (copied) chunk list, a
  // partly forgotten first chunk is skipped by front_, and with no chunk left the tail shrinks.
  void forget_oldest(std::size_t k) {
    forgotten_ += k;
    k += front_;
    front_ = 0;
    const std::size_t whole = std::min(k / kChunkSize, chunks_->size());
    if (whole > 0) {
      chunks_ = std::make_shared<const ChunkList>(
          chunks_->begin() + static_cast<std::ptrdiff_t>(whole), chunks_->end());
      k -= whole * kChunkSize;
    }
    if (!chunks_->empty()) {
      front_ = k;
    } else {
      tail_.erase(tail_.begin(), tail_.begin() + static_cast<std::ptrdiff_t>(k));
    }
  }

  template <class F>
  void for_each_match(const State& s, Action a, F&& f) const {
    const std::size_t n = size();
    for (std::size_t i = 0; i < n; ++i) {
      const Experience& e = (*this)[i];
      if (e.action == a && e.state.size() == s.size() && e.state == s) {
        f(e);
      }
    }
  }

  int num_features_;
  int num_actions_;
  std::size_t max_experiences_;
  std::uint64_t forgotten_ = 0;
  std::shared_ptr<const ChunkList> chunks_;  // full chunks, shared with copies
  Chunk tail_;                               // fewer than kChunkSize newest experiences
  std::size_t front_ = 0;  // forgotten experiences at the start of (*chunks_)[0], < kChunkSize
};

static_assert(Model<ExperienceMemory>, "ExperienceMemory must satisfy the Model concept");

}  // namespace rtmba
