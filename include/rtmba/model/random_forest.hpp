// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief RandomForest: TEXPLORE's factored random-forest model of the world
/// (docs/reference.md#factored-model, #random-forest, #classification-tree).

#include <algorithm>
#include <array>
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
#include <rtmba/model/regression_tree.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/checkpoint_settings.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Default probability that an experience goes to a given tree (EXP_PCT,
/// docs/reference.md#random-forest).
inline constexpr double kDefaultInstanceProbability = 0.55;
/// @brief Default merge tolerance, as a fraction of a feature's (or the reward's) range
/// (docs/reference.md#factored-model).
inline constexpr double kDefaultMergeTolerance = 1e-4;
/// @brief Default bound on the joint next-state outcomes predict() enumerates.
inline constexpr int kDefaultMaxOutcomes = 64;
/// @brief Default bound on the change regions one update reports before it says "all".
inline constexpr int kDefaultMaxChangeRegions = 128;

/// @brief How a forest combines its trees' predictions (the reference's `--combo`,
/// docs/reference.md#combining-the-trees).
enum class ForestCombo {
  /// @brief The average of the non-empty trees' distributions (TEXPLORE's default).
  kAverage,
  /// @brief The distribution of the most accurate tree: each tree's accuracy is the fraction of
  /// the forest's experiences whose target it gave more than half its probability before it
  /// learned them (ties: the lowest tree index; empty trees are skipped).
  kBest,
  /// @brief The distribution of one extra tree per forest that learns every experience of the
  /// forest (no bagging, no dropped split points); the bagged trees only measure the confidence.
  kSeparate,
};

/// @brief Settings of a RandomForest. Defaults are TEXPLORE's
/// (docs/reference.md#texplore-defaults).
struct RandomForestConfig {
  /// @brief Trees per forest (one forest per state feature, one for reward, one for
  /// termination).
  int num_trees = kDefaultNumTrees;
  /// @brief Each experience goes to each tree independently with this probability; if no tree
  /// got it, one uniformly chosen tree does.
  double instance_probability = kDefaultInstanceProbability;
  /// @brief Fraction of candidate split points dropped at random at each node.
  double split_drop_fraction = kDefaultSplitDropFraction;
  /// @brief true: feature forests predict the change of the feature (TEXPLORE's default);
  /// false: the absolute next value.
  bool relative = true;
  /// @brief How each forest combines its trees' predictions (predict() and sample()); the
  /// confidence always measures the disagreement of all the bagged trees. (Declared here, in
  /// the padding after `relative`, so the config and the default model keep their size.)
  ForestCombo combo = ForestCombo::kAverage;
  /// @brief Values closer than merge_tolerance * range merge (feature range for feature
  /// forests, reward range for the reward forest, 1 for termination).
  double merge_tolerance = kDefaultMergeTolerance;
  /// @brief predict() enumerates at most this many joint outcomes: while the product of the
  /// per-feature value counts exceeds it, the two closest values of the feature with the most
  /// values (ties: the lowest feature index, then the lowest values) merge into their
  /// probability-weighted mean, so every feature keeps its expected value exactly.
  int max_outcomes = kDefaultMaxOutcomes;
  /// @brief A split must remove at least this fraction of a node's squared error.
  double min_relative_gain = kDefaultMinRelativeGain;
  /// @brief BUILD_ON_ERROR threshold (docs/reference.md#classification-tree).
  double contradiction_threshold = kDefaultContradictionThreshold;
  /// @brief Rebuild a subtree whole once it has grown by this factor (0: only leaf rebuilds).
  double rebuild_growth_factor = kDefaultRebuildGrowthFactor;
  /// @brief Depth limit of every tree.
  int max_depth = kDefaultMaxDepth;
  /// @brief last_changes() reports at most this many boxes; beyond, it says `all`.
  int max_change_regions = kDefaultMaxChangeRegions;
  /// @brief Seed of every tree's generator (tree i of learner l: stream derived from both).
  std::uint64_t seed = 1;
  /// @brief The most experiences the model holds; 0: no limit (the paper's model keeps every
  /// experience). An update that leaves more forgets the oldest, down to max_experiences -
  /// max_experiences / 16: they leave every tree (RegressionTree::forget) and the sample store
  /// (docs/models.md#bounded-memory).
  std::size_t max_experiences = 0;
};

