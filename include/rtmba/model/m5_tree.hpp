// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief M5Tree: an M5 model tree (Quinlan, "Learning with continuous classes", 1992; Wang &
/// Witten, "Inducing model trees for continuous classes", 1997), a regression tree with a
/// least-squares linear model at each leaf (docs/reference.md#m5-model-trees), the tree of the
/// M5Forest model.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Dense>

#include <rtmba/model/regression_tree.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/random.hpp>

namespace rtmba {

/// @brief Default smallest standard-deviation reduction of a split, as a fraction of the target's
/// range (the reference's treeRangePct = 0.0001).
inline constexpr double kDefaultM5MinSdrFraction = 1e-4;

/// @brief Settings of one M5Tree (the forest fills them in from its own config).
struct M5TreeConfig {
  /// @brief Fraction of candidate split points skipped at random at each node (featPct).
  double split_drop_fraction = kDefaultSplitDropFraction;
  /// @brief A split must reduce the targets' standard deviation by at least this (absolute,
  /// the reference's MIN_SDR); nodes where none does are constant leaves (their mean).
  double min_sdr = 0.0;
  /// @brief BUILD_ON_ERROR: the tree is rebuilt when a new instance's prediction misses its
  /// target by more than this.
  double tolerance = 0.0;
  /// @brief Quinlan's smoothing constant k: on the way from the leaf to the root each node's
  /// prediction p becomes (n p + k q) / (n + k), n the instances below, q the parent's own
  /// linear model; 0 (the reference): the leaf's model alone.
  double smoothing = 0.0;
  /// @brief Nodes at this depth become leaves.
  int max_depth = kDefaultMaxDepth;
};

/// @brief One M5 model tree over (state features, one-hot action) predicting one target.
///
/// Inputs are the `num_features` state features and `num_actions` indicator inputs of the
/// action (the reference's one-hot action inputs), p = num_features + num_actions in all. A
/// node's split is the cut `x_j <= t` (t one of the node's distinct values of input j, not the
/// largest) that most reduces the targets' standard deviation, sd(all) - (n_l sd(left) + n_r
/// sd(right)) / n (SDR), each candidate skipped with probability `split_drop_fraction`; found by
/// sorting once per input and scanning prefix sums. Nodes whose targets are all equal are
/// constant leaves; nodes where no split reaches `min_sdr` are constant leaves of their mean.
///
/// Pruning, bottom-up after a node's subtree is built (the reference's pruneTree): with n >= 3
/// instances, a least-squares linear model over every non-constant input (intercept included,
/// solved with a complete orthogonal decomposition, so collinear inputs such as the action
/// indicators get the minimum-norm solution) replaces the subtree when its mean absolute error
/// times (n + v_lm) / (n - v_lm) is below the subtree's times (n + v_t) / (n - v_t) plus
/// min_sdr / 10 (v_lm: the model's rank; v_t: the inputs the subtree uses; a denominator below 1
/// counts as 0.5). A subtree kept keeps the node's linear model for smoothing.
///
/// Updates follow BUILD_ON_ERROR: the new instances are added, and the whole tree is rebuilt
/// from all its instances if one of them is predicted more than `tolerance` off. Nodes are
/// immutable and shared, the instance list too: copying a tree copies two pointers and its
/// generator. A checkpoint holds the instances, the generator before the last build and after
/// it; load() rebuilds the same tree from them.
///
/// @par Thread safety
/// Thread-compatible: const members may run concurrently.
class M5Tree {
 public:
  /// @brief An immutable node. Leaves have `feature < 0`.
  struct Node {
    std::shared_ptr<const Node> left;   ///< instances passing the test
    std::shared_ptr<const Node> right;  ///< the others
    double threshold = 0.0;             ///< `x_feature <= threshold`
    std::int32_t feature = -1;          ///< the tested input (>= num_features: an action's)
    std::uint32_t count = 0;            ///< instances in the subtree
    bool has_model = false;             ///< internal node: a linear model for smoothing
    double constant = 0.0;              ///< the linear model's intercept
    std::vector<double> coef;           ///< its coefficients (one per input; empty: constant)

    /// @brief true for a leaf.
    [[nodiscard]] bool is_leaf() const { return feature < 0; }
  };

