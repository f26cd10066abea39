// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief RegressionTree: one tree of the TEXPLORE-style random forest
/// (docs/reference.md#classification-tree), built from shared immutable nodes so that copying a
/// tree copies one pointer; and SampleStore, the append-only experience table the trees of a forest
/// index into.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/random.hpp>

namespace rtmba {

/// @brief Default fraction of candidate split points dropped at random at each node (the
/// reference's featPct, docs/reference.md#classification-tree).
inline constexpr double kDefaultSplitDropFraction = 0.2;
/// @brief Default leaf rebuild trigger: a leaf is rebuilt when fewer than this fraction of its
/// stored targets equal a new target (the reference's BUILD_ON_ERROR rule,
/// docs/reference.md#classification-tree).
inline constexpr double kDefaultContradictionThreshold = 0.75;
/// @brief Default minimum relative variance reduction of a split (the counterpart of the
/// reference's MIN_GAIN_RATIO = 1e-4).
inline constexpr double kDefaultMinRelativeGain = 1e-4;
/// @brief Default growth factor after which a whole subtree is rebuilt (0 disables it).
inline constexpr double kDefaultRebuildGrowthFactor = 4.0;
/// @brief Default smallest subtree (instances) the growth rule rebuilds.
inline constexpr std::uint32_t kDefaultMinGrowthRebuild = 64;
/// @brief Default depth limit (a guard against degenerate recursion; the reference has none).
inline constexpr int kDefaultMaxDepth = 64;

/// @brief Settings of one RegressionTree (the forest fills them in from its own config).
struct RegressionTreeConfig {
  /// @brief Fraction of candidate split points skipped at random at each node.
  double split_drop_fraction = kDefaultSplitDropFraction;
  /// @brief Absolute tolerance under which two target values are one value (merge and purity).
  double tolerance = 0.0;
  /// @brief A split must remove at least this fraction of the node's squared error.
  double min_relative_gain = kDefaultMinRelativeGain;
  /// @brief BUILD_ON_ERROR: rebuild a leaf when the fraction of its targets equal to a new one
  /// is below this.
  double contradiction_threshold = kDefaultContradictionThreshold;
  /// @brief Rebuild a whole subtree once it holds more than this factor times the instances it
  /// was built from (re-chooses upper splits that were picked on little data; amortized
  /// O(log n) rebuilds per instance). 0 turns the rule off, leaving only BUILD_ON_ERROR leaf
  /// rebuilds; measured on 2,000 random Mountain Car transitions learned 10 at a time, that
  /// drops the next-state accuracy from 99% to 85% of held-out transitions within one bin, and
  /// doubles the node count.
  double rebuild_growth_factor = kDefaultRebuildGrowthFactor;
  /// @brief The growth rule only applies to subtrees of at least this many instances.
  std::uint32_t min_growth_rebuild = kDefaultMinGrowthRebuild;
  /// @brief Nodes at this depth become leaves.
  int max_depth = kDefaultMaxDepth;
};

/// @brief A table of learning samples (inputs and one or more targets per row), appended at the
/// end and forgotten at the front, stored in fixed-size immutable chunks shared between copies.
///
/// A row holds `num_features` state features, the action, and `num_targets` targets. Rows are
/// named by ids that count every row ever appended: the rows held are [first_id(), end_id()).
/// forget_before() drops the oldest rows (and frees every chunk it empties) without renumbering
/// the others. Copying the store copies one pointer per chunk; appending copies at most the last,
/// partly filled chunk.
///
/// @par Thread safety
/// Thread-compatible.
class SampleStore {
 public:
  /// @brief Rows per chunk.
  static constexpr std::uint32_t kChunkRows = 256;

  /// @brief An empty store of rows with `num_features` features and `num_targets` targets.
  SampleStore(int num_features, int num_targets)
      : num_features_(num_features),
        stride_(static_cast<std::size_t>(num_features + 1 + num_targets)) {}