/// @brief The TEXPLORE model (Hester & Stone, MLJ 2013), as used by RTMBA (Hester, Quinlan &
/// Stone, ICRA 2012): a factored model with one random forest per state feature predicting that
/// feature's change (or next value), one for the reward and one for termination.
///
/// Each forest has `num_trees` RegressionTrees; every experience goes to each tree with
/// probability `instance_probability` (at least one tree gets it). Feature forests learn only
/// from non-terminal experiences; the reward and termination forests from all. A tree's leaf
/// holds the empirical distribution of its targets; a forest predicts the average of its
/// (non-empty) trees' distributions, values within the merge tolerance merged. `predict()`
/// combines the feature forests into a joint next-state distribution as a product of
/// independent per-feature distributions (bounded by `max_outcomes`, see the config), the
/// expected reward, the termination probability (expected 0/1 target clipped to [0, 1]) and a
/// confidence: the mean over the forests of 1 - (mean KL divergence between ordered tree
/// pairs) / ln(100), a zero probability counting as 0.01 (docs/reference.md#random-forest), clipped
/// to [0, 1]. `sample()` draws one tree per forest uniformly, then a value from its leaf, so it
/// draws from exactly the averaged (untruncated) distributions without building the joint.
///
/// An empty forest predicts what the reference's empty trees do
/// (docs/reference.md#classification-tree): no change of the feature, reward 0, no termination (the
/// reference's FactoredModel says reward -0.001 before its very first experience; we keep the
/// trees' 0 throughout). `known` is false until every forest has data. A forest averages only its
/// non-empty trees (the reference also averages in the empty trees' "0"), so a tree that has not
/// yet been given data does not bias predictions.
///
/// Inputs are the state features and the action (splits `a == k`, the one-hot equivalent).
/// Splits minimize the targets' squared error (variance reduction) rather than the reference's
/// C4.5 gain ratio over distinct float values; leaves still hold empirical distributions, and
/// the accuracy targets of issue 3 are met (tests/model/random_forest_slow_test.cpp).
///
/// Improvements over the reference (docs/reference.md#classification-tree): O(n log n) split search
/// by sorting, one update per batch that rebuilds only contradicted leaves (BUILD_ON_ERROR,
/// threshold 0.75) and subtrees that grew by `rebuild_growth_factor`, and copies that share every
/// node and the experience chunks (a copy copies a few pointers and one generator per tree,
/// about 1 us). Each tree's split-point draws come from its own generator, seeded with
/// derive_seed(seed, stream of that tree), stored in the model and advanced only by update(): the
/// same seed and the same batches give an identical forest.
///
/// @par Thread safety
/// Thread-compatible: predict(), sample() (each caller with its own Rng), stats(), version()
/// and last_changes() may run concurrently; update() needs exclusive access.
///
/// @code
/// RandomForest model(2, 3, env.bounds(), env.reward_range());
/// model.update(env.seed_experiences());
/// Prediction p = model.predict(s, a);
/// Outcome o = model.sample(s, a, rng);
/// @endcode
class RandomForest {
 public:
  /// @brief An empty model of a task with `num_features` state features within `bounds`,
  /// `num_actions` actions and one-step rewards in `rewards`.
  /// @throws std::invalid_argument on inconsistent bounds or an invalid config.
  RandomForest(int num_features,
               int num_actions,
               FeatureBounds bounds,
               RewardRange rewards,
               RandomForestConfig cfg = {})
      : num_features_(num_features),
        num_actions_(num_actions),
        bounds_(std::move(bounds)),
        rewards_(rewards),
        cfg_(cfg),
        store_(num_features, num_features + 2) {
    validate_arguments();
    const int learners = num_features_ + 2;
    tree_cfg_.resize(static_cast<std::size_t>(learners));
    learners_.reserve(static_cast<std::size_t>(learners));
    for (int l = 0; l < learners; ++l) {
      RegressionTreeConfig& tc = tree_cfg_[static_cast<std::size_t>(l)];
      tc.split_drop_fraction = cfg_.split_drop_fraction;
      tc.min_relative_gain = cfg_.min_relative_gain;
      tc.contradiction_threshold = cfg_.contradiction_threshold;
      tc.rebuild_growth_factor = cfg_.rebuild_growth_factor;
      tc.max_depth = cfg_.max_depth;
      double range = 1.0;  // termination
      if (l < num_features_) {
        range = bounds_.max[l] - bounds_.min[l];
      } else if (l == num_features_) {
        range = rewards_.span();
      }
      tc.tolerance = cfg_.merge_tolerance * range;
      // Streams: learner l uses stream l*(T+1) for its assignment draws, l*(T+1)+1+t for tree t.
      const auto base =
          static_cast<std::uint64_t>(l) * static_cast<std::uint64_t>(cfg_.num_trees + 1);
      Learner learner{std::vector<RegressionTree>{}, make_rng(cfg_.seed, base)};
      learner.trees.reserve(static_cast<std::size_t>(cfg_.num_trees));
      for (int t = 0; t < cfg_.num_trees; ++t) {
        learner.trees.emplace_back(
            derive_seed(cfg_.seed, base + 1 + static_cast<std::uint64_t>(t)));
      }
      if (cfg_.combo != ForestCombo::kAverage) {
        ComboState cs;
        if (cfg_.combo == ForestCombo::kBest) {
          cs.accuracy.assign(static_cast<std::size_t>(cfg_.num_trees), 0.0);
        } else {
          cs.plan = RegressionTree(
              derive_seed(cfg_.seed, kPlanTreeStream + static_cast<std::uint64_t>(l)));
          cs.plan_cfg = tc;
          cs.plan_cfg.split_drop_fraction = 0.0;
        }
        combo_.push_back(std::move(cs));
      }
      learners_.push_back(std::move(learner));
    }
  }