  /// @brief What one update needs to know besides the new instances.
  struct Context {
    const SampleStore* store = nullptr;  ///< inputs and targets of every instance
    int target = 0;                      ///< which target column this tree learns
    int num_features = 0;                ///< state features per input
    int num_actions = 1;                 ///< actions are in [0, num_actions)
    const M5TreeConfig* config = nullptr;
  };

  /// @brief An empty tree drawing its split-point choices from a generator seeded with `seed`.
  explicit M5Tree(std::uint64_t seed = 0) : rng_(seed) {}

  /// @brief true while the tree has no instances.
  [[nodiscard]] bool empty() const { return !root_; }

  /// @brief The number of instances the tree holds.
  [[nodiscard]] std::size_t count() const { return ids_ ? ids_->size() : 0; }

  /// @brief The number of nodes (internal and leaves).
  [[nodiscard]] std::size_t num_nodes() const { return num_nodes_; }

  /// @brief The number of leaves.
  [[nodiscard]] std::size_t num_leaves() const { return num_leaves_; }

  /// @brief The number of leaves with a non-constant linear model.
  [[nodiscard]] std::size_t num_linear_leaves() const { return num_linear_leaves_; }

  /// @brief The number of (re)builds so far.
  [[nodiscard]] std::uint64_t builds() const { return builds_; }

  /// @brief The root (nullptr while empty).
  [[nodiscard]] const Node* root() const { return root_.get(); }

  /// @brief An estimate of the bytes the nodes and the instance list use.
  [[nodiscard]] std::size_t bytes(int num_inputs) const {
    return num_nodes_ * (sizeof(Node) + 32) +
           (num_leaves_ + num_nodes_ / 2) * static_cast<std::size_t>(num_inputs) * sizeof(double) +
           count() * sizeof(std::uint32_t);
  }

  /// @brief The tree's prediction for (s, a), smoothed with constant `smoothing` (see
  /// M5TreeConfig::smoothing); 0 for an empty tree. O(depth), no allocation.
  [[nodiscard]] double predict(const State& s, Action a, double smoothing) const {
    const Node* n = root_.get();
    if (n == nullptr) {
      return 0.0;
    }
    const auto nf = static_cast<std::int32_t>(s.size());
    std::array<const Node*, kMaxCheckpointDepth + 1> path{};
    std::size_t depth = 0;
    path[0] = n;
    while (!n->is_leaf()) {
      const double x = n->feature < nf ? s[n->feature] : (n->feature - nf == a ? 1.0 : 0.0);
      n = x <= n->threshold ? n->left.get() : n->right.get();
      path[++depth] = n;
    }
    double v = evaluate(*n, s, a);
    if (smoothing > 0.0) {
      for (std::size_t i = depth; i > 0; --i) {
        const Node& parent = *path[i - 1];
        if (parent.has_model) {
          const double c = path[i]->count;
          v = (c * v + smoothing * evaluate(parent, s, a)) / (c + smoothing);
        }
      }
    }
    return v;
  }

  /// @brief The deepest tree a checkpoint (or any config) may build.
  static constexpr int kMaxCheckpointDepth = 512;

  /// @brief Learns the instances `new_ids` (rows of ctx.store, ids above every id held).
  /// @return true iff the tree was rebuilt (its predictions may have changed).
  bool update(const Context& ctx, std::span<const std::uint32_t> new_ids) {
    if (new_ids.empty()) {
      return false;
    }
    bool rebuild = !root_;
    for (std::uint32_t id : new_ids) {
      if (rebuild) {
        break;
      }
      const double miss = std::abs(predict_row(ctx, id) - ctx.store->target(id, ctx.target));
      rebuild = !(miss <= ctx.config->tolerance);
    }
    auto ids = std::make_shared<std::vector<std::uint32_t>>();
    ids->reserve(count() + new_ids.size());
    if (ids_) {
      ids->assign(ids_->begin(), ids_->end());
    }
    ids->insert(ids->end(), new_ids.begin(), new_ids.end());
    ids_ = std::move(ids);
    if (rebuild) {
      built_rng_ = std::make_shared<const Rng>(rng_);
      built_count_ = ids_->size();
      rebuild_all(ctx);
    }
    return rebuild;
  }