  /// @brief The number of rows held (end_id() - first_id()).
  [[nodiscard]] std::uint32_t size() const { return end_ - first_; }

  /// @brief The id of the oldest row held (the number of rows forgotten so far).
  [[nodiscard]] std::uint32_t first_id() const { return first_; }

  /// @brief The id the next appended row gets (the number of rows ever appended).
  [[nodiscard]] std::uint32_t end_id() const { return end_; }

  /// @brief The number of values in one row (features + action + targets).
  [[nodiscard]] std::size_t stride() const { return stride_; }

  /// @brief Feature `f` of row `id`.
  [[nodiscard]] double feature(std::uint32_t id, int f) const {
    return row(id)[static_cast<std::size_t>(f)];
  }

  /// @brief The action of row `id`.
  [[nodiscard]] Action action(std::uint32_t id) const {
    return static_cast<Action>(row(id)[static_cast<std::size_t>(num_features_)]);
  }

  /// @brief Target `k` of row `id`.
  [[nodiscard]] double target(std::uint32_t id, int k) const {
    return row(id)[static_cast<std::size_t>(num_features_ + 1 + k)];
  }

  /// @brief Appends rows given back to back (`rows.size()` must be a multiple of stride()).
  ///
  /// Chunks are immutable once published: a partly filled last chunk is copied, extended and
  /// replaced (copy-on-write), so a copy of the store never sees its rows change.
  void append(std::span<const double> rows) {
    const std::size_t chunk_values = kChunkRows * stride_;
    std::size_t pos = 0;
    while (pos < rows.size()) {
      std::shared_ptr<Chunk> c;
      if (!chunks_.empty() && chunks_.back()->data.size() < chunk_values) {
        c = std::make_shared<Chunk>(*chunks_.back());
        chunks_.pop_back();
      } else {
        c = std::make_shared<Chunk>();
      }
      c->data.reserve(chunk_values);
      const std::size_t n = std::min(chunk_values - c->data.size(), rows.size() - pos);
      c->data.insert(c->data.end(), rows.begin() + static_cast<std::ptrdiff_t>(pos),
                     rows.begin() + static_cast<std::ptrdiff_t>(pos + n));
      chunks_.push_back(std::move(c));
      pos += n;
    }
    end_ += static_cast<std::uint32_t>(rows.size() / stride_);
  }

  /// @brief Forgets the rows with ids below `id` (clamped to [first_id(), end_id()]); chunks
  /// holding only forgotten rows are released (a copy that shares them keeps them).
  void forget_before(std::uint32_t id) {
    first_ = std::clamp(id, first_, end_);
    std::size_t drop = 0;
    while (drop < chunks_.size() && base_ + kChunkRows <= first_) {
      base_ += kChunkRows;
      ++drop;
    }
    chunks_.erase(chunks_.begin(), chunks_.begin() + static_cast<std::ptrdiff_t>(drop));
  }

  /// @brief Writes the first and end ids, the stride and every row of the chunks held, from the
  /// first row of the oldest chunk (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.u64(first_);
    w.u64(end_);
    w.size(stride_);
    for (const auto& c : chunks_) {
      w.f64s(c->data);
    }
  }

