// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief M5Forest: TEXPLORE's factored model with M5 model trees in place of the regression
/// trees (the reference's `--model m5tree`, docs/reference.md#m5-model-trees).

#include <algorithm>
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
#include <rtmba/defaults.hpp>
#include <rtmba/model/detail/bounded.hpp>
#include <rtmba/model/detail/forest_prediction.hpp>
#include <rtmba/model/m5_tree.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/checkpoint_settings.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Settings of an M5Forest. Defaults are the reference's for `--model m5tree`.
struct M5ForestConfig {
  /// @brief Trees per forest (one forest per state feature, one for reward, one for
  /// termination).
  int num_trees = kDefaultNumTrees;
  /// @brief Each experience goes to each tree with this probability (at least one tree gets
  /// it; with one tree, every experience goes to it).
  double instance_probability = kDefaultInstanceProbability;
  /// @brief Fraction of candidate split points dropped at random at each node (with one tree:
  /// none, as the reference's single M5 tree).
  double split_drop_fraction = kDefaultSplitDropFraction;
  /// @brief true: feature forests predict the change of the feature; false: the next value.
  bool relative = true;
  /// @brief A split must reduce a node's target standard deviation by this fraction of the
  /// target's range (the feature's, the reward's, 1 for termination).
  double min_sdr_fraction = kDefaultM5MinSdrFraction;
  /// @brief Quinlan's smoothing constant (0: none, as the reference; Quinlan used 15).
  double smoothing = 0.0;
  /// @brief Tree predictions within this fraction of the target's range are one value, and a
  /// tree is rebuilt when a new instance is predicted further off than that.
  double merge_tolerance = kDefaultMergeTolerance;
  /// @brief predict() enumerates at most this many joint outcomes (RandomForestConfig's rule).
  int max_outcomes = kDefaultMaxOutcomes;
  /// @brief Depth limit of every tree.
  int max_depth = kDefaultMaxDepth;
  /// @brief Seed of every tree's generator.
  std::uint64_t seed = 1;
};

/// @brief A factored model of M5 model trees (Quinlan 1992; the reference's M5ALLMULTI): one
/// forest of `num_trees` M5Trees per state feature predicting its change (or next value), one
/// for the reward and one for termination, each experience given to each tree with probability
/// `instance_probability` as in RandomForest.
///
/// A tree predicts one value, its linear model's at (s, a); a forest predicts the distribution
/// of its non-empty trees' values (equal weights, values within the merge tolerance merged).
/// `predict()` combines the features' distributions into a joint one as RandomForest does
/// (independent features, at most `max_outcomes` outcomes), the expected reward and the
/// termination probability (the mean tree value clipped to [0, 1]); the confidence is the
/// fraction of ordered tree pairs that agree within the tolerance, averaged over the forests
/// (RandomForest's KL rule for trees that each predict one value). `sample()` takes one
/// non-empty tree per forest uniformly and its value (termination: above 0.5).
///
/// An empty forest predicts no change, reward 0 and no termination; `known` is false until every
/// forest has data. The trees see a query clamped into the bounds widened by their width, as the
/// experiences are learned (docs/models.md#bounded-models), so every prediction of a finite query
/// is finite. Copies share every node and the experience table.
///
/// @par Thread safety
/// Thread-compatible: const members may run concurrently; update() needs exclusive access.
class M5Forest {
 public:
  /// @brief An empty model of a task with `num_features` state features within `bounds`,
  /// `num_actions` actions and rewards in `rewards`.
  /// @throws std::invalid_argument on inconsistent bounds or an invalid config.
  M5Forest(int num_features,
           int num_actions,
           FeatureBounds bounds,
           RewardRange rewards,
           M5ForestConfig cfg = {})
      : num_features_(num_features),
        num_actions_(num_actions),
        bounds_(std::move(bounds)),
        rewards_(rewards),
        cfg_(cfg),
        store_(num_features, num_features + 2) {
    validate_arguments();
    const int learners = num_features_ + 2;
    tree_cfg_.resize(static_cast<std::size_t>(learners));
    for (int l = 0; l < learners; ++l) {
      M5TreeConfig& tc = tree_cfg_[static_cast<std::size_t>(l)];
      const double range = range_of(l);
      tc.split_drop_fraction = cfg_.num_trees == 1 ? 0.0 : cfg_.split_drop_fraction;
      tc.min_sdr = cfg_.min_sdr_fraction * range;
      tc.tolerance = cfg_.merge_tolerance * range;
      tc.smoothing = cfg_.smoothing;
      tc.max_depth = cfg_.max_depth;
      const auto base =
          static_cast<std::uint64_t>(l) * static_cast<std::uint64_t>(cfg_.num_trees + 1);
      Learner learner{std::vector<M5Tree>{}, make_rng(cfg_.seed, base)};
      for (int t = 0; t < cfg_.num_trees; ++t) {
        learner.trees.emplace_back(
            derive_seed(cfg_.seed, base + 1 + static_cast<std::uint64_t>(t)));
      }
      learners_.push_back(std::move(learner));
    }
  }