  /// @brief Writes the instance ids, the number the last build used, the generator before that
  /// build and the generator now (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.size(count());
    if (ids_) {
      for (std::uint32_t id : *ids_) {
        w.u32(id);
      }
    }
    w.size(built_count_);
    write_rng(w, built_rng_ ? *built_rng_ : rng_);
    write_rng(w, rng_);
    w.u64(builds_);
  }

  /// @brief Replaces this tree with what save() wrote and rebuilds its nodes from it: ids must
  /// increase and lie in [store.first_id(), store.end_id()).
  /// @throws CheckpointError on any inconsistency; then this tree is unchanged.
  void load(BinaryReader& r, const Context& ctx) {
    const std::uint64_t n = r.u64("M5 tree instances");
    const std::uint64_t held = ctx.store->size();
    if (n > held) {
      r.fail("M5 tree instances are " + std::to_string(n) + ", more than the " +
             std::to_string(held) + " experiences held");
    }
    auto ids = std::make_shared<std::vector<std::uint32_t>>();
    ids->reserve(static_cast<std::size_t>(n));
    for (std::uint64_t i = 0; i < n; ++i) {
      const std::uint32_t id = r.u32("M5 tree instance id");
      const std::uint32_t lo = ids->empty() ? ctx.store->first_id() : ids->back() + 1;
      if (id < lo || id >= ctx.store->end_id()) {
        r.fail("M5 tree instance id " + std::to_string(id) + " is outside [" + std::to_string(lo) +
               ", " + std::to_string(ctx.store->end_id()) + ")");
      }
      ids->push_back(id);
    }
    const std::uint64_t built = r.u64("M5 tree built count");
    if (built > n || (built == 0) != (n == 0)) {
      r.fail("M5 tree built count is " + std::to_string(built) + ", expected 1 to the " +
             std::to_string(n) + " instances (0 for none)");
    }
    M5Tree fresh;
    fresh.built_rng_ =
        std::make_shared<const Rng>(read_rng(r, "M5 tree generator before its build"));
    fresh.rng_ = read_rng(r, "M5 tree generator");
    const std::uint64_t r_builds = r.u64("M5 tree builds");
    fresh.builds_ = r_builds;
    if (n > 0) {
      fresh.ids_ = std::move(ids);
      fresh.built_count_ = static_cast<std::size_t>(built);
      const Rng after = fresh.rng_;
      fresh.rng_ = *fresh.built_rng_;
      fresh.rebuild_all(ctx);
      fresh.rng_ = after;
      fresh.builds_ = r_builds;
    }
    *this = std::move(fresh);
  }

 private:
  using NodePtr = std::shared_ptr<const Node>;

  // A leaf's or node's linear model at (s, a).
  static double evaluate(const Node& n, const State& s, Action a) {
    double v = n.constant;
    if (!n.coef.empty()) {
      const auto nf = s.size();
      for (State::Index f = 0; f < nf; ++f) {
        v += n.coef[static_cast<std::size_t>(f)] * s[f];
      }
      v += n.coef[static_cast<std::size_t>(nf + a)];
    }
    return v;
  }

  // Input j of row id: a state feature, or the indicator of action j - num_features.
  static double input(const Context& ctx, std::uint32_t id, int j) {
    return j < ctx.num_features ? ctx.store->feature(id, j)
                                : (ctx.store->action(id) == j - ctx.num_features ? 1.0 : 0.0);
  }

  // The unsmoothed prediction of `node`'s subtree for row id.
  static double predict_row(const Node* n, const Context& ctx, std::uint32_t id) {
    while (!n->is_leaf()) {
      n = input(ctx, id, n->feature) <= n->threshold ? n->left.get() : n->right.get();
    }
    double v = n->constant;
    if (!n->coef.empty()) {
      for (int j = 0; j < ctx.num_features; ++j) {
        v += n->coef[static_cast<std::size_t>(j)] * ctx.store->feature(id, j);
      }
      v += n->coef[static_cast<std::size_t>(ctx.num_features) +
                   static_cast<std::size_t>(ctx.store->action(id))];
    }
    return v;
  }

