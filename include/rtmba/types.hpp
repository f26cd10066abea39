// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Vocabulary types shared by every component: states, actions, experiences, predictions,
/// planning budgets and statistics.

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <map>
#include <optional>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace rtmba {

/// @brief The largest number of features a State can hold (larger sizes are refused).
inline constexpr int kMaxFeatures = 1024;

/// @brief States of up to this many features keep them inside the object, without the heap.
///
/// 15 covers a 7-joint arm (14 joint angles and velocities) plus one, and makes sizeof(State)
/// exactly 128 bytes (two cache lines); 16 would cost 8 bytes more per State.
// State keeps its own storage rather than boost::container::small_vector<double, 15>: that one
// is 144 bytes and made ThreadedRTMBA's act() measurably slower (benchmarks/micro/bench_state.cpp
// and bench_agent_latency.cpp measure it).
inline constexpr int kInlineFeatures = 15;

/// @brief A state: a vector of real-valued features whose size is set at run time.
///
/// Up to kInlineFeatures features live inside the object, so creating, copying or moving a small
/// State (2 features for Mountain Car, 4 for the car, 14 for a 7-joint arm) never allocates;
/// larger states, up to kMaxFeatures, keep theirs on the heap (a move then steals the block).
/// `State(n)` is n zeros; a moved-from State is empty (size 0). A size outside [0, kMaxFeatures]
/// is refused with an exception in every build type.
///
/// Element access (`s[i]`, `s(i)`) is unchecked, as for std::vector; `at(i)` checks. Arithmetic
/// (`+`, `-`, `* scalar`) is feature-wise and refuses states of different sizes. The comma
/// initializer `s << a, b, c;` writes exactly size() values in order: one too many throws at
/// once, too few throw when the statement ends (both std::length_error).
///
/// @par Thread safety
/// Thread-compatible (a value type).
///
/// @code
/// State s(2);            // (0, 0)
/// s << -0.5, 0.0;        // exactly 2 values
/// State t = s + State::Constant(2, 0.1);
/// @endcode
class State {
 public:
  /// @brief The type of sizes and indices (signed, as std::ranges::ssize).
  using Index = std::ptrdiff_t;
  using value_type = double;
  using iterator = double*;
  using const_iterator = const double*;

  /// @brief Fills a State in order with `s << a, b, c;` and checks the count (see State).
  class CommaInitializer {
   public:
    CommaInitializer(const CommaInitializer&) = delete;
    CommaInitializer& operator=(const CommaInitializer&) = delete;
    CommaInitializer(CommaInitializer&&) = delete;
    CommaInitializer& operator=(CommaInitializer&&) = delete;

    /// @brief Writes the next value.
    /// @throws std::length_error if the State already holds size() values from this initializer.
    CommaInitializer& operator,(double v) {
      if (next_ >= s_.size()) {
        done_ = true;  // reported here; the destructor must not throw a second time
        throw std::length_error("State: comma initializer given more than " +
                                std::to_string(s_.size()) + " values for a state of size " +
                                std::to_string(s_.size()));
      }
      s_[next_++] = v;
      return *this;
    }

    /// @brief Checks that every feature was written.
    /// @throws std::length_error if fewer than size() values were given (unless an exception is
    /// already propagating).
    // Throwing here is the point (too few values is an error the caller must see) and is safe:
    // never while another exception propagates.
    ~CommaInitializer() noexcept(false) {  // NOLINT(bugprone-exception-escape)
      if (!done_ && next_ != s_.size() && std::uncaught_exceptions() == uncaught_) {
        throw std::length_error("State: comma initializer given " + std::to_string(next_) +
                                " values for a state of size " + std::to_string(s_.size()));
      }
    }

   private:
    friend class State;

    CommaInitializer(State& s, double first) : s_(s), uncaught_(std::uncaught_exceptions()) {
      if (s_.size() == 0) {
        throw std::length_error("State: comma initializer given values for a state of size 0");
      }
      s_[next_++] = first;
    }

