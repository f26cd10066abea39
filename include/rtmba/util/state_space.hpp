// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief StateSpace: the discretizer that maps a real-valued state to a dense integer id.

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <rtmba/types.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief One discretized feature: `bins` equal bins covering [lo, hi].
struct Axis {
  double lo = 0.0;
  double hi = 1.0;
  int bins = 1;

  /// @brief The width of one bin.
  [[nodiscard]] double width() const { return (hi - lo) / bins; }
};

/// @brief Discretizes states into a grid of bins, feature by feature, and numbers the cells
/// densely (row-major, the last feature fastest), so tabular learners and planners can keep
/// flat arrays indexed by the id.
///
/// A value below `lo` falls into the first bin and one above `hi` into the last (values are
/// clamped), so every finite state has an id. `center(id)` gives a cell's midpoint, the state
/// planners query the model at.
///
/// @par Thread safety
/// Thread-compatible (immutable after construction).
///
/// @code
/// auto space = StateSpace::uniform(env.bounds(), 100);   // the paper's 100x100 Mountain Car grid
/// std::int64_t id = space.index(s);
/// State c = space.center(id);
/// @endcode
class StateSpace {
 public:
  /// @brief The same number of bins for every feature, over the environment's bounds.
  /// @throws std::invalid_argument if bins < 1 or a bound is not finite or empty.
  static StateSpace uniform(const FeatureBounds& bounds, int bins) {
    std::vector<Axis> axes;
    axes.reserve(static_cast<std::size_t>(bounds.num_features()));
    for (int i = 0; i < bounds.num_features(); ++i) {
      axes.push_back(Axis{bounds.min[i], bounds.max[i], bins});
    }
    return StateSpace(std::move(axes));
  }

  /// @brief Bins per feature over the environment's bounds: `bins` holds one count for every
  /// feature, or a single count for all of them.
  /// @throws std::invalid_argument if bins is empty or has another size than 1 or the number of
  /// features, a count is below 1, or a bound is not finite or empty.
  static StateSpace per_feature(const FeatureBounds& bounds, const std::vector<int>& bins) {
    const int n = bounds.num_features();
    if (bins.size() != 1 && bins.size() != static_cast<std::size_t>(n)) {
      throw std::invalid_argument("StateSpace: " + std::to_string(bins.size()) +
                                  " bin counts given for " + std::to_string(n) +
                                  " features, expected 1 or " + std::to_string(n));
    }
    std::vector<Axis> axes;
    axes.reserve(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      axes.push_back(Axis{bounds.min[i], bounds.max[i],
                          bins.size() == 1 ? bins[0] : bins[static_cast<std::size_t>(i)]});
    }
    return StateSpace(std::move(axes));
  }

  /// @brief One axis per feature.
  /// @throws std::invalid_argument on an empty or non-finite axis, fewer than 1 bin, more than
  /// kMaxFeatures axes, or more than kMaxCells (2^63 - 1) cells in all, so that every id fits in
  /// 64 bits (20 bins on each of 14 features make 1.6 * 10^18 cells).
  explicit StateSpace(std::vector<Axis> axes) : axes_(std::move(axes)) {
    if (axes_.empty() || axes_.size() > static_cast<std::size_t>(kMaxFeatures)) {
      throw std::invalid_argument("StateSpace: " + std::to_string(axes_.size()) +
                                  " axes given, expected 1 to " + std::to_string(kMaxFeatures));
    }
    size_ = 1;
    strides_.assign(axes_.size(), 1);
    for (std::size_t i = axes_.size(); i-- > 0;) {
      const Axis& ax = axes_[i];
      if (ax.bins < 1) {
        throw std::invalid_argument("StateSpace: axis " + std::to_string(i) + " has " +
                                    std::to_string(ax.bins) + " bins, expected at least 1");
      }
      if (!std::isfinite(ax.lo) || !std::isfinite(ax.hi) || !(ax.hi > ax.lo)) {
        throw std::invalid_argument("StateSpace: axis " + std::to_string(i) + " [" +
                                    std::to_string(ax.lo) + ", " + std::to_string(ax.hi) +
                                    "] is empty or not finite");
      }
      strides_[i] = size_;
      // size_ <= kMaxCells here, so checking before multiplying keeps the product in range:
      // size_ * bins > kMaxCells iff size_ > kMaxCells / bins (integer division).
      if (size_ > kMaxCells / ax.bins) {
        throw std::invalid_argument("StateSpace: more than 2^63 - 1 cells (limit " +
                                    std::to_string(kMaxCells) + "): axis " + std::to_string(i) +
                                    " with " + std::to_string(ax.bins) + " bins times the " +
                                    std::to_string(size_) + " cells of the later axes");
      }
      size_ *= ax.bins;
    }
  }