  /// @brief Learns a batch of experiences: one rebuild pass per tree.
  ///
  /// Every experience is checked first; on bad input nothing is learned (strong guarantee).
  /// Features and rewards are learned clamped to the bounds and the reward range widened by
  /// their width (counted in model_clamped_states / model_clamped_rewards), so any finite input
  /// keeps every prediction finite; under max_experiences the oldest are then forgotten
  /// (docs/models.md).
  /// @return true iff predictions may have changed (then version() grew by one and
  /// last_changes() says where).
  /// @throws std::invalid_argument on a non-finite value or wrong state size,
  /// std::out_of_range on an action outside [0, num_actions).
  bool update(std::span<const Experience> batch) {
    for (const Experience& e : batch) {
      detail::check_experience(e, num_features_, num_actions_, "RandomForest::update");
    }
    if (batch.empty()) {
      return false;
    }
    if (store_.end_id() + batch.size() > kMaxExperiences) {
      throw std::length_error("RandomForest::update: more than " + std::to_string(kMaxExperiences) +
                              " experiences learned in the model's lifetime");
    }
    RandomForest next = *this;  // cheap (shared nodes); makes the update all-or-nothing
    const bool changed = next.learn(batch);
    *this = std::move(next);
    return changed;
  }

  /// @brief The model's prediction for (s, a). Pure; allocates the result.
  /// @throws std::invalid_argument / std::out_of_range on a bad state or action.
  [[nodiscard]] Prediction predict(const State& s, Action a) const {
    detail::check_query(s, a, num_features_, num_actions_, "RandomForest::predict");
    detail::PredictionBuilder builder(s, num_features_, cfg_.relative, store_.size() > 0);
    std::vector<Weighted> dist;
    for (int l = 0; l < num_features_ + 2; ++l) {
      dist.clear();
      double conf = 1.0;
      const bool has_data = averaged(l, s, a, dist, conf);
      builder.add(l, dist, has_data, conf);
    }
    return builder.finish(cfg_.max_outcomes);
  }