    State& s_;
    Index next_ = 0;
    int uncaught_;
    bool done_ = false;
  };

  /// @brief An empty state (size 0).
  State() noexcept = default;

  /// @brief A state of `n` features, all 0.
  /// @throws std::invalid_argument if n < 0, std::length_error if n > kMaxFeatures.
  explicit State(Index n) {
    allocate(n);
    std::fill_n(data(), size_, 0.0);
  }

  State(const State& o) {
    allocate(o.size_);
    std::copy_n(o.data(), size_, data());
  }

  State(State&& o) noexcept { steal(o); }

  State& operator=(const State& o) {
    if (this != &o) {
      if (o.size_ != size_) {
        State tmp(o);
        swap(tmp);
      } else {
        std::copy_n(o.data(), size_, data());
      }
    }
    return *this;
  }

  State& operator=(State&& o) noexcept {
    if (this != &o) {
      release();
      steal(o);
    }
    return *this;
  }

  ~State() { release(); }

  /// @brief A state of `n` zeros.
  /// @throws as State(n).
  [[nodiscard]] static State Zero(Index n) { return State(n); }

  /// @brief A state of `n` features, all `v`.
  /// @throws as State(n).
  [[nodiscard]] static State Constant(Index n, double v) {
    State s(n);
    std::fill_n(s.data(), n, v);
    return s;
  }

  /// @brief The number of features.
  [[nodiscard]] Index size() const noexcept { return size_; }