  /// @brief Reads what save() wrote into a fresh store of this store's shape, with an end id of
  /// at most `limit` (values are not checked here: the owner checks them).
  /// @throws CheckpointError on another stride, ids out of order or above the limit, or
  /// truncation.
  [[nodiscard]] SampleStore loaded(BinaryReader& r, std::uint32_t limit) const {
    const std::uint64_t first = r.u64("sample first id");
    const std::uint64_t end = r.u64("sample end id");
    if (end > limit) {
      r.fail("sample end id is " + std::to_string(end) + ", more than the limit of " +
             std::to_string(limit));
    }
    if (first > end) {
      r.fail("sample first id is " + std::to_string(first) + ", expected at most the end id " +
             std::to_string(end));
    }
    r.expect_count("sample row stride", stride_);
    // The chunks held start at the chunk boundary at or below the first id.
    const std::uint64_t base = first - first % kChunkRows;
    const std::uint64_t n = end - base;
    if (n > r.remaining() / (stride_ * sizeof(double))) {
      r.fail("sample rows are " + std::to_string(n) + " rows of " +
             std::to_string(stride_ * sizeof(double)) + " bytes, but only " +
             std::to_string(r.remaining()) + " bytes remain");
    }
    SampleStore out(num_features_, static_cast<int>(stride_) - num_features_ - 1);
    out.base_ = static_cast<std::uint32_t>(base);
    out.first_ = out.base_;
    out.end_ = out.base_;
    std::vector<double> rows;
    std::uint64_t done = 0;
    while (done < n) {
      const std::uint64_t k = std::min<std::uint64_t>(kChunkRows, n - done);
      r.f64s("sample rows", static_cast<std::size_t>(k) * stride_, rows);
      out.append(rows);
      done += k;
    }
    out.first_ = static_cast<std::uint32_t>(first);
    return out;
  }

  /// @brief Bytes held by the chunks (capacity, shared or not).
  [[nodiscard]] std::size_t bytes() const {
    return chunks_.size() * (sizeof(Chunk) + kChunkRows * stride_ * sizeof(double));
  }

 private:
  struct Chunk {
    std::vector<double> data;
  };

  [[nodiscard]] const double* row(std::uint32_t id) const {
    const std::uint32_t local = id - base_;
    return chunks_[local / kChunkRows]->data.data() + (local % kChunkRows) * stride_;
  }

  std::vector<std::shared_ptr<const Chunk>> chunks_;  // chunks_[0] holds rows from id base_ on
  int num_features_ = 0;
  std::size_t stride_ = 1;
  std::uint32_t base_ = 0;   // id of the first row of chunks_[0] (a multiple of kChunkRows)
  std::uint32_t first_ = 0;  // id of the oldest row held
  std::uint32_t end_ = 0;    // id of the next row
};

/// @brief One regression tree over (state features, action) predicting one target's empirical
/// distribution: the building block of the TEXPLORE random forest (Hester & Stone, "TEXPLORE:
/// real-time sample-efficient reinforcement learning for robots", MLJ 2013; used by Hester,
/// Quinlan & Stone, ICRA 2012).
///
/// Splits are `x_f <= t` on a state feature or `a == k` on the action (the equivalent of the
/// reference's one-hot action inputs). The split of a node is the one that most reduces the sum
/// of squared target deviations (variance reduction, a regression criterion in place of the
/// reference's C4.5 gain ratio over distinct float classes), found by sorting the node's
/// instances once per feature and scanning prefix sums: O(n log n) per feature per node instead
/// of the reference's O(n^2). Each candidate split point is skipped with probability
/// `split_drop_fraction`. Nodes whose targets all lie within `tolerance` of each other, or where
/// no split removes `min_relative_gain` of the error, become leaves holding the empirical
/// distribution of their targets (values within `tolerance` merged).
///
/// Updates follow the reference's BUILD_ON_ERROR rule, once per batch: a new instance that agrees
/// with its leaf (at least `contradiction_threshold` of the leaf's targets equal it) is added to
/// the leaf's histogram; a contradicted leaf is rebuilt into a subtree from its instances plus
/// the new ones; and a subtree that has grown by `rebuild_growth_factor` since it was built is
/// rebuilt whole. Nodes are immutable and shared (`std::shared_ptr<const Node>`): an update
/// path-copies only what it touches, a copy of a tree shares all nodes with the original.
///
/// @par Thread safety
/// Thread-compatible: const members (leaf lookup) may run concurrently.
class RegressionTree {
 public:
  /// @brief One merged target value of a leaf and how many instances had it.
  struct ValueCount {
    double value = 0.0;
    std::uint32_t count = 0;
  };