  /// @brief One outcome for (s, a), drawn from the averaged per-feature distributions: per
  /// forest one non-empty tree uniformly, then one value of its leaf with the leaf's
  /// frequencies. Draws the features in order, then the reward, then termination. Does not
  /// allocate.
  /// @throws std::invalid_argument / std::out_of_range on a bad state or action.
  [[nodiscard]] Outcome sample(const State& s, Action a, Rng& rng) const {
    detail::check_query(s, a, num_features_, num_actions_, "RandomForest::sample");
    Outcome o;
    o.next = s;
    for (int l = 0; l < num_features_; ++l) {
      const RegressionTree::Node* leaf = pick_leaf(l, s, a, rng);
      if (leaf != nullptr) {
        const double v = draw(*leaf, rng);
        o.next[l] = cfg_.relative ? detail::saturate(s[l] + v) : v;
      }
    }
    if (const auto* leaf = pick_leaf(num_features_, s, a, rng); leaf != nullptr) {
      o.reward = draw(*leaf, rng);
    }
    if (const auto* leaf = pick_leaf(num_features_ + 1, s, a, rng); leaf != nullptr) {
      o.terminal = draw(*leaf, rng) > 0.5;
    }
    return o;
  }

  /// @brief The confidence predict() reports for (s, a), without building the joint
  /// distribution: 0 before every forest has data, else the mean over the forests of their
  /// trees' agreement (see the class comment).
  /// @throws std::invalid_argument / std::out_of_range on a bad state or action.
  [[nodiscard]] double confidence(const State& s, Action a) const {
    detail::check_state(s, num_features_, "RandomForest::confidence");
    detail::check_action(a, num_actions_, "RandomForest::confidence");
    if (!known(s, a)) {
      return 0.0;
    }
    double sum = 0.0;
    std::vector<Weighted> dist;
    for (int l = 0; l < num_features_ + 2; ++l) {
      double conf = 1.0;
      mix(learners_[static_cast<std::size_t>(l)].trees, l, s, a, dist, conf);
      sum += conf;
    }
    return sum / (num_features_ + 2);
  }

  /// @brief What predict() reports as `known` for (s, a): the model holds experiences and every
  /// forest has a non-empty tree.
  [[nodiscard]] bool known(const State& /*s*/, Action /*a*/) const {
    if (store_.size() == 0) {
      return false;
    }
    for (const Learner& l : learners_) {
      if (std::all_of(l.trees.begin(), l.trees.end(),
                      [](const RegressionTree& t) { return t.empty(); })) {
        return false;
      }
    }
    return true;
  }

  /// @brief The accuracy ForestCombo::kBest ranks tree `t` of forest `learner` by (0 for the
  /// other combinations, which do not track it).
  [[nodiscard]] double tree_accuracy(int learner, int t) const {
    static_cast<void>(tree(learner, t));  // std::out_of_range on a bad index
    if (cfg_.combo != ForestCombo::kBest) {
      return 0.0;
    }
    return combo_[static_cast<std::size_t>(learner)].accuracy[static_cast<std::size_t>(t)];
  }