  /// @brief Learns a batch of experiences (clamped into the bounds as RandomForest does).
  /// Every experience is checked first; on bad input nothing is learned.
  /// @return true iff a tree's predictions may have changed (then version() grew by one).
  /// @throws std::invalid_argument on a non-finite value or wrong state size,
  /// std::out_of_range on an action outside [0, num_actions).
  bool update(std::span<const Experience> batch) {
    for (const Experience& e : batch) {
      detail::check_experience(e, num_features_, num_actions_, "M5Forest::update");
    }
    if (batch.empty()) {
      return false;
    }
    if (store_.end_id() + batch.size() > kMaxExperiences) {
      throw std::length_error("M5Forest::update: more than " + std::to_string(kMaxExperiences) +
                              " experiences learned in the model's lifetime");
    }
    M5Forest next = *this;
    const bool changed = next.learn(batch);
    *this = std::move(next);
    return changed;
  }

  /// @brief The model's prediction for (s, a). Pure; allocates the result.
  /// @throws std::invalid_argument / std::out_of_range on a bad state or action.
  [[nodiscard]] Prediction predict(const State& s, Action a) const {
    detail::check_query(s, a, num_features_, num_actions_, "M5Forest::predict");
    detail::PredictionBuilder builder(s, num_features_, cfg_.relative, store_.size() > 0);
    std::vector<double> values;
    const State q = query(s);
    for (int l = 0; l < num_features_ + 2; ++l) {
      tree_values(l, q, a, values);
      const std::vector<Weighted> dist = merged(l, values);
      builder.add(l, dist, !values.empty(), agreement(l, values));
    }
    return builder.finish(cfg_.max_outcomes);
  }

  /// @brief One outcome for (s, a): per forest one non-empty tree uniformly and its value;
  /// the features in order, then the reward, then termination. Does not allocate (for states of
  /// up to State's inline size).
  /// @throws std::invalid_argument / std::out_of_range on a bad state or action.
  [[nodiscard]] Outcome sample(const State& s, Action a, Rng& rng) const {
    detail::check_query(s, a, num_features_, num_actions_, "M5Forest::sample");
    Outcome o;
    o.next = s;
    const State q = query(s);
    for (int l = 0; l < num_features_; ++l) {
      if (const M5Tree* t = pick_tree(l, rng); t != nullptr) {
        const double v = t->predict(q, a, cfg_.smoothing);
        o.next[l] = cfg_.relative ? detail::saturate(s[l] + v) : v;
      }
    }
    if (const M5Tree* t = pick_tree(num_features_, rng); t != nullptr) {
      o.reward = t->predict(q, a, cfg_.smoothing);
    }
    if (const M5Tree* t = pick_tree(num_features_ + 1, rng); t != nullptr) {
      o.terminal = t->predict(q, a, cfg_.smoothing) > 0.5;
    }
    return o;
  }

