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

/// @brief Default growth factor after which a subtree is rebuilt from its instances (as
/// RegressionTree's rebuild_growth_factor).
inline constexpr double kDefaultM5RebuildGrowthFactor = 4.0;
/// @brief Default smallest subtree (instances) the growth rule rebuilds; leaves below this size
/// are rebuilt on every miss.
inline constexpr std::uint32_t kDefaultM5MinGrowthRebuild = 64;

/// @brief Settings of one M5Tree (the forest fills them in from its own config).
struct M5TreeConfig {
  /// @brief Fraction of candidate split points skipped at random at each node (featPct).
  double split_drop_fraction = kDefaultSplitDropFraction;
  /// @brief A split must reduce the targets' standard deviation by at least this (absolute,
  /// the reference's MIN_SDR); nodes where none does are constant leaves (their mean).
  double min_sdr = 0.0;
  /// @brief BUILD_ON_ERROR: a leaf that predicts a new instance more than this off is rebuilt
  /// (see M5Tree for when).
  double tolerance = 0.0;
  /// @brief Quinlan's smoothing constant k: on the way from the leaf to the root each node's
  /// prediction p becomes (n p + k q) / (n + k), n the instances below, q the parent's own
  /// linear model; 0 (the reference): the leaf's model alone.
  double smoothing = 0.0;
  /// @brief An internal node is rebuilt from its instances once it holds more than this factor
  /// times the instances it was built from.
  double rebuild_growth_factor = kDefaultM5RebuildGrowthFactor;
  /// @brief Leaves smaller than this are rebuilt on every miss; the growth rule only applies to
  /// subtrees of at least this many instances.
  std::uint32_t min_growth_rebuild = kDefaultM5MinGrowthRebuild;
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
/// instances, a least-squares linear model over every non-constant input (intercept included)
/// replaces the subtree when its mean absolute error times (n + v_lm) / (n - v_lm) is below the
/// subtree's times (n + v_t) / (n - v_t) plus min_sdr / 10 (v_lm: the model's rank; v_t: the
/// inputs the subtree uses; a denominator below 1 counts as 0.5). A subtree kept keeps the node's
/// linear model for smoothing. The least squares come from the sufficient statistics of the
/// instances (sums of x, y, x x^T and x y, taken about the first instance): the normal equations
/// of the standardized inputs, solved with a complete orthogonal decomposition whose rank
/// threshold is 1e-10 of the unit diagonal, so collinear inputs such as the action indicators
/// get the minimum-norm solution.
///
/// Updates are incremental (docs/reference.md#m5-model-trees): each new instance goes down to the
/// leaf it reaches. A leaf that predicts all its new instances within `tolerance`, or that
/// misses one but holds at least `min_growth_rebuild` instances and fewer than twice the ones it
/// was built from, adds them to its statistics and refits its model (a constant leaf: its mean)
/// in O(p^2) per instance plus one O(p^3) solve; any other leaf that misses is rebuilt from its
/// instances (the reference's BUILD_ON_ERROR, per leaf instead of the whole tree). An internal
/// node that holds more than `rebuild_growth_factor` times the instances it was built from (and
/// at least `min_growth_rebuild`) is rebuilt whole, which re-chooses splits made on little data
/// and refreshes the internal models smoothing uses. Each instance takes part in O(log n)
/// rebuilds. A subtree's rebuild sees its instances in increasing id order, as a batch build
/// does, so a leaf reached by the same splits holding the same instances has the same model
/// bit for bit whichever way it was grown. Nodes are immutable and shared: an update copies the
/// nodes on the paths it takes, and copying a tree copies a pointer and its generator. A
/// checkpoint holds the nodes (docs/checkpoints.md).
///
/// @par Thread safety
/// Thread-compatible: const members may run concurrently.
class M5Tree {
 public:
  /// @brief A leaf's sufficient statistics, taken about its first instance's inputs and target.
  struct LeafStats {
    Eigen::VectorXd shift;  ///< the first instance's inputs
    double shift_y = 0.0;   ///< its target
    Eigen::VectorXd sx;     ///< sum of (x - shift)
    double sy = 0.0;        ///< sum of (y - shift_y)
    Eigen::MatrixXd sxx;    ///< sum of (x - shift)(x - shift)^T
    Eigen::VectorXd sxy;    ///< sum of (x - shift)(y - shift_y)
    Eigen::VectorXd lo;     ///< smallest input values
    Eigen::VectorXd hi;     ///< largest input values
    std::uint32_t n = 0;    ///< instances
  };