  [[nodiscard]] double predict_row(const Context& ctx, std::uint32_t id) const {
    return predict_row(root_.get(), ctx, id);
  }

  void rebuild_all(const Context& ctx) {
    num_nodes_ = 0;
    num_leaves_ = 0;
    num_linear_leaves_ = 0;
    ++builds_;
    std::vector<std::uint32_t> ids(ids_->begin(),
                                   ids_->begin() + static_cast<std::ptrdiff_t>(built_count_));
    root_ = build(ids, 0, ctx);
  }

  NodePtr constant_leaf(double value, std::uint32_t count) {
    auto leaf = std::make_shared<Node>();
    leaf->constant = value;
    leaf->count = count;
    ++num_nodes_;
    ++num_leaves_;
    return leaf;
  }

  NodePtr build(std::vector<std::uint32_t>& ids, int depth, const Context& ctx) {
    const auto n = static_cast<std::uint32_t>(ids.size());
    const M5TreeConfig& cfg = *ctx.config;
    const double y0 = ctx.store->target(ids[0], ctx.target);
    double sum = 0.0;
    double sq = 0.0;
    bool all_same = true;
    for (std::uint32_t id : ids) {
      const double y = ctx.store->target(id, ctx.target);
      all_same = all_same && y == y0;
      sum += y;
      sq += y * y;
    }
    if (all_same) {
      return constant_leaf(y0, n);
    }
    const double mean = sum / n;
    if (depth >= std::min(cfg.max_depth, kMaxCheckpointDepth)) {
      return constant_leaf(mean, n);
    }
    const double sd = sd_of(sum, sq, n);
    // Best split: the largest SDR over the candidates not dropped (ties: the first found).
    double best_sdr = -1.0;
    int best_dim = -1;
    double best_val = 0.0;
    const int p = ctx.num_features + ctx.num_actions;
    std::vector<std::pair<double, double>> xy(n);
    for (int j = 0; j < p; ++j) {
      for (std::uint32_t i = 0; i < n; ++i) {
        xy[i] = {input(ctx, ids[i], j), ctx.store->target(ids[i], ctx.target)};
      }
      std::sort(xy.begin(), xy.end());
      double ls = 0.0;
      double lq = 0.0;
      for (std::uint32_t i = 0; i + 1 < n; ++i) {
        ls += xy[i].second;
        lq += xy[i].second * xy[i].second;
        if (xy[i + 1].first == xy[i].first) {
          continue;  // not the last instance of this value
        }
        if (bernoulli(rng_, cfg.split_drop_fraction)) {
          continue;
        }
        const std::uint32_t nl = i + 1;
        const std::uint32_t nr = n - nl;
        const double sdr = sd - (nl * sd_of(ls, lq, nl) + nr * sd_of(sum - ls, sq - lq, nr)) / n;
        if (sdr > best_sdr) {
          best_sdr = sdr;
          best_dim = j;
          best_val = xy[i].first;
        }
      }
    }
    if (best_dim < 0 || best_sdr < cfg.min_sdr) {
      return constant_leaf(mean, n);
    }
    std::vector<std::uint32_t> left;
    std::vector<std::uint32_t> right;
    for (std::uint32_t id : ids) {
      (input(ctx, id, best_dim) <= best_val ? left : right).push_back(id);
    }
    auto node = std::make_shared<Node>();
    node->feature = best_dim;
    node->threshold = best_val;
    node->count = n;
    const std::size_t nodes_before = num_nodes_;
    const std::size_t leaves_before = num_leaves_;
    const std::size_t linear_before = num_linear_leaves_;
    node->left = build(left, depth + 1, ctx);
    node->right = build(right, depth + 1, ctx);
    ++num_nodes_;
    if (n < 3) {
      return node;
    }
    // Pruning: the subtree's error against one linear model's, each with its penalty.
    double tree_err = 0.0;
    for (std::uint32_t id : ids) {
      tree_err += std::abs(predict_row(node.get(), ctx, id) - ctx.store->target(id, ctx.target));
    }
    tree_err /= n;
    std::vector<bool> used(static_cast<std::size_t>(p), false);
    inputs_used(*node, used);
    const auto v_tree = static_cast<double>(std::count(used.begin(), used.end(), true));
    int rank = 0;
    double lm_err = 0.0;
    if (!fit(ids, ctx, *node, rank, lm_err)) {
      return node;
    }
    const double tree_est = tree_err * penalty(n, v_tree);
    const double lm_est = lm_err / n * penalty(n, rank);
    if (lm_est < tree_est + 0.1 * cfg.min_sdr) {
      num_nodes_ = nodes_before + 1;
      num_leaves_ = leaves_before + 1;
      num_linear_leaves_ = linear_before + 1;
      node->feature = -1;
      node->left.reset();
      node->right.reset();
      node->has_model = false;
      return node;
    }
    node->has_model = true;
    return node;
  }