  /// @brief model_experiences, model_clamped_states, model_clamped_rewards, model_trees,
  /// model_nodes, model_leaves, model_linear_leaves (leaves with a non-constant model),
  /// model_bytes (estimated), model_builds (tree builds so far), model_version.
  [[nodiscard]] Stats stats() const {
    double nodes = 0.0;
    double leaves = 0.0;
    double linear = 0.0;
    double builds = 0.0;
    auto bytes = static_cast<double>(store_.bytes() + sizeof(M5Forest));
    for (const Learner& l : learners_) {
      for (const M5Tree& t : l.trees) {
        nodes += static_cast<double>(t.num_nodes());
        leaves += static_cast<double>(t.num_leaves());
        linear += static_cast<double>(t.num_linear_leaves());
        builds += static_cast<double>(t.builds());
        bytes += static_cast<double>(t.bytes(num_features_ + num_actions_) + sizeof(M5Tree));
      }
    }
    return Stats{{"model_experiences", static_cast<double>(store_.size())},
                 {"model_clamped_states", static_cast<double>(clamped_states_)},
                 {"model_clamped_rewards", static_cast<double>(clamped_rewards_)},
                 {"model_trees", static_cast<double>(learners_.size()) * cfg_.num_trees},
                 {"model_nodes", nodes},
                 {"model_leaves", leaves},
                 {"model_linear_leaves", linear},
                 {"model_bytes", bytes},
                 {"model_builds", builds},
                 {"model_version", static_cast<double>(version_)}};
  }

  /// @brief The number of updates that changed predictions.
  [[nodiscard]] std::uint64_t version() const { return version_; }

  /// @brief The number of experiences held.
  [[nodiscard]] std::size_t size() const { return store_.size(); }

  /// @brief The configuration.
  [[nodiscard]] const M5ForestConfig& config() const { return cfg_; }

  /// @brief Tree `t` of forest `learner` (features, then reward, then termination).
  [[nodiscard]] const M5Tree& tree(int learner, int t) const {
    return learners_.at(static_cast<std::size_t>(learner)).trees.at(static_cast<std::size_t>(t));
  }

  /// @brief The name of this model type in checkpoints.
  static constexpr std::string_view kCheckpointType = "M5Forest";