  /// @brief true for a state of size 0.
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }

  /// @brief Sets the size to `n`: the first min(n, size()) features keep their values, new ones
  /// are 0. Never allocates for n <= kInlineFeatures.
  /// @throws std::invalid_argument if n < 0, std::length_error if n > kMaxFeatures.
  void resize(Index n) {
    if (n == size_) {
      return;
    }
    State tmp(n);
    std::copy_n(data(), std::min<Index>(n, size_), tmp.data());
    swap(tmp);
  }

  /// @brief Feature `i`, unchecked (0 <= i < size()).
  double& operator[](Index i) noexcept { return data()[i]; }

  /// @brief Feature `i`, unchecked (0 <= i < size()).
  const double& operator[](Index i) const noexcept { return data()[i]; }

  /// @brief Feature `i`, unchecked (0 <= i < size()).
  double& operator()(Index i) noexcept { return data()[i]; }

  /// @brief Feature `i`, unchecked (0 <= i < size()).
  const double& operator()(Index i) const noexcept { return data()[i]; }

  /// @brief Feature `i`.
  /// @throws std::out_of_range if i is outside [0, size()).
  double& at(Index i) {
    check_index(i);
    return data()[i];
  }

  /// @brief Feature `i`.
  /// @throws std::out_of_range if i is outside [0, size()).
  [[nodiscard]] const double& at(Index i) const {
    check_index(i);
    return data()[i];
  }

  /// @brief The features, contiguous: inside the object up to kInlineFeatures, else on the heap.
  [[nodiscard]] double* data() noexcept { return on_heap() ? heap_ : inline_; }

  /// @brief The features, contiguous.
  [[nodiscard]] const double* data() const noexcept { return on_heap() ? heap_ : inline_; }

  [[nodiscard]] iterator begin() noexcept { return data(); }

  [[nodiscard]] iterator end() noexcept { return data() + size_; }

  [[nodiscard]] const_iterator begin() const noexcept { return data(); }

  [[nodiscard]] const_iterator end() const noexcept { return data() + size_; }

  /// @brief Starts a comma initializer: `s << a, b, c;` writes exactly size() values.
  /// @throws std::length_error if the state has size 0.
  CommaInitializer operator<<(double v) { return {*this, v}; }

  void swap(State& o) noexcept {
    State tmp(std::move(o));
    o = std::move(*this);
    *this = std::move(tmp);
  }

  friend void swap(State& a, State& b) noexcept { a.swap(b); }

  State& operator+=(const State& o) {
    check_same_size(o, "+");
    for (Index i = 0; i < size_; ++i) {
      (*this)[i] += o[i];
    }
    return *this;
  }

  State& operator-=(const State& o) {
    check_same_size(o, "-");
    for (Index i = 0; i < size_; ++i) {
      (*this)[i] -= o[i];
    }
    return *this;
  }

  State& operator*=(double k) noexcept {
    for (double& x : *this) {
      x *= k;
    }
    return *this;
  }

  /// @brief Feature-wise sum. @throws std::invalid_argument if the sizes differ.
  friend State operator+(State a, const State& b) { return a += b; }

  /// @brief Feature-wise difference. @throws std::invalid_argument if the sizes differ.
  friend State operator-(State a, const State& b) { return a -= b; }

  /// @brief Every feature negated.
  friend State operator-(State a) { return a *= -1.0; }

  /// @brief Every feature times `k`.
  friend State operator*(State a, double k) { return a *= k; }

  /// @brief Every feature times `k`.
  friend State operator*(double k, State a) { return a *= k; }

  /// @brief Same size and every feature equal (so NaN != NaN, as for double).
  friend bool operator==(const State& a, const State& b) noexcept {
    return a.size_ == b.size_ && std::equal(a.begin(), a.end(), b.begin());
  }

  /// @brief Writes the features as "(x0, x1, ...)".
  friend std::ostream& operator<<(std::ostream& os, const State& s) {
    os << '(';
    for (Index i = 0; i < s.size_; ++i) {
      os << (i == 0 ? "" : ", ") << s[i];
    }
    return os << ')';
  }

 private:
  [[nodiscard]] bool on_heap() const noexcept { return size_ > kInlineFeatures; }

  // Sets size_ to n (from an empty state) and allocates a heap block if n needs one.
  void allocate(Index n) {
    if (n < 0) {
      throw std::invalid_argument("State: size " + std::to_string(n) +
                                  " is negative, expected 0 to " + std::to_string(kMaxFeatures));
    }
    if (n > kMaxFeatures) {
      throw std::length_error("State: size " + std::to_string(n) + " exceeds the limit of " +
                              std::to_string(kMaxFeatures) + " features (kMaxFeatures)");
    }
    if (n > kInlineFeatures) {
      heap_ = new double[static_cast<std::size_t>(n)];
    }
    size_ = static_cast<std::int32_t>(n);
  }

  // Frees the heap block, if any; leaves an empty state.
  void release() noexcept {
    if (on_heap()) {
      delete[] heap_;
    }
    size_ = 0;
  }

  // Takes o's features (o must be released or fresh); leaves o empty.
  void steal(State& o) noexcept {
    if (o.on_heap()) {
      heap_ = o.heap_;
    } else {
      std::copy_n(o.inline_, o.size_, inline_);
    }
    size_ = o.size_;
    o.size_ = 0;
  }

  void check_index(Index i) const {
    if (i < 0 || i >= size_) {
      throw std::out_of_range("State: index " + std::to_string(i) + " is outside [0, " +
                              std::to_string(size_) + ")");
    }
  }

  void check_same_size(const State& o, const char* op) const {
    if (o.size_ != size_) {
      throw std::invalid_argument(std::string("State: operator") + op + " on states of size " +
                                  std::to_string(size_) + " and " + std::to_string(o.size_));
    }
  }

  // heap_ starts as nullptr (one store) so that data()'s branch-free select never reads an
  // uninitialized word, which g++ -O2 would report as maybe-uninitialized.
  union {
    double inline_[kInlineFeatures];  // the features while size_ <= kInlineFeatures
    double* heap_ = nullptr;          // the features' block (size_ doubles) otherwise
  };

  std::int32_t size_ = 0;
};

