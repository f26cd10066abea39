// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief SettingsCoder: a part's checkpoint settings, written by save() and checked by load()
/// from one list of fields (docs/checkpoints.md).

#include <cstdint>
#include <string>
#include <string_view>

#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/state_space.hpp>

namespace rtmba {

/// @brief Codes the settings a part writes at the head of its checkpoint payload, so that one
/// function lists them for both directions: built on a writer, each field writes the part's own
/// value; built on a reader, each field reads the saved value and refuses it unless it equals
/// the part's own (BinaryReader::same_i64, same_u64, same_f64), the message naming the part and
/// the field ("UCT gamma is 0.9 in the checkpoint but 0.95 in the agent it is loaded into").
///
/// @par Thread safety
/// Thread-compatible: one coder per save() or load() call.
///
/// @code
/// void settings(SettingsCoder& s) const {
///   s.grid(space_, num_actions_);
///   s.f64("gamma", cfg_.gamma);
/// }
/// void save(BinaryWriter& w) const { SettingsCoder s("MyPlanner", w); settings(s); ... }
/// void load(BinaryReader& r) { SettingsCoder s("MyPlanner", r); settings(s); ... }
/// @endcode
class SettingsCoder {
 public:
  /// @brief A coder that writes each field to `w`; `part` names the part in messages.
  SettingsCoder(std::string_view part, BinaryWriter& w) : part_(part), w_(&w) {}

  /// @brief A coder that reads each field from `r` and checks it.
  SettingsCoder(std::string_view part, BinaryReader& r) : part_(part), r_(&r) {}

  /// @brief A signed integer setting (also an enum's or a bool's value as 0/1).
  void i64(std::string_view what, std::int64_t own) {
    if (w_ != nullptr) {
      w_->i64(own);
    } else {
      r_->same_i64(name(what), own);
    }
  }

  /// @brief An unsigned integer setting (a size or a cap).
  void u64(std::string_view what, std::uint64_t own) {
    if (w_ != nullptr) {
      w_->u64(own);
    } else {
      r_->same_u64(name(what), own);
    }
  }

  /// @brief A double setting, compared bit for bit.
  void f64(std::string_view what, double own) {
    if (w_ != nullptr) {
      w_->f64(own);
    } else {
      r_->same_f64(name(what), own);
    }
  }

  /// @brief A grid part's sizes and grid: num_features, num_actions, then each axis's lo, hi and
  /// bins.
  void grid(const StateSpace& space, int num_actions) {
    i64("num_features", space.num_features());
    i64("num_actions", num_actions);
    for (int i = 0; i < space.num_features(); ++i) {
      f64("grid lo", space.axis(i).lo);
      f64("grid hi", space.axis(i).hi);
      i64("grid bins", space.axis(i).bins);
    }
  }

  /// @brief The reader when loading (for a field that depends on the file's format version),
  /// null when saving.
  [[nodiscard]] const BinaryReader* reader() const { return r_; }

  /// @brief "part what", as the messages name a field.
  [[nodiscard]] std::string name(std::string_view what) const {
    std::string out(part_);
    out += ' ';
    out += what;
    return out;
  }

 private:
  std::string_view part_;
  BinaryWriter* w_ = nullptr;
  BinaryReader* r_ = nullptr;
};

}  // namespace rtmba