  /// @brief Size and work counters: model_experiences (held), model_forgotten (forgotten under
  /// max_experiences), model_trees (all forests' trees: one forest of num_trees per predicted
  /// output, num_features + 2 of them, e.g. 4 x 2 = 8 for Mountain Car with `--nmodels 2`),
  /// model_nodes, model_leaves, model_bytes (estimated, this copy alone), model_rebuilt_nodes
  /// (nodes built by all updates so far), model_version.
  [[nodiscard]] Stats stats() const {
    double nodes = 0.0;
    double leaves = 0.0;
    double rebuilt = 0.0;
    // The combination's state counts only where there is one (the default's estimate is the
    // forest's without it).
    auto bytes = static_cast<double>(store_.bytes() + sizeof(RandomForest) -
                                     sizeof(std::vector<ComboState>));
    if (!combo_.empty()) {
      bytes += static_cast<double>(sizeof(std::vector<ComboState>));
      for (const ComboState& cs : combo_) {
        bytes += static_cast<double>(sizeof(ComboState) + cs.accuracy.size() * sizeof(double) +
                                     cs.plan.bytes());
        nodes += static_cast<double>(cs.plan.num_nodes());
        leaves += static_cast<double>(cs.plan.num_leaves());
        rebuilt += static_cast<double>(cs.plan.rebuilt_nodes());
      }
    }
    for (const Learner& l : learners_) {
      bytes += static_cast<double>(sizeof(Learner));
      for (const RegressionTree& t : l.trees) {
        nodes += static_cast<double>(t.num_nodes());
        leaves += static_cast<double>(t.num_leaves());
        rebuilt += static_cast<double>(t.rebuilt_nodes());
        bytes += static_cast<double>(t.bytes() + sizeof(RegressionTree));
      }
    }
    return Stats{{"model_experiences", static_cast<double>(store_.size())},
                 {"model_forgotten", static_cast<double>(store_.first_id())},
                 {"model_clamped_states", static_cast<double>(clamped_states_)},
                 {"model_clamped_rewards", static_cast<double>(clamped_rewards_)},
                 {"model_trees", static_cast<double>(learners_.size()) * cfg_.num_trees},
                 {"model_nodes", nodes},
                 {"model_leaves", leaves},
                 {"model_bytes", bytes},
                 {"model_rebuilt_nodes", rebuilt},
                 {"model_version", static_cast<double>(version_)}};
  }

  /// @brief The number of updates that changed predictions.
  [[nodiscard]] std::uint64_t version() const { return version_; }

  /// @brief Where the latest changing update changed predictions: the boxes (in state space,
  /// clipped to the bounds, any action) of the leaves and subtrees it modified; `all` when the
  /// model was empty before or the boxes exceed `max_change_regions`.
  [[nodiscard]] const ChangeSet& last_changes() const { return last_changes_; }

  /// @brief The number of experiences held (learned and not forgotten).
  [[nodiscard]] std::size_t size() const { return store_.size(); }

  /// @brief The name of this model type in checkpoints.
  static constexpr std::string_view kCheckpointType = "RandomForest";

  /// @brief Writes the settings (checked on load), the experience table, every forest's
  /// generator and trees, the version and the last change set (docs/checkpoints.md).
  void save(BinaryWriter& w) const;

  /// @brief Replaces the learned state with what save() wrote. The file's sizes, bounds and
  /// settings must equal this model's (a model built with the same configuration).
  /// @throws CheckpointError naming both values on a mismatch, or naming the value and the
  /// limit on corruption; then this model is unchanged.
  void load(BinaryReader& r);

  /// @brief The number of state features.
  [[nodiscard]] int num_features() const { return num_features_; }

  /// @brief The number of actions.
  [[nodiscard]] int num_actions() const { return num_actions_; }

  /// @brief The configuration.
  [[nodiscard]] const RandomForestConfig& config() const { return cfg_; }

  /// @brief Tree `t` of forest `learner` (0..num_features-1 features, then reward, then
  /// termination), for inspection.
  [[nodiscard]] const RegressionTree& tree(int learner, int t) const {
    return learners_.at(static_cast<std::size_t>(learner)).trees.at(static_cast<std::size_t>(t));
  }

 private:
  static constexpr std::uint32_t kMaxExperiences = std::numeric_limits<std::uint32_t>::max() / 2;
  static constexpr double kKlFloor = 0.01;  // docs/reference.md#random-forest: p_j(v) = 0 is 0.01
  static constexpr double kKlScale = 4.605170185988091;  // ln(100)
  // kSeparate: learner l's plan tree draws from stream kPlanTreeStream + l of the seed (far
  // above the bagged trees' streams l * (T + 1) + 1 + t).
  static constexpr std::uint64_t kPlanTreeStream = std::uint64_t{1} << 40;

  struct Learner {
    std::vector<RegressionTree> trees;
    Rng rng;  // instance-to-tree assignment draws
  };