  /// @brief The number of features.
  [[nodiscard]] int num_features() const { return static_cast<int>(axes_.size()); }

  /// @brief The number of cells (the product of the bins).
  [[nodiscard]] std::int64_t size() const { return size_; }

  /// @brief The axis of feature `i`.
  [[nodiscard]] const Axis& axis(int i) const { return axes_.at(static_cast<std::size_t>(i)); }

  /// @brief The bin of value `x` on feature `i`, clamped to [0, bins).
  [[nodiscard]] int bin(int i, double x) const {
    const Axis& ax = axes_[static_cast<std::size_t>(i)];
    const double b = std::floor((x - ax.lo) / ax.width());
    if (!(b >= 0.0)) {  // also catches NaN, which callers reject before this
      return 0;
    }
    return b >= ax.bins ? ax.bins - 1 : static_cast<int>(b);
  }

  /// @brief The dense id of the cell holding `s`.
  /// @throws std::invalid_argument if `s` has the wrong size or a non-finite feature.
  [[nodiscard]] std::int64_t index(const State& s) const {
    detail::check_state(s, num_features(), "StateSpace::index");
    return index_unchecked(s);
  }

  /// @brief index() without the checks, for hot loops over states known to be valid.
  [[nodiscard]] std::int64_t index_unchecked(const State& s) const {
    std::int64_t id = 0;
    for (std::size_t i = 0; i < axes_.size(); ++i) {
      id += strides_[i] * bin(static_cast<int>(i), s[static_cast<State::Index>(i)]);
    }
    return id;
  }

  /// @brief The midpoint of cell `id`.
  /// @throws std::out_of_range if id is outside [0, size()).
  [[nodiscard]] State center(std::int64_t id) const {
    if (id < 0 || id >= size_) {
      throw std::out_of_range("StateSpace::center: id " + std::to_string(id) + " is outside [0, " +
                              std::to_string(size_) + ")");
    }
    State s(num_features());
    for (std::size_t i = 0; i < axes_.size(); ++i) {
      const auto b = (id / strides_[i]) % axes_[i].bins;
      s[static_cast<State::Index>(i)] =
          axes_[i].lo + (static_cast<double>(b) + 0.5) * axes_[i].width();
    }
    return s;
  }

  /// @brief true if every feature of `s` lies within [lo - margin, hi + margin] of its axis.
  [[nodiscard]] bool contains(const State& s, double margin = 0.0) const {
    if (s.size() != num_features()) {
      return false;
    }
    for (std::size_t i = 0; i < axes_.size(); ++i) {
      const double x = s[static_cast<State::Index>(i)];
      if (!(x >= axes_[i].lo - margin && x <= axes_[i].hi + margin)) {
        return false;
      }
    }
    return true;
  }

 private:
  static constexpr std::int64_t kMaxCells = std::numeric_limits<std::int64_t>::max();

  std::vector<Axis> axes_;
  std::vector<std::int64_t> strides_;
  std::int64_t size_ = 0;
};

}  // namespace rtmba