  /// @brief An immutable node. Leaves have `feature < 0`.
  struct Node {
    std::shared_ptr<const Node> left;   ///< instances passing the test
    std::shared_ptr<const Node> right;  ///< the others
    double threshold = 0.0;             ///< `x_feature <= threshold`
    std::int32_t feature = -1;          ///< the tested input (>= num_features: an action's)
    std::uint32_t count = 0;            ///< instances in the subtree
    std::uint32_t built_count = 0;      ///< instances when the subtree was last (re)built
    bool has_model = false;             ///< internal node: a linear model for smoothing
    double constant = 0.0;              ///< the linear model's intercept
    std::vector<double> coef;           ///< its coefficients (one per input; empty: constant)
    std::shared_ptr<const std::vector<std::uint32_t>> ids;  ///< leaf: instances, increasing
    std::shared_ptr<const LeafStats> stats;                 ///< leaf: their statistics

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
  [[nodiscard]] std::size_t count() const { return root_ ? root_->count : 0; }

  /// @brief The number of nodes (internal and leaves).
  [[nodiscard]] std::size_t num_nodes() const { return num_nodes_; }

  /// @brief The number of leaves.
  [[nodiscard]] std::size_t num_leaves() const { return num_leaves_; }

  /// @brief The number of leaves with a non-constant linear model.
  [[nodiscard]] std::size_t num_linear_leaves() const { return num_linear_leaves_; }

  /// @brief The number of subtree (re)builds so far (the first build included).
  [[nodiscard]] std::uint64_t builds() const { return builds_; }

  /// @brief The root (nullptr while empty).
  [[nodiscard]] const Node* root() const { return root_.get(); }

  /// @brief An estimate of the bytes the nodes, their statistics and instance lists use.
  [[nodiscard]] std::size_t bytes(int num_inputs) const {
    const auto p = static_cast<std::size_t>(num_inputs);
    return num_nodes_ * (sizeof(Node) + 32) + (num_leaves_ + num_nodes_ / 2) * p * sizeof(double) +
           num_leaves_ * (sizeof(LeafStats) + 64 + (p * p + 5 * p) * sizeof(double)) +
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

  /// @brief Learns the instances `new_ids` (rows of ctx.store, increasing, above every id held).
  /// @return true iff the tree's predictions may have changed.
  bool update(const Context& ctx, std::span<const std::uint32_t> new_ids) {
    if (new_ids.empty()) {
      return false;
    }
    std::vector<std::uint32_t> ids(new_ids.begin(), new_ids.end());
    if (!root_) {
      root_ = build_counted(std::move(ids), 0, ctx);
      return true;
    }
    bool changed = false;
    root_ = update_node(root_, std::move(ids), 0, ctx, changed);
    return changed;
  }

  /// @brief Writes the generator, the number of builds and the nodes in pre-order
  /// (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    write_rng(w, rng_);
    w.u64(builds_);
    w.u8(root_ ? 1 : 0);
    if (root_) {
      save_node(w, *root_);
    }
  }