  /// @brief Writes the settings (checked on load), the experience table, every forest's
  /// generator and trees, the version and the clamp counters (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    SettingsCoder settings_out("M5Forest", w);
    settings(settings_out);
    store_.save(w);
    for (const Learner& l : learners_) {
      write_rng(w, l.rng);
      for (const M5Tree& t : l.trees) {
        t.save(w);
      }
    }
    w.u64(version_);
    w.u64(clamped_states_);
    w.u64(clamped_rewards_);
  }

  /// @brief Replaces the learned state with what save() wrote (the trees rebuilt from their
  /// instances and generators). The file's settings must equal this model's.
  /// @throws CheckpointError on a mismatch or corruption; then this model is unchanged.
  void load(BinaryReader& r) {
    SettingsCoder settings_in("M5Forest", r);
    settings(settings_in);
    M5Forest fresh(*this);
    fresh.store_ = store_.loaded(r, kMaxExperiences);
    const SampleStore& st = fresh.store_;
    const int nf = num_features_;
    for (std::uint32_t id = st.first_id(); id < st.end_id(); ++id) {
      for (int f = 0; f < nf; ++f) {
        if (!std::isfinite(st.feature(id, f))) {
          r.fail("sample row " + std::to_string(id) + " has a non-finite feature");
        }
      }
      const double a = st.feature(id, nf);
      if (!(a >= 0.0 && a < num_actions_ && a == std::floor(a))) {
        r.fail("sample row " + std::to_string(id) + " has action " + std::to_string(a) +
               ", expected an integer in [0, " + std::to_string(num_actions_) + ")");
      }
      for (int k = 0; k < nf + 2; ++k) {
        if (!std::isfinite(st.target(id, k))) {
          r.fail("sample row " + std::to_string(id) + " has a non-finite target");
        }
      }
    }
    for (int l = 0; l < nf + 2; ++l) {
      Learner& learner = fresh.learners_[static_cast<std::size_t>(l)];
      learner.rng = read_rng(r, "M5 forest generator");
      const M5Tree::Context ctx = fresh.context(l);
      for (M5Tree& t : learner.trees) {
        t.load(r, ctx);
      }
    }
    fresh.version_ = r.u64("M5Forest version");
    fresh.clamped_states_ = r.u64("M5Forest clamped states");
    fresh.clamped_rewards_ = r.u64("M5Forest clamped rewards");
    if (fresh.clamped_states_ > st.end_id() || fresh.clamped_rewards_ > st.end_id()) {
      r.fail("M5Forest clamped counts are " + std::to_string(fresh.clamped_states_) + " and " +
             std::to_string(fresh.clamped_rewards_) + ", expected at most the " +
             std::to_string(st.end_id()) + " experiences learned");
    }
    *this = std::move(fresh);
  }

 private:
  static constexpr std::uint32_t kMaxExperiences = std::numeric_limits<std::uint32_t>::max() / 2;

  struct Learner {
    std::vector<M5Tree> trees;
    Rng rng;  // instance-to-tree assignment draws
  };

  using Weighted = detail::WeightedValue;

  // The query as the trees see it: clamped into the bounds widened by their width, as what they
  // learned was, so a linear leaf never extrapolates a finite query to an infinite value.
  [[nodiscard]] State query(const State& s) const {
    State q = s;
    bool clamped = false;
    for (int f = 0; f < num_features_; ++f) {
      q[f] = detail::clamp_into(s[f], bounds_.min[f], bounds_.max[f], clamped);
    }
    return q;
  }

  [[nodiscard]] double range_of(int l) const {
    if (l < num_features_) {
      return bounds_.max[l] - bounds_.min[l];
    }
    return l == num_features_ ? rewards_.span() : 1.0;
  }

  template <class Coder>
  void settings(Coder& s) const {
    s.i64("num_features", num_features_);
    s.i64("num_actions", num_actions_);
    s.i64("num_trees", cfg_.num_trees);
    s.f64("instance_probability", cfg_.instance_probability);
    s.f64("split_drop_fraction", cfg_.split_drop_fraction);
    s.i64("relative", cfg_.relative ? 1 : 0);
    s.f64("min_sdr_fraction", cfg_.min_sdr_fraction);
    s.f64("smoothing", cfg_.smoothing);
    s.f64("merge_tolerance", cfg_.merge_tolerance);
    s.i64("max_outcomes", cfg_.max_outcomes);
    s.i64("max_depth", cfg_.max_depth);
    s.i64("seed", static_cast<std::int64_t>(cfg_.seed));
    for (int i = 0; i < num_features_; ++i) {
      s.f64("bounds.min", bounds_.min[i]);
      s.f64("bounds.max", bounds_.max[i]);
    }
    s.f64("rewards.min", rewards_.min);
    s.f64("rewards.max", rewards_.max);
  }

  void validate_arguments() const {
    if (num_features_ < 1 || num_features_ > kMaxFeatures) {
      throw std::invalid_argument("M5Forest: num_features is " + std::to_string(num_features_) +
                                  ", expected 1 to " + std::to_string(kMaxFeatures));
    }
    if (num_actions_ < 1) {
      throw std::invalid_argument("M5Forest: num_actions is " + std::to_string(num_actions_) +
                                  ", expected at least 1");
    }
    if (bounds_.min.size() != num_features_ || bounds_.max.size() != num_features_) {
      throw std::invalid_argument("M5Forest: bounds have " + std::to_string(bounds_.min.size()) +
                                  "/" + std::to_string(bounds_.max.size()) +
                                  " features, expected " + std::to_string(num_features_));
    }
    constexpr double kMag = detail::kMaxDeclaredMagnitude;
    for (int i = 0; i < num_features_; ++i) {
      detail::check_range(bounds_.min[i], -kMag, kMag, "bounds.min", "M5Forest");
      detail::check_range(bounds_.max[i], -kMag, kMag, "bounds.max", "M5Forest");
      if (!(bounds_.max[i] > bounds_.min[i])) {
        throw std::invalid_argument("M5Forest: feature " + std::to_string(i) + " has max <= min");
      }
    }
    detail::check_range(rewards_.min, -kMag, kMag, "rewards.min", "M5Forest");
    detail::check_range(rewards_.max, rewards_.min, kMag, "rewards.max", "M5Forest");
    detail::check_limit(cfg_.num_trees, limits::kForestTrees, "num_trees", "M5Forest");
    detail::check_range(cfg_.instance_probability, 0.0, 1.0, "instance_probability", "M5Forest");
    detail::check_range(cfg_.split_drop_fraction, 0.0, 0.99, "split_drop_fraction", "M5Forest");
    detail::check_range(cfg_.min_sdr_fraction, 0.0, 1.0, "min_sdr_fraction", "M5Forest");
    detail::check_range(cfg_.smoothing, 0.0, 1e6, "smoothing", "M5Forest");
    detail::check_range(cfg_.merge_tolerance, 0.0, 1.0, "merge_tolerance", "M5Forest");
    if (cfg_.max_outcomes < 1 || cfg_.max_depth < 1 ||
        cfg_.max_depth > M5Tree::kMaxCheckpointDepth) {
      throw std::invalid_argument("M5Forest: max_outcomes is " + std::to_string(cfg_.max_outcomes) +
                                  " (expected at least 1), " + "max_depth is " +
                                  std::to_string(cfg_.max_depth) + " (expected 1 to " +
                                  std::to_string(M5Tree::kMaxCheckpointDepth) + ")");
    }
  }

  [[nodiscard]] M5Tree::Context context(int l) const {
    M5Tree::Context ctx;
    ctx.store = &store_;
    ctx.target = l;
    ctx.num_features = num_features_;
    ctx.num_actions = num_actions_;
    ctx.config = &tree_cfg_[static_cast<std::size_t>(l)];
    return ctx;
  }

  bool learn(std::span<const Experience> batch) {
    const std::uint32_t base = store_.end_id();
    const int nf = num_features_;
    std::vector<double> rows;
    rows.reserve(batch.size() * store_.stride());
    State state(nf);
    for (const Experience& e : batch) {
      bool clamped_state = false;
      for (int f = 0; f < nf; ++f) {
        state[f] = detail::clamp_into(e.state[f], bounds_.min[f], bounds_.max[f], clamped_state);
        rows.push_back(state[f]);
      }
      rows.push_back(static_cast<double>(e.action));
      for (int f = 0; f < nf; ++f) {
        const double next = e.terminal ? 0.0
                                       : detail::clamp_into(e.next[f], bounds_.min[f],
                                                            bounds_.max[f], clamped_state);
        rows.push_back(e.terminal ? 0.0 : (cfg_.relative ? next - state[f] : next));
      }
      bool clamped_reward = false;
      rows.push_back(detail::clamp_into(e.reward, rewards_.min, rewards_.max, clamped_reward));
      rows.push_back(e.terminal ? 1.0 : 0.0);
      clamped_states_ += clamped_state ? 1U : 0U;
      clamped_rewards_ += clamped_reward ? 1U : 0U;
    }
    store_.append(rows);
    bool changed = false;
    const auto num_trees = static_cast<std::size_t>(cfg_.num_trees);
    std::vector<std::vector<std::uint32_t>> assigned(num_trees);
    for (int l = 0; l < nf + 2; ++l) {
      Learner& learner = learners_[static_cast<std::size_t>(l)];
      for (auto& v : assigned) {
        v.clear();
      }
      for (std::size_t i = 0; i < batch.size(); ++i) {
        if (l < nf && batch[i].terminal) {
          continue;
        }
        const auto id = static_cast<std::uint32_t>(base + i);
        bool any = false;
        for (std::size_t t = 0; t < num_trees; ++t) {
          if (bernoulli(learner.rng, cfg_.instance_probability)) {
            assigned[t].push_back(id);
            any = true;
          }
        }
        if (!any) {
          assigned[uniform_index(learner.rng, num_trees)].push_back(id);
        }
      }
      const M5Tree::Context ctx = context(l);
      for (std::size_t t = 0; t < num_trees; ++t) {
        changed = learner.trees[t].update(ctx, assigned[t]) || changed;
      }
    }
    if (changed) {
      ++version_;
    }
    return changed;
  }

  // The non-empty trees' values of forest l at (s, a).
  void tree_values(int l, const State& s, Action a, std::vector<double>& out) const {
    out.clear();
    for (const M5Tree& t : learners_[static_cast<std::size_t>(l)].trees) {
      if (!t.empty()) {
        out.push_back(t.predict(s, a, cfg_.smoothing));
      }
    }
  }

  // The values as an equal-weight distribution sorted by value, values within the tolerance
  // of the previous kept one merged.
  [[nodiscard]] std::vector<Weighted> merged(int l, std::vector<double> values) const {
    std::vector<Weighted> out;
    if (values.empty()) {
      return out;
    }
    std::sort(values.begin(), values.end());
    const double tol = tree_cfg_[static_cast<std::size_t>(l)].tolerance;
    const double w = 1.0 / static_cast<double>(values.size());
    for (double v : values) {
      if (!out.empty() && v - out.back().value <= tol) {
        out.back().weight += w;
      } else {
        out.push_back(Weighted{v, w});
      }
    }
    return out;
  }

  // The fraction of ordered pairs of distinct trees whose values agree within the tolerance (1
  // for a single tree or none).
  [[nodiscard]] double agreement(int l, const std::vector<double>& values) const {
    const std::size_t n = values.size();
    if (n < 2) {
      return 1.0;
    }
    const double tol = tree_cfg_[static_cast<std::size_t>(l)].tolerance;
    std::size_t agree = 0;
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = 0; j < n; ++j) {
        agree += (i != j && std::abs(values[i] - values[j]) <= tol) ? 1U : 0U;
      }
    }
    return static_cast<double>(agree) / static_cast<double>(n * (n - 1));
  }

  // A uniformly chosen non-empty tree of forest l, or nullptr if all are empty.
  const M5Tree* pick_tree(int l, Rng& rng) const {
    const Learner& learner = learners_[static_cast<std::size_t>(l)];
    std::uint64_t nonempty = 0;
    for (const M5Tree& t : learner.trees) {
      nonempty += t.empty() ? 0U : 1U;
    }
    if (nonempty == 0) {
      return nullptr;
    }
    std::uint64_t k = uniform_index(rng, nonempty);
    for (const M5Tree& t : learner.trees) {
      if (!t.empty() && k-- == 0) {
        return &t;
      }
    }
    return nullptr;  // unreachable
  }

  int num_features_;
  int num_actions_;
  FeatureBounds bounds_;
  RewardRange rewards_;
  M5ForestConfig cfg_;
  SampleStore store_;
  std::vector<M5TreeConfig> tree_cfg_;
  std::vector<Learner> learners_;
  std::uint64_t version_ = 0;
  std::uint64_t clamped_states_ = 0;
  std::uint64_t clamped_rewards_ = 0;
};

static_assert(Model<M5Forest>, "M5Forest must satisfy rtmba::Model");

}  // namespace rtmba