  /// @brief A leaf's instances as a persistent list of immutable chunks, newest first. Chunk
  /// sizes decrease strictly towards the head (appending merges smaller chunks, like a binary
  /// counter), so a list of n ids has O(log n) chunks and adding k ids to a leaf costs amortized
  /// O(k log n), however large the leaf: a path copy never copies a big leaf's ids.
  struct IdChunk {
    std::shared_ptr<const IdChunk> older;  ///< the rest of the list
    std::vector<std::uint32_t> ids;        ///< this chunk's ids
  };

  /// @brief An immutable node. Leaves have `feature < 0`.
  struct Node {
    std::shared_ptr<const Node> left;    ///< instances passing the test
    std::shared_ptr<const Node> right;   ///< the others
    double threshold = 0.0;              ///< `x_f <= threshold`, or the action for action splits
    std::int32_t feature = -1;           ///< the tested feature; num_features = the action
    std::uint32_t count = 0;             ///< instances in the subtree
    std::uint32_t built_count = 0;       ///< instances when the subtree was last (re)built
    std::shared_ptr<const IdChunk> ids;  ///< leaf: the instances (rows of the SampleStore)
    std::vector<ValueCount> hist;        ///< leaf: merged target values, sorted by value

    /// @brief true for a leaf.
    [[nodiscard]] bool is_leaf() const { return feature < 0; }

    /// @brief Appends a leaf's instance ids to `out`.
    void collect_ids(std::vector<std::uint32_t>& out) const {
      for (const IdChunk* c = ids.get(); c != nullptr; c = c->older.get()) {
        out.insert(out.end(), c->ids.begin(), c->ids.end());
      }
    }
  };

  /// @brief What one update needs to know besides the new instances.
  struct Context {
    const SampleStore* store = nullptr;  ///< inputs and targets of every instance
    int target = 0;                      ///< which target column this tree learns
    int num_features = 0;                ///< state features per input
    int num_actions = 1;                 ///< actions are in [0, num_actions)
    const RegressionTreeConfig* config = nullptr;
    Region bounds;                           ///< the state space, for the change regions
    std::vector<Region>* changes = nullptr;  ///< receives the boxes whose predictions changed
  };

  /// @brief An empty tree drawing its split-point choices from a generator seeded with `seed`.
  explicit RegressionTree(std::uint64_t seed = 0) : rng_(seed) {}

  /// @brief true while the tree has no instances.
  [[nodiscard]] bool empty() const { return !root_; }

  /// @brief The number of instances the tree holds.
  [[nodiscard]] std::uint32_t count() const { return root_ ? root_->count : 0; }

  /// @brief The number of nodes (internal and leaves).
  [[nodiscard]] std::size_t num_nodes() const { return num_nodes_; }

  /// @brief The number of leaves.
  [[nodiscard]] std::size_t num_leaves() const { return num_leaves_; }

  /// @brief The number of nodes built by rebuilds so far (a measure of update work).
  [[nodiscard]] std::uint64_t rebuilt_nodes() const { return rebuilt_nodes_; }

  /// @brief An estimate of the bytes the nodes use (node objects, ids, histograms).
  [[nodiscard]] std::size_t bytes() const {
    return num_nodes_ * (sizeof(Node) + kControlBlockBytes) +
           static_cast<std::size_t>(count()) * sizeof(std::uint32_t) +
           hist_entries_ * sizeof(ValueCount) +
           num_leaves_ * (sizeof(IdChunk) + kControlBlockBytes + 2 * kAllocationOverhead);
  }

  /// @brief The root (nullptr while empty).
  [[nodiscard]] const Node* root() const { return root_.get(); }

  /// @brief The leaf input (s, a) falls in, or nullptr if the tree is empty. O(depth), no
  /// allocation.
  [[nodiscard]] const Node* leaf(const State& s, Action a) const {
    const Node* n = root_.get();
    if (n == nullptr) {
      return nullptr;
    }
    const auto d = static_cast<std::int32_t>(s.size());
    while (!n->is_leaf()) {
      const bool go_left =
          n->feature < d ? s[n->feature] <= n->threshold : static_cast<double>(a) == n->threshold;
      n = go_left ? n->left.get() : n->right.get();
    }
    return n;
  }

