// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The part of a factored forest model's predict() and sample() that does not depend on
/// its trees (RandomForest and M5Forest): checking the query, turning each forest's
/// distribution into the next state's per-feature distributions, the expected reward and the
/// termination probability, bounding the joint distribution and enumerating it
/// (docs/reference.md#random-forest).

#include <algorithm>
#include <cstddef>
#include <span>
#include <string_view>
#include <vector>

#include <rtmba/model/detail/bounded.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba::detail {

/// @brief One value of a forest's prediction and its weight.
struct WeightedValue {
  double value = 0.0;   ///< a predicted value (a feature's change or next value, a reward, ...)
  double weight = 0.0;  ///< its probability
};

/// @brief Checks a query of predict() or sample(): the state's size and values, the action.
/// @throws std::invalid_argument / std::out_of_range naming `where`.
inline void check_query(
    const State& s, Action a, int num_features, int num_actions, std::string_view where) {
  check_state(s, num_features, where);
  check_action(a, num_actions, where);
}

/// @brief Merges, while the product of the features' distribution sizes exceeds `max_outcomes`,
/// the two closest values (weights added, value their weighted mean) of the feature with the
/// most values (the first such). Each distribution is sorted by value.
inline void bound_outcomes(std::vector<std::vector<WeightedValue>>& features, int max_outcomes) {
  const auto limit = static_cast<double>(max_outcomes);
  auto product = [&] {
    double prod = 1.0;
    for (const auto& f : features) {
      prod *= static_cast<double>(f.size());
    }
    return prod;
  };
  while (product() > limit) {
    std::size_t widest = 0;
    for (std::size_t j = 1; j < features.size(); ++j) {
      if (features[j].size() > features[widest].size()) {
        widest = j;
      }
    }
    auto& f = features[widest];  // sorted by value, at least 2 entries here
    std::size_t best = 0;
    for (std::size_t i = 1; i + 1 < f.size(); ++i) {
      if (f[i + 1].value - f[i].value < f[best + 1].value - f[best].value) {
        best = i;
      }
    }
    const double w = f[best].weight + f[best + 1].weight;
    f[best].value = (f[best].weight * f[best].value + f[best + 1].weight * f[best + 1].value) / w;
    f[best].weight = w;
    f.erase(f.begin() + static_cast<std::ptrdiff_t>(best + 1));
  }
}

/// @brief Appends to `out` the joint distribution of independent features: every combination of
/// one value per feature with the product of their weights (combinations of weight 0 left out),
/// the last feature varying fastest.
inline void joint_outcomes(const std::vector<std::vector<WeightedValue>>& features,
                           std::vector<Transition>& out) {
  std::size_t total = 1;
  for (const auto& f : features) {
    total *= f.size();
  }
  out.reserve(total);
  std::vector<std::size_t> idx(features.size(), 0);
  State next(static_cast<State::Index>(features.size()));
  for (std::size_t n = 0; n < total; ++n) {
    double p = 1.0;
    for (std::size_t j = 0; j < features.size(); ++j) {
      const WeightedValue& w = features[j][idx[j]];
      next[static_cast<State::Index>(j)] = w.value;
      p *= w.weight;
    }
    if (p > 0.0) {
      out.push_back(Transition{next, p});
    }
    for (std::size_t j = features.size(); j-- > 0;) {  // odometer, last feature fastest
      if (++idx[j] < features[j].size()) {
        break;
      }
      idx[j] = 0;
    }
  }
}

/// @brief Assembles a factored model's Prediction for state `s` from its forests'
/// distributions, given in order: the `num_features` feature forests, the reward's, the
/// termination's.
///
/// A feature forest's values are the feature's changes (`relative`: the next value is
/// saturate(s_f + change)) or its next values; one without data predicts no change. The reward is
/// the distribution's mean; termination the mean of its values clipped to [0, 1], clipped again.
/// `known` holds when the model has data and every forest had; the confidence is then the mean
/// of the forests' confidences, else 0.
class PredictionBuilder {
 public:
  /// @brief A builder for state `s` of a model with `num_features` features.
  PredictionBuilder(const State& s, int num_features, bool relative, bool has_data)
      : s_(s),
        num_features_(num_features),
        relative_(relative),
        known_(has_data),
        features_(static_cast<std::size_t>(num_features)) {}

  /// @brief Forest l's distribution (sorted by value), whether it had data, its confidence.
  void add(int l, std::span<const WeightedValue> dist, bool has_data, double confidence) {
    known_ = known_ && has_data;
    conf_sum_ += confidence;
    if (l < num_features_) {
      auto& fd = features_[static_cast<std::size_t>(l)];
      if (!has_data) {
        fd.push_back(WeightedValue{s_[l], 1.0});
      } else {
        for (const WeightedValue& w : dist) {
          fd.push_back(WeightedValue{relative_ ? saturate(s_[l] + w.value) : w.value, w.weight});
        }
      }
    } else if (l == num_features_) {
      for (const WeightedValue& w : dist) {
        p_.reward += w.weight * w.value;
      }
    } else {
      for (const WeightedValue& w : dist) {
        p_.termination += w.weight * std::clamp(w.value, 0.0, 1.0);
      }
    }
  }

  /// @brief The prediction, its joint distribution bounded to `max_outcomes` outcomes
  /// (bound_outcomes).
  [[nodiscard]] Prediction finish(int max_outcomes) {
    p_.termination = std::clamp(p_.termination, 0.0, 1.0);
    p_.known = known_;
    p_.confidence = known_ ? conf_sum_ / (num_features_ + 2) : 0.0;
    bound_outcomes(features_, max_outcomes);
    joint_outcomes(features_, p_.outcomes);
    return std::move(p_);
  }

 private:
  const State& s_;
  int num_features_;
  bool relative_;
  bool known_;
  double conf_sum_ = 0.0;
  std::vector<std::vector<WeightedValue>> features_;
  Prediction p_;
};

}  // namespace rtmba::detail
