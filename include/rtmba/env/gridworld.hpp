// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief GridMap: the rectangular grid with interior walls that the reference's grid domains
/// (taxi, two rooms, four rooms, energy rooms) move on, its slipping moves, and the checks the
/// grid domains share (docs/reference.md#grid-worlds).

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/reference_random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief The four moves of a grid domain, numbered as the reference numbers them (they are
/// also the actions 0-3 of every grid domain).
enum class GridMove : int {
  kNorth = 0,  ///< row + 1
  kSouth = 1,  ///< row - 1
  kEast = 2,   ///< column + 1
  kWest = 3,   ///< column - 1
};

/// @brief A grid of `height` rows by `width` columns with interior walls between neighbouring
/// cells, as the reference's Gridworld (docs/reference.md#grid-worlds).
///
/// A cell is (row, column): the row is the north-south coordinate (row 0 is the south edge,
/// north is row + 1), the column the east-west one (column 0 is the west edge). The outer edge
/// is a wall. A wall `between_rows(c, r)` separates (r, c) from (r + 1, c); a wall
/// `between_columns(r, c)` separates (r, c) from (r, c + 1).
///
/// @par Thread safety
/// Thread-compatible (immutable once the walls are built).
///
/// @code
/// GridMap map(5, 5);
/// map.add_wall_between_columns(0, 0);   // (0, 0) | (0, 1)
/// bool blocked = map.wall(0, 0, GridMove::kEast);   // true
/// @endcode
class GridMap {
 public:
  /// @brief An open grid of `height` x `width` cells.
  /// @throws std::invalid_argument if a side is below 1 or above 1000.
  GridMap(int height, int width) : height_(height), width_(width) {
    detail::check_limit<std::int64_t>(height, Limit<std::int64_t>{1, kMaxSide}, "height",
                                      "GridMap");
    detail::check_limit<std::int64_t>(width, Limit<std::int64_t>{1, kMaxSide}, "width", "GridMap");
    rows_walls_.assign(flat(width_, height_ - 1, 0), false);
    column_walls_.assign(flat(height_, width_ - 1, 0), false);
  }

  /// @brief The largest side accepted.
  static constexpr std::int64_t kMaxSide = 1000;

  [[nodiscard]] int height() const { return height_; }  ///< rows

  [[nodiscard]] int width() const { return width_; }  ///< columns

  /// @brief Adds the wall between (row, column) and (row + 1, column) (the reference's
  /// north-south wall `[column][row]`).
  /// @throws std::out_of_range if column is outside [0, width) or row outside [0, height - 1).
  void add_wall_between_rows(int column, int row) {
    check_index(column, width_, "column");
    check_index(row, height_ - 1, "row");
    rows_walls_[flat(column, height_ - 1, row)] = true;
  }

  /// @brief Adds the wall between (row, column) and (row, column + 1) (the reference's
  /// east-west wall `[row][column]`).
  /// @throws std::out_of_range if row is outside [0, height) or column outside [0, width - 1).
  void add_wall_between_columns(int row, int column) {
    check_index(row, height_, "row");
    check_index(column, width_ - 1, "column");
    column_walls_[flat(row, width_ - 1, column)] = true;
  }

  /// @brief true if a wall (or the outer edge) blocks `move` from (row, column), the reference's
  /// `Gridworld::wall`.
  /// @throws std::out_of_range if the cell is outside the grid.
  [[nodiscard]] bool wall(int row, int column, GridMove move) const {
    check_index(row, height_, "row");
    check_index(column, width_, "column");
    switch (move) {
      case GridMove::kNorth:
        return row + 1 >= height_ || rows_walls_[flat(column, height_ - 1, row)];
      case GridMove::kSouth:
        return row == 0 || rows_walls_[flat(column, height_ - 1, row - 1)];
      case GridMove::kEast:
        return column + 1 >= width_ || column_walls_[flat(row, width_ - 1, column)];
      case GridMove::kWest:
        return column == 0 || column_walls_[flat(row, width_ - 1, column - 1)];
    }
    throw std::out_of_range("GridMap::wall: move " + std::to_string(static_cast<int>(move)) +
                            " is outside [0, 4)");
  }

  /// @brief Moves (row, column) one cell by `move` unless a wall blocks it; returns whether it
  /// moved.
  bool step(int& row, int& column, GridMove move) const {
    if (wall(row, column, move)) {
      return false;
    }
    switch (move) {
      case GridMove::kNorth:
        ++row;
        break;
      case GridMove::kSouth:
        --row;
        break;
      case GridMove::kEast:
        ++column;
        break;
      case GridMove::kWest:
        --column;
        break;
    }
    return true;
  }

 private:
  // The flat index major * stride + minor of a wall array, computed in std::size_t (every
  // argument is a checked, non-negative coordinate or side).
  static std::size_t flat(int major, int stride, int minor) {
    return static_cast<std::size_t>(major) * static_cast<std::size_t>(stride) +
           static_cast<std::size_t>(minor);
  }

  static void check_index(int i, int n, const char* what) {
    if (i < 0 || i >= n) {
      throw std::out_of_range(std::string("GridMap: ") + what + " " + std::to_string(i) +
                              " is outside [0, " + std::to_string(n) + ")");
    }
  }

  int height_;
  int width_;
  std::vector<bool> rows_walls_;    // [column * (height - 1) + row]: (row, c) | (row + 1, c)
  std::vector<bool> column_walls_;  // [row * (width - 1) + column]: (r, column) | (r, column + 1)
};

/// @brief The reference's slip of a stochastic grid domain: the intended move with probability
/// 0.8, else one of the two perpendicular moves with 0.1 each (north/south slip east or west,
/// east/west slip north or south). Draws `bernoulli(0.8)` and, on a slip, `bernoulli(0.5)`, in
/// the reference's order.
inline GridMove slip(GridMove intended, EnvRandom& rng) {
  if (rng.bernoulli(0.8)) {
    return intended;
  }
  const bool first = rng.bernoulli(0.5);
  if (intended == GridMove::kNorth || intended == GridMove::kSouth) {
    return first ? GridMove::kEast : GridMove::kWest;
  }
  return first ? GridMove::kNorth : GridMove::kSouth;
}

namespace detail {

/// @brief The integer value of state feature `i`, refused unless it is a whole number in
/// [lo, hi]. @throws std::invalid_argument naming the feature, its value and the range.
inline int grid_feature(
    const State& s, int i, int lo, int hi, std::string_view what, std::string_view where) {
  const double x = s[i];
  check_range(x, lo, hi, what, where);
  if (x != static_cast<double>(static_cast<int>(x))) {
    throw std::invalid_argument(std::string(where) + ": " + std::string(what) + " is " +
                                std::to_string(x) + ", expected a whole number");
  }
  return static_cast<int>(x);
}

/// @brief One bin per integer value of each feature: axis i is [lo_i - 0.5, hi_i + 0.5] with
/// hi_i - lo_i + 1 bins, so a tabular learner or planner sees exactly the domain's states.
inline StateSpace integer_state_space(const FeatureBounds& b) {
  std::vector<Axis> axes;
  axes.reserve(static_cast<std::size_t>(b.num_features()));
  for (int i = 0; i < b.num_features(); ++i) {
    axes.push_back(Axis{b.min[i] - 0.5, b.max[i] + 0.5, static_cast<int>(b.max[i] - b.min[i]) + 1});
  }
  return StateSpace(std::move(axes));
}

/// @brief Reads a setting of a grid domain's checkpoint; refuses it unless it equals `own`,
/// naming both values ("Taxi seed is 3 in the checkpoint but 4 in the environment it is loaded
/// into").
inline void same_env_setting(BinaryReader& r,
                             std::string_view what,
                             std::int64_t in_file,
                             std::int64_t own) {
  if (in_file != own) {
    r.fail(std::string(what) + " is " + std::to_string(in_file) + " in the checkpoint but " +
           std::to_string(own) + " in the environment it is loaded into");
  }
}

/// @brief As same_env_setting, for an unsigned setting (the seed).
inline void same_env_seed(BinaryReader& r,
                          std::string_view what,
                          std::uint64_t in_file,
                          std::uint64_t own) {
  if (in_file != own) {
    r.fail(std::string(what) + " is " + std::to_string(in_file) + " in the checkpoint but " +
           std::to_string(own) + " in the environment it is loaded into");
  }
}

}  // namespace detail

}  // namespace rtmba