static_assert(sizeof(State) == 128, "State: inline features plus the size fill two cache lines");

/// @brief An action: an integer in [0, num_actions).
using Action = int;

/// @brief One real transition <s, a, r, s', terminal>.
///
/// For a terminal transition `next` holds whatever the environment reports (the reference stores
/// the previous state there); feature learners never learn from terminal transitions.
struct Experience {
  State state;
  Action action = 0;
  double reward = 0.0;
  State next;
  bool terminal = false;
};

/// @brief One possible non-terminal successor and its probability.
struct Transition {
  State next;
  double probability = 0.0;
};

/// @brief What a model predicts for one (state, action).
///
/// `outcomes` is the distribution over next states *given that the step does not terminate*; its
/// probabilities sum to 1 (or it is empty when the model knows nothing). `termination` is the
/// probability that the step terminates, `reward` the expected reward, `confidence` in [0, 1] how
/// much the model's parts agree, and `known` false where the model has no data for the input.
struct Prediction {
  std::vector<Transition> outcomes;
  double reward = 0.0;
  double termination = 0.0;
  double confidence = 0.0;
  bool known = false;
};

/// @brief One sampled step of a model: a next state, a reward and whether the step terminated.
struct Outcome {
  State next;
  double reward = 0.0;
  bool terminal = false;
};

/// @brief Per-feature bounds of an environment's state space.
struct FeatureBounds {
  State min;
  State max;

  /// @brief The number of features.
  [[nodiscard]] int num_features() const { return static_cast<int>(min.size()); }
};

/// @brief The smallest and largest one-step reward of an environment.
struct RewardRange {
  double min = 0.0;
  double max = 0.0;

  /// @brief max - min.
  [[nodiscard]] double span() const { return max - min; }
};

/// @brief How much work a planner's `plan()` may do.
///
/// Either limit, or both, may be set; planning stops at the first one reached. `iterations` counts
/// the planner's own unit (UCT: rollouts, value iteration: sweeps, Dyna: backups). A planner that
/// can converge (value iteration) also stops when converged. An iteration budget with no time
/// limit makes a run reproducible bit for bit.
struct Budget {
  std::optional<std::chrono::nanoseconds> time;
  std::optional<std::int64_t> iterations;

  /// @brief A budget of `n` iterations and no time limit.
  static Budget iterations_only(std::int64_t n) { return Budget{std::nullopt, n}; }

  /// @brief The longest time budget Budget::seconds() accepts: about 31 years, so that it fits
  /// the nanoseconds of `time`.
  static constexpr double kMaxSeconds = 1e9;

  /// @brief A budget of `seconds` of wall time and no iteration limit.
  /// @throws std::invalid_argument unless 0 <= s <= kMaxSeconds.
  static Budget seconds(double s) {
    if (!(s >= 0.0 && s <= kMaxSeconds)) {
      std::ostringstream os;
      os << "Budget::seconds: seconds is " << s << ", expected a value in [0, 1000000000]";
      throw std::invalid_argument(os.str());
    }
    return Budget{
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(s)),
        std::nullopt};
  }
};

/// @brief What one call of `plan()` did.
struct PlanReport {
  std::int64_t iterations = 0;
  bool converged = false;
};

/// @brief Named counters a component reports (planner work, model size, latencies...).
///
/// Ordered by name so that JSON output is stable.
using Stats = std::map<std::string, double, std::less<>>;

/// @brief An axis-aligned box of states, both ends inclusive.
struct Region {
  State lo;
  State hi;
};

/// @brief Where the inputs are whose predictions the last `update()` of a model may have changed.
///
/// `all` means "anywhere" (the safe answer); otherwise only predictions for states inside one of
/// the `regions` (for any action) can differ from before the update.
struct ChangeSet {
  bool all = true;
  std::vector<Region> regions;
};

}  // namespace rtmba