  // What a forest keeps beyond its trees under ForestCombo::kBest or kSeparate (RandomForest
  // holds none under kAverage, so the default model is what it was).
  struct ComboState {
    // kBest: each tree's accuracy and the experiences it was measured on.
    std::vector<double> accuracy{};
    std::uint64_t scored = 0;
    // kSeparate: the tree that learns every experience of this forest, and its settings (the
    // forest's without dropped split points).
    RegressionTree plan{};
    RegressionTreeConfig plan_cfg{};
  };

  using Weighted = detail::WeightedValue;

  void validate_arguments() const;

  // The real update, on a copy (see update()).
  bool learn(std::span<const Experience> batch);

  [[nodiscard]] ChangeSet summarize(std::vector<Region> regions, bool was_empty) const;

  // The combined distribution of forest l at (s, a) (ForestCombo), merged within the tolerance
  // and sorted by value, and the forest's confidence. false if every tree is empty.
  bool averaged(int l, const State& s, Action a, std::vector<Weighted>& out, double& conf) const;

  // The average of the non-empty trees among `trees` (a range of RegressionTree or of pointers
  // to them) at (s, a), merged within forest l's tolerance and sorted by value, and their
  // agreement (1 with fewer than two non-empty trees). false if every tree is empty.
  template <class Trees>
  bool mix(const Trees& trees,
           int l,
           const State& s,
           Action a,
           std::vector<Weighted>& out,
           double& conf) const;

  // The tree forest l predicts with under kBest (the most accurate non-empty one) or kSeparate
  // (its plan tree); nullptr under kAverage or if it is empty.
  [[nodiscard]] const RegressionTree* chosen_tree(int l) const;

  // kBest: scores every tree of every forest on the new rows [base, base + n) before they learn.
  void score_trees(std::uint32_t base, std::size_t n, std::span<const Experience> batch);

  // A uniformly chosen non-empty tree's leaf for (s, a) in forest l, or nullptr if all are empty.
  const RegressionTree::Node* pick_leaf(int l, const State& s, Action a, Rng& rng) const {
    if (cfg_.combo != ForestCombo::kAverage) {
      const RegressionTree* t = chosen_tree(l);
      return t == nullptr ? nullptr : t->leaf(s, a);
    }
    const Learner& learner = learners_[static_cast<std::size_t>(l)];
    std::uint64_t nonempty = 0;
    for (const RegressionTree& t : learner.trees) {
      nonempty += t.empty() ? 0U : 1U;
    }
    if (nonempty == 0) {
      return nullptr;
    }
    std::uint64_t k = uniform_index(rng, nonempty);
    for (const RegressionTree& t : learner.trees) {
      if (!t.empty() && k-- == 0) {
        return t.leaf(s, a);
      }
    }
    return nullptr;  // unreachable
  }

  // One value of a leaf, with the leaf's frequencies.
  static double draw(const RegressionTree::Node& leaf, Rng& rng) {
    std::uint64_t r = uniform_index(rng, leaf.count);
    for (const RegressionTree::ValueCount& vc : leaf.hist) {
      if (r < vc.count) {
        return vc.value;
      }
      r -= vc.count;
    }
    return leaf.hist.back().value;  // unreachable: the counts sum to leaf.count
  }

  int num_features_;
  int num_actions_;
  FeatureBounds bounds_;
  RewardRange rewards_;
  RandomForestConfig cfg_;
  SampleStore store_;
  std::vector<RegressionTreeConfig> tree_cfg_;
  std::vector<ComboState> combo_;  // one per forest under kBest and kSeparate, else empty
  std::vector<Learner> learners_;
  std::uint64_t version_ = 0;
  std::uint64_t clamped_states_ = 0;   // experiences learned with a feature clamped to bounds_
  std::uint64_t clamped_rewards_ = 0;  // experiences learned with the reward clamped to rewards_
  ChangeSet last_changes_;
};

static_assert(Model<RandomForest>, "RandomForest must satisfy rtmba::Model");
static_assert(ReportsChanges<RandomForest>, "RandomForest must satisfy rtmba::ReportsChanges");

}  // namespace rtmba

#include <rtmba/model/detail/random_forest_impl.hpp>