  // (n + v) / (n - v), the denominator at least 1 or else 0.5.
  static double penalty(double n, double v) {
    double denom = n - v;
    if (denom < 1.0) {
      denom = 0.5;
    }
    return (n + v) / denom;
  }

  static double sd_of(double s, double q, double n) {
    const double mean = s / n;
    return std::sqrt(std::max(0.0, (q - s * mean) / n));
  }

  // The inputs the subtree's splits and linear leaves use.
  static void inputs_used(const Node& n, std::vector<bool>& used) {
    if (n.is_leaf()) {
      for (std::size_t j = 0; j < n.coef.size(); ++j) {
        if (n.coef[j] != 0.0) {
          used[j] = true;
        }
      }
      return;
    }
    used[static_cast<std::size_t>(n.feature)] = true;
    inputs_used(*n.left, used);
    inputs_used(*n.right, used);
  }

  // Least squares of the targets on the non-constant inputs, centred (the intercept from the
  // means); writes the model into `node`, its rank and its sum of absolute residuals. false if
  // every input is constant here.
  static bool fit(const std::vector<std::uint32_t>& ids,
                  const Context& ctx,
                  Node& node,
                  int& rank,
                  double& abs_err) {
    const int p = ctx.num_features + ctx.num_actions;
    const auto n = static_cast<Eigen::Index>(ids.size());
    std::vector<int> cols;
    for (int j = 0; j < p; ++j) {
      const double x0 = input(ctx, ids[0], j);
      for (std::uint32_t id : ids) {
        if (input(ctx, id, j) != x0) {
          cols.push_back(j);
          break;
        }
      }
    }
    if (cols.empty()) {
      return false;
    }
    const auto k = static_cast<Eigen::Index>(cols.size());
    Eigen::MatrixXd x(n, k);
    Eigen::VectorXd y(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const std::uint32_t id = ids[static_cast<std::size_t>(i)];
      for (Eigen::Index c = 0; c < k; ++c) {
        x(i, c) = input(ctx, id, cols[static_cast<std::size_t>(c)]);
      }
      y(i) = ctx.store->target(id, ctx.target);
    }
    const Eigen::RowVectorXd mx = x.colwise().mean();
    const double my = y.mean();
    const Eigen::MatrixXd xc = x.rowwise() - mx;
    const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(xc);
    const Eigen::VectorXd yc = y.array() - my;
    const Eigen::VectorXd beta = cod.solve(yc);
    if (!beta.allFinite()) {
      return false;
    }
    rank = static_cast<int>(cod.rank());
    node.coef.assign(static_cast<std::size_t>(p), 0.0);
    for (Eigen::Index c = 0; c < k; ++c) {
      node.coef[static_cast<std::size_t>(cols[static_cast<std::size_t>(c)])] = beta(c);
    }
    node.constant = my - mx.dot(beta);
    abs_err = ((x * beta).array() + node.constant - y.array()).abs().sum();
    return true;
  }

  NodePtr root_;
  std::shared_ptr<const std::vector<std::uint32_t>> ids_;  // every instance, increasing
  std::size_t built_count_ = 0;  // the first built_count_ of ids_ built the nodes
  Rng rng_;
  std::shared_ptr<const Rng> built_rng_;  // rng_ before the last build (shared by copies)
  std::size_t num_nodes_ = 0;
  std::size_t num_leaves_ = 0;
  std::size_t num_linear_leaves_ = 0;
  std::uint64_t builds_ = 0;
};

}  // namespace rtmba