  /// @brief The deepest tree a checkpoint may hold (whatever the config's max_depth).
  static constexpr int kMaxCheckpointDepth = 512;

  /// @brief The most id chunks one leaf of a checkpoint may hold (a leaf of n ids has fewer
  /// than sqrt(2 n) + 1).
  static constexpr std::size_t kMaxCheckpointIdChunks = 4096;

  /// @brief Writes the generator, the rebuild counter and every node in pre-order
  /// (docs/checkpoints.md).
  void save(BinaryWriter& w) const;

  /// @brief Replaces this tree with what save() wrote. Checks every node: features and actions
  /// in range, finite thresholds and values, counts that add up, instance ids within the rows
  /// held, [first_id, end_id), depth at most `max_depth` (and kMaxCheckpointDepth).
  /// @throws CheckpointError on any inconsistency; then this tree is unchanged.
  void load(BinaryReader& r,
            int num_features,
            int num_actions,
            std::uint32_t first_id,
            std::uint32_t end_id,
            int max_depth);

  /// @brief Learns the instances `new_ids` (rows of ctx.store) in one batch.
  /// @return true iff the tree's predictions may have changed; the boxes where they may have are
  /// appended to ctx.changes.
  bool update(const Context& ctx, std::span<const std::uint32_t> new_ids);

  /// @brief Forgets every instance with an id below `first_id` (the oldest rows of ctx.store,
  /// which must still hold the others). A leaf that loses instances is rebuilt as a leaf of the
  /// ones it keeps (its histogram recounted); a leaf left with none is removed, its parent
  /// replaced by the sibling subtree (which then covers the parent's box); a tree left with none
  /// is empty. Counts of the nodes above are decremented; no split is re-chosen (the growth rule
  /// of later updates does that). Deterministic: draws nothing from the generator.
  /// @return true iff the tree lost an instance; the boxes whose predictions changed are
  /// appended to ctx.changes.
  bool forget(const Context& ctx, std::uint32_t first_id);

 private:
  using NodePtr = std::shared_ptr<const Node>;

  // Rough per-allocation costs for bytes(): make_shared's control block and malloc's header.
  static constexpr std::size_t kControlBlockBytes = 16;
  static constexpr std::size_t kAllocationOverhead = 16;

  struct Scratch {
    std::vector<std::pair<double, double>> xy;
    std::vector<double> action_sum;
    std::vector<std::uint32_t> action_count;
  };

  NodePtr update_node(const NodePtr& node,
                      std::vector<std::uint32_t> ids,
                      int depth,
                      Region box,
                      const Context& ctx,
                      Scratch& scratch,
                      bool& changed);
  NodePtr build(std::vector<std::uint32_t> ids,
                int depth,
                const Region& box,
                const Context& ctx,
                Scratch& scratch);
  NodePtr make_leaf(std::vector<std::uint32_t> ids, const Context& ctx);
  NodePtr forget_node(const NodePtr& node,
                      std::uint32_t first_id,
                      const Region& box,
                      const Context& ctx,
                      bool& changed);
  void forget_subtree(const Node& n, std::vector<std::uint32_t>& ids);
  static std::shared_ptr<const IdChunk> append_ids(std::shared_ptr<const IdChunk> list,
                                                   std::vector<std::uint32_t> fresh);

  NodePtr root_;
  Rng rng_;
  std::size_t num_nodes_ = 0;
  std::size_t num_leaves_ = 0;
  std::size_t hist_entries_ = 0;
  std::uint64_t rebuilt_nodes_ = 0;
};

}  // namespace rtmba

#include <rtmba/model/detail/regression_tree_impl.hpp>