  /// @brief Replaces this tree with what save() wrote (the layout of the reader's format
  /// version; version 3 and older held the instances and the generator of the last whole-tree
  /// build, which rebuilds that tree and then learns the later instances).
  /// @throws CheckpointError on any inconsistency; then this tree is unchanged.
  void load(BinaryReader& r, const Context& ctx) {
    if (r.format_version() != 0 && r.format_version() < 4) {
      load_v3(r, ctx);
      return;
    }
    M5Tree fresh;
    fresh.rng_ = read_rng(r, "M5 tree generator");
    fresh.builds_ = r.u64("M5 tree builds");
    if (r.u8("M5 tree has a root") != 0) {
      std::vector<bool> seen(ctx.store->size(), false);
      fresh.root_ = fresh.load_node(r, ctx, 0, seen);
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

  // The linear model of node n (leaf or internal) at row id.
  static double evaluate_row(const Node& n, const Context& ctx, std::uint32_t id) {
    double v = n.constant;
    if (!n.coef.empty()) {
      for (int j = 0; j < ctx.num_features; ++j) {
        v += n.coef[static_cast<std::size_t>(j)] * ctx.store->feature(id, j);
      }
      v += n.coef[static_cast<std::size_t>(ctx.num_features) +
                  static_cast<std::size_t>(ctx.store->action(id))];
    }
    return v;
  }

  // The unsmoothed prediction of `node`'s subtree for row id.
  static double predict_row(const Node* n, const Context& ctx, std::uint32_t id) {
    while (!n->is_leaf()) {
      n = input(ctx, id, n->feature) <= n->threshold ? n->left.get() : n->right.get();
    }
    return evaluate_row(*n, ctx, id);
  }

  // Node, leaf and linear-leaf counts of a subtree, added (sign +1) or removed (-1).
  void tally(const Node& n, int sign) {
    const auto add = [sign](std::size_t& c) { c = sign > 0 ? c + 1 : c - 1; };
    add(num_nodes_);
    if (n.is_leaf()) {
      add(num_leaves_);
      if (!n.coef.empty()) {
        add(num_linear_leaves_);
      }
      return;
    }
    tally(*n.left, sign);
    tally(*n.right, sign);
  }

  // The instances of a subtree, increasing.
  static void collect(const Node& n, std::vector<std::uint32_t>& out) {
    if (n.is_leaf()) {
      out.insert(out.end(), n.ids->begin(), n.ids->end());
      return;
    }
    collect(*n.left, out);
    collect(*n.right, out);
  }

  // Builds a subtree from `ids` (increasing), counting the build.
  NodePtr build_counted(std::vector<std::uint32_t> ids, int depth, const Context& ctx) {
    ++builds_;
    return build(ids, depth, ctx);
  }

  // Replaces subtree `node` by one built from its instances and `extra` (all above them).
  NodePtr rebuild(const Node& node,
                  std::vector<std::uint32_t> extra,
                  int depth,
                  const Context& ctx) {
    std::vector<std::uint32_t> all;
    all.reserve(node.count + extra.size());
    collect(node, all);
    std::sort(all.begin(), all.end());
    all.insert(all.end(), extra.begin(), extra.end());
    tally(node, -1);
    return build_counted(std::move(all), depth, ctx);
  }

  NodePtr update_node(const NodePtr& node,
                      std::vector<std::uint32_t> ids,
                      int depth,
                      const Context& ctx,
                      bool& changed) {
    const M5TreeConfig& cfg = *ctx.config;
    const auto new_count = static_cast<std::uint32_t>(node->count + ids.size());
    if (node->is_leaf()) {
      bool miss = false;
      for (std::uint32_t id : ids) {
        const double err =
            std::abs(evaluate_row(*node, ctx, id) - ctx.store->target(id, ctx.target));
        if (!(err <= cfg.tolerance)) {
          miss = true;
          break;
        }
      }
      if (miss && (new_count < cfg.min_growth_rebuild ||
                   new_count >= 2 * static_cast<std::uint64_t>(node->built_count))) {
        changed = true;
        return rebuild(*node, std::move(ids), depth, ctx);
      }
      auto leaf = std::make_shared<Node>(*node);
      auto all = std::make_shared<std::vector<std::uint32_t>>();
      all->reserve(new_count);
      all->assign(node->ids->begin(), node->ids->end());
      all->insert(all->end(), ids.begin(), ids.end());
      auto st = std::make_shared<LeafStats>(*node->stats);
      bool same = true;
      for (std::uint32_t id : ids) {
        add_instance(*st, ctx, id);
        same = same && ctx.store->target(id, ctx.target) == node->constant;
      }
      leaf->ids = std::move(all);
      leaf->count = new_count;
      if (!node->coef.empty()) {
        int rank = 0;
        if (!fit_stats(*st, ctx, *leaf, rank)) {
          leaf->coef.clear();
          leaf->constant = st->shift_y + st->sy / st->n;
          --num_linear_leaves_;
        }
        changed = true;
      } else if (!same) {
        leaf->constant = st->shift_y + st->sy / st->n;
        changed = true;
      }
      leaf->stats = std::move(st);
      return leaf;
    }
    if (cfg.rebuild_growth_factor > 0.0 && new_count >= cfg.min_growth_rebuild &&
        static_cast<double>(new_count) > cfg.rebuild_growth_factor * node->built_count) {
      changed = true;
      return rebuild(*node, std::move(ids), depth, ctx);
    }
    std::vector<std::uint32_t> left;
    std::vector<std::uint32_t> right;
    for (std::uint32_t id : ids) {
      (input(ctx, id, node->feature) <= node->threshold ? left : right).push_back(id);
    }
    auto copy = std::make_shared<Node>(*node);
    copy->count = new_count;
    if (!left.empty()) {
      copy->left = update_node(node->left, std::move(left), depth + 1, ctx, changed);
    }
    if (!right.empty()) {
      copy->right = update_node(node->right, std::move(right), depth + 1, ctx, changed);
    }
    return copy;
  }

  static std::shared_ptr<LeafStats> make_stats(const std::vector<std::uint32_t>& ids,
                                               const Context& ctx) {
    const int p = ctx.num_features + ctx.num_actions;
    auto st = std::make_shared<LeafStats>();
    st->shift.resize(p);
    for (int j = 0; j < p; ++j) {
      st->shift(j) = input(ctx, ids[0], j);
    }
    st->shift_y = ctx.store->target(ids[0], ctx.target);
    st->sx = Eigen::VectorXd::Zero(p);
    st->sxx = Eigen::MatrixXd::Zero(p, p);
    st->sxy = Eigen::VectorXd::Zero(p);
    st->lo = st->shift;
    st->hi = st->shift;
    for (std::uint32_t id : ids) {
      add_instance(*st, ctx, id);
    }
    return st;
  }

  // Adds row id to the statistics (O(p^2)).
  static void add_instance(LeafStats& st, const Context& ctx, std::uint32_t id) {
    const auto p = st.shift.size();
    Eigen::VectorXd x(p);
    for (Eigen::Index j = 0; j < p; ++j) {
      const double v = input(ctx, id, static_cast<int>(j));
      st.lo(j) = std::min(st.lo(j), v);
      st.hi(j) = std::max(st.hi(j), v);
      x(j) = v - st.shift(j);
    }
    const double y = ctx.store->target(id, ctx.target) - st.shift_y;
    st.sx += x;
    st.sy += y;
    st.sxx.selfadjointView<Eigen::Lower>().rankUpdate(x);
    st.sxy += x * y;
    ++st.n;
  }

  // A constant leaf of `ids`: `value` if given (all targets equal), else their mean from the
  // statistics (as a refit computes it).
  NodePtr constant_leaf(const double* value, std::vector<std::uint32_t>& ids, const Context& ctx) {
    auto leaf = std::make_shared<Node>();
    leaf->count = static_cast<std::uint32_t>(ids.size());
    leaf->built_count = leaf->count;
    leaf->stats = make_stats(ids, ctx);
    leaf->constant =
        value != nullptr ? *value : leaf->stats->shift_y + leaf->stats->sy / leaf->stats->n;
    leaf->ids = std::make_shared<const std::vector<std::uint32_t>>(std::move(ids));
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
      return constant_leaf(&y0, ids, ctx);
    }
    if (depth >= std::min(cfg.max_depth, kMaxCheckpointDepth)) {
      return constant_leaf(nullptr, ids, ctx);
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
      return constant_leaf(nullptr, ids, ctx);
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
    node->built_count = n;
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
    auto st = make_stats(ids, ctx);
    if (!fit_stats(*st, ctx, *node, rank)) {
      return node;
    }
    double lm_err = 0.0;
    for (std::uint32_t id : ids) {
      lm_err += std::abs(evaluate_row(*node, ctx, id) - ctx.store->target(id, ctx.target));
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
      node->stats = std::move(st);
      node->ids = std::make_shared<const std::vector<std::uint32_t>>(std::move(ids));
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

  // Least squares of the targets on the inputs that vary (lo < hi), from the statistics: the
  // centred normal equations of the standardized inputs, solved by a complete orthogonal
  // decomposition (rank threshold 1e-10 of the unit diagonal: collinear inputs get the
  // minimum-norm solution); writes the model into `node` and its rank. false if every input is
  // constant here or the solution is not finite.
  static bool fit_stats(const LeafStats& st, const Context& ctx, Node& node, int& rank) {
    const int p = ctx.num_features + ctx.num_actions;
    std::vector<Eigen::Index> cols;
    for (Eigen::Index j = 0; j < p; ++j) {
      if (st.lo(j) < st.hi(j)) {
        cols.push_back(j);
      }
    }
    if (cols.empty()) {
      return false;
    }
    const auto k = static_cast<Eigen::Index>(cols.size());
    const double n = st.n;
    Eigen::VectorXd mx(k);
    for (Eigen::Index c = 0; c < k; ++c) {
      mx(c) = st.sx(cols[static_cast<std::size_t>(c)]) / n;
    }
    const double my = st.sy / n;
    Eigen::MatrixXd cov(k, k);
    Eigen::VectorXd cxy(k);
    Eigen::VectorXd scale(k);
    for (Eigen::Index a = 0; a < k; ++a) {
      const Eigen::Index ja = cols[static_cast<std::size_t>(a)];
      for (Eigen::Index b = 0; b <= a; ++b) {
        const Eigen::Index jb = cols[static_cast<std::size_t>(b)];
        cov(a, b) = st.sxx(ja, jb) / n - mx(a) * mx(b);  // sxx holds its lower triangle
        cov(b, a) = cov(a, b);
      }
      cxy(a) = st.sxy(ja) / n - mx(a) * my;
      scale(a) = cov(a, a) > 0.0 ? std::sqrt(cov(a, a)) : 1.0;
    }
    for (Eigen::Index a = 0; a < k; ++a) {
      for (Eigen::Index b = 0; b < k; ++b) {
        cov(a, b) /= scale(a) * scale(b);
      }
      cxy(a) /= scale(a);
    }
    Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(k, k);
    cod.setThreshold(1e-10);
    cod.compute(cov);
    const Eigen::VectorXd beta = cod.solve(cxy).cwiseQuotient(scale);
    if (!beta.allFinite()) {
      return false;
    }
    rank = static_cast<int>(cod.rank());
    node.coef.assign(static_cast<std::size_t>(p), 0.0);
    double c0 = st.shift_y + my;
    for (Eigen::Index c = 0; c < k; ++c) {
      const Eigen::Index j = cols[static_cast<std::size_t>(c)];
      node.coef[static_cast<std::size_t>(j)] = beta(c);
      c0 -= beta(c) * (st.shift(j) + mx(c));
    }
    node.constant = c0;
    return true;
  }

  void save_node(BinaryWriter& w, const Node& n) const {
    w.u8(n.is_leaf() ? 0 : 1);
    w.u32(n.count);
    w.u32(n.built_count);
    if (n.is_leaf()) {
      for (std::uint32_t id : *n.ids) {
        w.u32(id);
      }
    } else {
      w.i32(n.feature);
      w.f64(n.threshold);
      w.u8(n.has_model ? 1 : 0);
    }
    w.size(n.coef.size());
    w.f64(n.constant);
    for (double c : n.coef) {
      w.f64(c);
    }
    if (!n.is_leaf()) {
      save_node(w, *n.left);
      save_node(w, *n.right);
    }
  }

  NodePtr load_node(BinaryReader& r, const Context& ctx, int depth, std::vector<bool>& seen) {
    if (depth > kMaxCheckpointDepth) {
      r.fail("M5 tree is deeper than " + std::to_string(kMaxCheckpointDepth));
    }
    const int p = ctx.num_features + ctx.num_actions;
    const std::uint8_t kind = r.u8("M5 node kind");
    if (kind > 1) {
      r.fail("M5 node kind is " + std::to_string(kind) + ", expected 0 (leaf) or 1");
    }
    auto node = std::make_shared<Node>();
    node->count = r.u32("M5 node instances");
    node->built_count = r.u32("M5 node built instances");
    if (node->count == 0 || node->count > seen.size() || node->built_count == 0 ||
        node->built_count > node->count) {
      r.fail("M5 node has " + std::to_string(node->count) + " instances (built from " +
             std::to_string(node->built_count) + "), expected 1 to the " +
             std::to_string(seen.size()) + " experiences held, built from 1 to all of them");
    }
    if (kind == 0) {
      auto ids = std::make_shared<std::vector<std::uint32_t>>();
      ids->reserve(node->count);
      for (std::uint32_t i = 0; i < node->count; ++i) {
        const std::uint32_t id = r.u32("M5 leaf instance id");
        const std::uint32_t lo = ids->empty() ? ctx.store->first_id() : ids->back() + 1;
        if (id < lo || id >= ctx.store->end_id() || seen[id - ctx.store->first_id()]) {
          r.fail("M5 leaf instance id " + std::to_string(id) + " is outside [" +
                 std::to_string(lo) + ", " + std::to_string(ctx.store->end_id()) +
                 ") or in another leaf");
        }
        seen[id - ctx.store->first_id()] = true;
        ids->push_back(id);
      }
      node->stats = make_stats(*ids, ctx);
      node->ids = std::move(ids);
    } else {
      node->feature = r.i32_in("M5 node input", 0, p - 1);
      node->threshold = r.f64("M5 node threshold");
      node->has_model = r.u8("M5 node has a model") != 0;
      if (!std::isfinite(node->threshold)) {
        r.fail("M5 node threshold is not finite");
      }
    }
    const std::uint64_t nc = r.u64("M5 node coefficients");
    if (nc != 0 && nc != static_cast<std::uint64_t>(p)) {
      r.fail("M5 node has " + std::to_string(nc) + " coefficients, expected 0 or " +
             std::to_string(p));
    }
    node->constant = r.f64("M5 node constant");
    node->coef.resize(static_cast<std::size_t>(nc));
    for (double& c : node->coef) {
      c = r.f64("M5 node coefficient");
    }
    if (!std::isfinite(node->constant) || !std::all_of(node->coef.begin(), node->coef.end(),
                                                       [](double c) { return std::isfinite(c); })) {
      r.fail("M5 node has a non-finite linear model");
    }
    ++num_nodes_;
    if (kind == 0) {
      ++num_leaves_;
      num_linear_leaves_ += node->coef.empty() ? 0U : 1U;
      return node;
    }
    node->left = load_node(r, ctx, depth + 1, seen);
    node->right = load_node(r, ctx, depth + 1, seen);
    if (node->left->count + static_cast<std::uint64_t>(node->right->count) != node->count) {
      r.fail("M5 node has " + std::to_string(node->count) + " instances, its children " +
             std::to_string(node->left->count) + " and " + std::to_string(node->right->count));
    }
    return node;
  }

  // Format version 3 and older: the instance ids, the number the last whole-tree build used,
  // the generator before that build and after it, the builds.
  void load_v3(BinaryReader& r, const Context& ctx) {
    const std::uint64_t n = r.u64("M5 tree instances");
    const std::uint64_t held = ctx.store->size();
    if (n > held) {
      r.fail("M5 tree instances are " + std::to_string(n) + ", more than the " +
             std::to_string(held) + " experiences held");
    }
    std::vector<std::uint32_t> ids;
    ids.reserve(static_cast<std::size_t>(n));
    for (std::uint64_t i = 0; i < n; ++i) {
      const std::uint32_t id = r.u32("M5 tree instance id");
      const std::uint32_t lo = ids.empty() ? ctx.store->first_id() : ids.back() + 1;
      if (id < lo || id >= ctx.store->end_id()) {
        r.fail("M5 tree instance id " + std::to_string(id) + " is outside [" + std::to_string(lo) +
               ", " + std::to_string(ctx.store->end_id()) + ")");
      }
      ids.push_back(id);
    }
    const std::uint64_t built = r.u64("M5 tree built count");
    if (built > n || (built == 0) != (n == 0)) {
      r.fail("M5 tree built count is " + std::to_string(built) + ", expected 1 to the " +
             std::to_string(n) + " instances (0 for none)");
    }
    M5Tree fresh;
    fresh.rng_ = read_rng(r, "M5 tree generator before its build");
    const Rng after = read_rng(r, "M5 tree generator");
    const std::uint64_t r_builds = r.u64("M5 tree builds");
    if (n > 0) {
      std::vector<std::uint32_t> first(ids.begin(),
                                       ids.begin() + static_cast<std::ptrdiff_t>(built));
      fresh.root_ = fresh.build(first, 0, ctx);
      fresh.rng_ = after;
      if (built < n) {
        bool changed = false;
        fresh.root_ = fresh.update_node(
            fresh.root_,
            std::vector<std::uint32_t>(ids.begin() + static_cast<std::ptrdiff_t>(built), ids.end()),
            0, ctx, changed);
      }
    }
    if (n == 0) {
      fresh.rng_ = after;
    }
    fresh.builds_ = r_builds;
    *this = std::move(fresh);
  }

  NodePtr root_;  // nullptr while empty
  Rng rng_;
  std::size_t num_nodes_ = 0;
  std::size_t num_leaves_ = 0;
  std::size_t num_linear_leaves_ = 0;
  std::uint64_t builds_ = 0;
};

}  // namespace rtmba
