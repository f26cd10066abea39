// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Definitions of RegressionTree's update and build (included by model/regression_tree.hpp).

// Only the end of <rtmba/model/regression_tree.hpp> includes this file (the class is declared
// there), so it includes nothing of its own: no include cycle.

namespace rtmba {

inline bool RegressionTree::update(const Context& ctx, std::span<const std::uint32_t> new_ids) {
  if (new_ids.empty()) {
    return false;
  }
  Scratch scratch;
  std::vector<std::uint32_t> ids(new_ids.begin(), new_ids.end());
  if (!root_) {
    root_ = build(std::move(ids), 0, ctx.bounds, ctx, scratch);
    ctx.changes->push_back(ctx.bounds);
    return true;
  }
  bool changed = false;
  root_ = update_node(root_, std::move(ids), 0, ctx.bounds, ctx, scratch, changed);
  return changed;
}

inline bool RegressionTree::forget(const Context& ctx, std::uint32_t first_id) {
  if (!root_) {
    return false;
  }
  bool changed = false;
  root_ = forget_node(root_, first_id, ctx.bounds, ctx, changed);
  return changed;
}

inline RegressionTree::NodePtr RegressionTree::forget_node(const NodePtr& node,
                                                           std::uint32_t first_id,
                                                           const Region& box,
                                                           const Context& ctx,
                                                           bool& changed) {
  if (node->is_leaf()) {
    std::vector<std::uint32_t> ids;
    ids.reserve(node->count);
    node->collect_ids(ids);
    const auto kept = std::remove_if(ids.begin(), ids.end(),
                                     [first_id](std::uint32_t id) { return id < first_id; });
    if (kept == ids.end()) {
      return node;
    }
    ids.erase(kept, ids.end());
    changed = true;
    ctx.changes->push_back(box);
    --num_nodes_;
    --num_leaves_;
    hist_entries_ -= node->hist.size();
    if (ids.empty()) {
      return nullptr;
    }
    return make_leaf(std::move(ids), ctx);
  }
  const bool action_split = node->feature >= ctx.num_features;
  Region left_box = box;
  Region right_box = box;
  if (!action_split) {
    const double t = std::clamp(node->threshold, box.lo[node->feature], box.hi[node->feature]);
    left_box.hi[node->feature] = t;
    right_box.lo[node->feature] = t;
  }
  NodePtr left = forget_node(node->left, first_id, left_box, ctx, changed);
  NodePtr right = forget_node(node->right, first_id, right_box, ctx, changed);
  if (left == node->left && right == node->right) {
    return node;
  }
  if (!left || !right) {
    // The split lost a side: the survivor (or nothing) takes the node's place and box.
    --num_nodes_;
    if (left || right) {
      ctx.changes->push_back(box);
    }
    return left ? left : right;
  }
  auto copy = std::make_shared<Node>(*node);
  copy->left = std::move(left);
  copy->right = std::move(right);
  copy->count = copy->left->count + copy->right->count;
  copy->built_count = std::min(copy->built_count, copy->count);
  return copy;
}

inline void RegressionTree::forget_subtree(const Node& n, std::vector<std::uint32_t>& ids) {
  // Iterative, so a deep subtree cannot overflow the stack.
  std::vector<const Node*> stack{&n};
  while (!stack.empty()) {
    const Node* x = stack.back();
    stack.pop_back();
    --num_nodes_;
    if (x->is_leaf()) {
      --num_leaves_;
      hist_entries_ -= x->hist.size();
      x->collect_ids(ids);
    } else {
      stack.push_back(x->right.get());
      stack.push_back(x->left.get());
    }
  }
}

inline std::shared_ptr<const RegressionTree::IdChunk> RegressionTree::append_ids(
    std::shared_ptr<const IdChunk> list, std::vector<std::uint32_t> fresh) {
  // Merge while the head chunk is no larger than the new one: sizes then strictly decrease
  // towards the head, so there are O(log n) chunks and each id is copied O(log n) times.
  while (list && list->ids.size() <= fresh.size()) {
    std::vector<std::uint32_t> merged;
    merged.reserve(list->ids.size() + fresh.size());
    merged.insert(merged.end(), list->ids.begin(), list->ids.end());
    merged.insert(merged.end(), fresh.begin(), fresh.end());
    fresh = std::move(merged);
    list = list->older;
  }
  auto chunk = std::make_shared<IdChunk>();
  chunk->older = std::move(list);
  chunk->ids = std::move(fresh);
  return chunk;
}

inline RegressionTree::NodePtr RegressionTree::update_node(const NodePtr& node,
                                                           std::vector<std::uint32_t> ids,
                                                           int depth,
                                                           Region box,
                                                           const Context& ctx,
                                                           Scratch& scratch,
                                                           bool& changed) {
  const RegressionTreeConfig& cfg = *ctx.config;
  const auto new_count = static_cast<std::uint32_t>(node->count + ids.size());
  if (node->is_leaf()) {
    // BUILD_ON_ERROR: does any new target disagree with the leaf's stored targets?
    bool contradicted = false;
    for (const std::uint32_t id : ids) {
      const double y = ctx.store->target(id, ctx.target);
      std::uint32_t same = 0;
      for (const ValueCount& vc : node->hist) {
        if (std::abs(vc.value - y) <= cfg.tolerance) {
          same = vc.count;
          break;
        }
      }
      if (static_cast<double>(same) < cfg.contradiction_threshold * node->count) {
        contradicted = true;
        break;
      }
    }
    if (contradicted) {
      changed = true;
      ctx.changes->push_back(box);
      std::vector<std::uint32_t> all;
      all.reserve(new_count);
      forget_subtree(*node, all);
      all.insert(all.end(), ids.begin(), ids.end());
      return build(std::move(all), depth, box, ctx, scratch);
    }
    // Agreeing instances join the leaf's histogram (the reference defers this to a later
    // rebuild; doing it now keeps the leaf's distribution the empirical one).
    auto leaf = std::make_shared<Node>(*node);
    for (const std::uint32_t id : ids) {
      const double y = ctx.store->target(id, ctx.target);
      auto it = std::find_if(leaf->hist.begin(), leaf->hist.end(), [&](const ValueCount& vc) {
        return std::abs(vc.value - y) <= cfg.tolerance;
      });
      if (it != leaf->hist.end()) {
        ++it->count;
      } else {
        const auto pos =
            std::lower_bound(leaf->hist.begin(), leaf->hist.end(), y,
                             [](const ValueCount& vc, double v) { return vc.value < v; });
        leaf->hist.insert(pos, ValueCount{y, 1});
        ++hist_entries_;
      }
    }
    leaf->ids = append_ids(node->ids, std::move(ids));
    leaf->count = new_count;
    // A pure leaf that received only its own value predicts exactly what it did before.
    if (node->hist.size() > 1 || leaf->hist.size() > 1) {
      changed = true;
      ctx.changes->push_back(box);
    }
    return leaf;
  }

  if (cfg.rebuild_growth_factor > 0.0 && new_count >= cfg.min_growth_rebuild &&
      static_cast<double>(new_count) > cfg.rebuild_growth_factor * node->built_count) {
    std::vector<std::uint32_t> all;
    all.reserve(new_count);
    forget_subtree(*node, all);
    all.insert(all.end(), ids.begin(), ids.end());
    changed = true;
    ctx.changes->push_back(box);
    return build(std::move(all), depth, box, ctx, scratch);
  }

  std::vector<std::uint32_t> left_ids;
  std::vector<std::uint32_t> right_ids;
  const bool action_split = node->feature >= ctx.num_features;
  for (const std::uint32_t id : ids) {
    const bool go_left = action_split
                             ? static_cast<double>(ctx.store->action(id)) == node->threshold
                             : ctx.store->feature(id, node->feature) <= node->threshold;
    (go_left ? left_ids : right_ids).push_back(id);
  }
  auto copy = std::make_shared<Node>(*node);
  copy->count = new_count;
  if (!left_ids.empty()) {
    Region left_box = box;
    if (!action_split) {
      left_box.hi[node->feature] =
          std::clamp(node->threshold, box.lo[node->feature], box.hi[node->feature]);
    }
    copy->left = update_node(node->left, std::move(left_ids), depth + 1, std::move(left_box), ctx,
                             scratch, changed);
  }
  if (!right_ids.empty()) {
    if (!action_split) {
      box.lo[node->feature] =
          std::clamp(node->threshold, box.lo[node->feature], box.hi[node->feature]);
    }
    copy->right = update_node(node->right, std::move(right_ids), depth + 1, std::move(box), ctx,
                              scratch, changed);
  }
  return copy;
}

inline RegressionTree::NodePtr RegressionTree::make_leaf(std::vector<std::uint32_t> ids,
                                                         const Context& ctx) {
  const double tol = ctx.config->tolerance;
  std::vector<double> ys;
  ys.reserve(ids.size());
  for (const std::uint32_t id : ids) {
    ys.push_back(ctx.store->target(id, ctx.target));
  }
  std::sort(ys.begin(), ys.end());
  auto leaf = std::make_shared<Node>();
  for (const double y : ys) {
    // A run of values within tol of its first value is one value (the first, as the
    // reference keys merged values).
    if (leaf->hist.empty() || y - leaf->hist.back().value > tol) {
      leaf->hist.push_back(ValueCount{y, 1});
    } else {
      ++leaf->hist.back().count;
    }
  }
  leaf->hist.shrink_to_fit();
  leaf->count = static_cast<std::uint32_t>(ids.size());
  leaf->built_count = leaf->count;
  leaf->ids = append_ids(nullptr, std::move(ids));
  ++num_nodes_;
  ++num_leaves_;
  ++rebuilt_nodes_;
  hist_entries_ += leaf->hist.size();
  return leaf;
}

inline RegressionTree::NodePtr RegressionTree::build(std::vector<std::uint32_t> ids,
                                                     int depth,
                                                     const Region& box,
                                                     const Context& ctx,
                                                     Scratch& scratch) {
  const RegressionTreeConfig& cfg = *ctx.config;
  const std::size_t n = ids.size();
  if (n < 2 || depth >= cfg.max_depth) {
    return make_leaf(std::move(ids), ctx);
  }
  double lo = ctx.store->target(ids[0], ctx.target);
  double hi = lo;
  double sum = 0.0;
  for (const std::uint32_t id : ids) {
    const double y = ctx.store->target(id, ctx.target);
    lo = std::min(lo, y);
    hi = std::max(hi, y);
    sum += y;
  }
  if (hi - lo <= cfg.tolerance) {
    return make_leaf(std::move(ids), ctx);
  }
  // Work with deviations from the node mean, so the squared-error sums do not cancel.
  const double mean = sum / static_cast<double>(n);
  double total_sq = 0.0;
  for (const std::uint32_t id : ids) {
    const double dy = ctx.store->target(id, ctx.target) - mean;
    total_sq += dy * dy;
  }
  double total = 0.0;  // sum of deviations, ~0 but kept exact for the right-hand sums
  for (const std::uint32_t id : ids) {
    total += ctx.store->target(id, ctx.target) - mean;
  }
  const auto nd = static_cast<double>(n);
  const double parent_sse = total_sq - total * total / nd;

  double best_gain = 0.0;
  std::int32_t best_feature = -1;
  double best_threshold = 0.0;
  auto consider = [&](double gain, std::int32_t f, double t) {
    if (gain > best_gain) {
      best_gain = gain;
      best_feature = f;
      best_threshold = t;
    }
  };

  auto& xy = scratch.xy;
  for (int f = 0; f < ctx.num_features; ++f) {
    xy.clear();
    for (const std::uint32_t id : ids) {
      xy.emplace_back(ctx.store->feature(id, f), ctx.store->target(id, ctx.target) - mean);
    }
    std::sort(xy.begin(), xy.end());
    double s1 = 0.0;
    double s2 = 0.0;
    for (std::size_t i = 0; i + 1 < n; ++i) {
      s1 += xy[i].second;
      s2 += xy[i].second * xy[i].second;
      if (!(xy[i].first < xy[i + 1].first)) {
        continue;  // not a boundary between distinct values
      }
      if (bernoulli(rng_, cfg.split_drop_fraction)) {
        continue;  // the random-forest step: this candidate split point is dropped
      }
      const auto nl = static_cast<double>(i + 1);
      const double nr = nd - nl;
      const double sse_l = s2 - s1 * s1 / nl;
      const double r1 = total - s1;
      const double sse_r = (total_sq - s2) - r1 * r1 / nr;
      // Split half-way between the two values (better generalization than the reference's
      // split at the lower value), unless rounding puts the midpoint on the upper value.
      double t = 0.5 * (xy[i].first + xy[i + 1].first);
      if (!(t < xy[i + 1].first)) {
        t = xy[i].first;
      }
      consider(parent_sse - sse_l - sse_r, f, t);
    }
  }

  // Action splits a == k: one candidate per action present at the node (one-hot equivalent).
  const auto na = static_cast<std::size_t>(ctx.num_actions);
  scratch.action_sum.assign(na, 0.0);
  scratch.action_count.assign(na, 0);
  std::vector<double> action_sq(na, 0.0);
  for (const std::uint32_t id : ids) {
    const auto a = static_cast<std::size_t>(ctx.store->action(id));
    const double dy = ctx.store->target(id, ctx.target) - mean;
    scratch.action_sum[a] += dy;
    action_sq[a] += dy * dy;
    ++scratch.action_count[a];
  }
  for (std::size_t a = 0; a < na; ++a) {
    const std::uint32_t c = scratch.action_count[a];
    if (c == 0 || c == n) {
      continue;
    }
    if (bernoulli(rng_, cfg.split_drop_fraction)) {
      continue;
    }
    const auto nl = static_cast<double>(c);
    const double nr = nd - nl;
    const double s1 = scratch.action_sum[a];
    const double sse_l = action_sq[a] - s1 * s1 / nl;
    const double r1 = total - s1;
    const double sse_r = (total_sq - action_sq[a]) - r1 * r1 / nr;
    consider(parent_sse - sse_l - sse_r, ctx.num_features, static_cast<double>(a));
  }

  if (best_feature < 0 || best_gain < cfg.min_relative_gain * parent_sse) {
    return make_leaf(std::move(ids), ctx);
  }

  const bool action_split = best_feature >= ctx.num_features;
  std::vector<std::uint32_t> left_ids;
  std::vector<std::uint32_t> right_ids;
  for (const std::uint32_t id : ids) {
    const bool go_left = action_split ? static_cast<double>(ctx.store->action(id)) == best_threshold
                                      : ctx.store->feature(id, best_feature) <= best_threshold;
    (go_left ? left_ids : right_ids).push_back(id);
  }
  ids.clear();
  ids.shrink_to_fit();
  auto node = std::make_shared<Node>();
  node->feature = best_feature;
  node->threshold = best_threshold;
  node->count = static_cast<std::uint32_t>(n);
  node->built_count = node->count;
  ++num_nodes_;
  ++rebuilt_nodes_;
  Region left_box = box;
  Region right_box = box;
  if (!action_split) {
    const double t = std::clamp(best_threshold, box.lo[best_feature], box.hi[best_feature]);
    left_box.hi[best_feature] = t;
    right_box.lo[best_feature] = t;
  }
  node->left = build(std::move(left_ids), depth + 1, left_box, ctx, scratch);
  node->right = build(std::move(right_ids), depth + 1, right_box, ctx, scratch);
  return node;
}

inline void RegressionTree::save(BinaryWriter& w) const {
  write_rng(w, rng_);
  w.u64(rebuilt_nodes_);
  w.boolean(root_ != nullptr);
  if (!root_) {
    return;
  }
  // Pre-order, iterative (no recursion on the depth).
  std::vector<const Node*> stack{root_.get()};
  while (!stack.empty()) {
    const Node* n = stack.back();
    stack.pop_back();
    w.i32(n->feature);
    w.u32(n->count);
    w.u32(n->built_count);
    if (n->is_leaf()) {
      w.size(n->hist.size());
      for (const ValueCount& vc : n->hist) {
        w.f64(vc.value);
        w.u32(vc.count);
      }
      std::size_t chunks = 0;
      for (const IdChunk* c = n->ids.get(); c != nullptr; c = c->older.get()) {
        ++chunks;
      }
      w.size(chunks);
      for (const IdChunk* c = n->ids.get(); c != nullptr; c = c->older.get()) {
        w.size(c->ids.size());
        for (const std::uint32_t id : c->ids) {
          w.u32(id);
        }
      }
    } else {
      w.f64(n->threshold);
      stack.push_back(n->right.get());
      stack.push_back(n->left.get());
    }
  }
}

inline void RegressionTree::load(BinaryReader& r,
                                 int num_features,
                                 int num_actions,
                                 std::uint32_t first_id,
                                 std::uint32_t end_id,
                                 int max_depth) {
  RegressionTree fresh;
  fresh.rng_ = read_rng(r, "tree generator");
  fresh.rebuilt_nodes_ = r.u64("tree rebuilt nodes");
  if (r.boolean("tree has a root")) {
    const int depth_limit = std::min(max_depth, kMaxCheckpointDepth);

    struct Frame {
      std::shared_ptr<Node> node;
      int depth;
      int children;  // how many of left, right are attached
    };

    std::vector<Frame> stack;
    std::shared_ptr<Node> root;
    // At most one node per 12 bytes of input (feature, count, built count).
    const std::size_t node_limit = r.remaining() / 12 + 1;
    for (std::size_t made = 0;; ++made) {
      if (made >= node_limit) {
        r.fail("tree has more nodes than its bytes can hold");
      }
      const int depth = stack.empty() ? 0 : stack.back().depth + 1;
      if (depth > depth_limit) {
        r.fail("tree depth " + std::to_string(depth) + " exceeds the limit of " +
               std::to_string(depth_limit));
      }
      auto n = std::make_shared<Node>();
      n->feature = r.i32_in("node feature", -1, num_features);
      n->count = r.u32("node count");
      n->built_count = r.u32("node built count");
      if (n->count == 0 || n->built_count > n->count) {
        r.fail("node count " + std::to_string(n->count) + " and built count " +
               std::to_string(n->built_count) + ", expected 1 <= built count <= count");
      }
      if (n->is_leaf()) {
        const std::size_t hn = r.count("leaf values", n->count, sizeof(double) + 4);
        if (hn == 0) {
          r.fail("leaf has no values");
        }
        std::uint64_t total = 0;
        n->hist.reserve(hn);
        for (std::size_t i = 0; i < hn; ++i) {
          const double v = r.finite("leaf value");
          const std::uint32_t c = r.u32("leaf value count");
          if (c == 0 || (!n->hist.empty() && !(v > n->hist.back().value))) {
            r.fail("leaf values must be increasing with counts of at least 1");
          }
          total += c;
          n->hist.push_back(ValueCount{v, c});
        }
        if (total != n->count) {
          r.fail("leaf value counts add up to " + std::to_string(total) + ", expected " +
                 std::to_string(n->count));
        }
        const std::size_t chunks = r.count("leaf id chunks", kMaxCheckpointIdChunks, 8);
        std::vector<std::vector<std::uint32_t>> lists(chunks);
        std::uint64_t ids = 0;
        for (auto& list : lists) {
          const std::size_t k = r.count("leaf ids", n->count, 4);
          // Chunk sizes decrease strictly towards the head (saved first): see IdChunk.
          if (k == 0 || (&list != lists.data() && k <= (&list - 1)->size())) {
            r.fail("leaf id chunk of " + std::to_string(k) +
                   " ids, expected chunks of increasing sizes from the newest");
          }
          ids += k;
          if (ids > n->count) {
            r.fail("leaf holds more ids than its count " + std::to_string(n->count));
          }
          list.reserve(k);
          for (std::size_t i = 0; i < k; ++i) {
            const std::uint32_t id = r.u32("leaf id");
            if (id < first_id || id >= end_id) {
              r.fail("leaf id " + std::to_string(id) + " is outside the rows held, [" +
                     std::to_string(first_id) + ", " + std::to_string(end_id) + ")");
            }
            list.push_back(id);
          }
        }
        if (ids != n->count) {
          r.fail("leaf holds " + std::to_string(ids) + " ids, expected its count " +
                 std::to_string(n->count));
        }
        std::shared_ptr<const IdChunk> head;
        for (std::size_t i = lists.size(); i-- > 0;) {  // saved newest first: link oldest first
          auto c = std::make_shared<IdChunk>();
          c->older = std::move(head);
          c->ids = std::move(lists[i]);
          head = std::move(c);
        }
        n->ids = std::move(head);
        ++fresh.num_leaves_;
        fresh.hist_entries_ += n->hist.size();
      } else {
        n->threshold = r.finite("node threshold");
        if (n->feature == num_features && (n->threshold < 0 || n->threshold >= num_actions ||
                                           n->threshold != std::floor(n->threshold))) {
          r.fail("action split on " + std::to_string(n->threshold) +
                 ", expected an action in [0, " + std::to_string(num_actions) + ")");
        }
      }
      ++fresh.num_nodes_;
      // Attach to the parent, then descend into an internal node.
      if (stack.empty()) {
        root = n;
      } else {
        Frame& parent = stack.back();
        (parent.children == 0 ? parent.node->left : parent.node->right) = n;
        ++parent.children;
      }
      while (!stack.empty() && stack.back().children == 2) {
        const Node& p = *stack.back().node;
        if (static_cast<std::uint64_t>(p.left->count) + p.right->count != p.count) {
          r.fail("node count " + std::to_string(p.count) + " is not the sum of its children's " +
                 std::to_string(p.left->count) + " + " + std::to_string(p.right->count));
        }
        stack.pop_back();
      }
      if (!n->is_leaf()) {
        stack.push_back(Frame{n, depth, 0});
      }
      if (stack.empty()) {
        break;
      }
    }
    fresh.root_ = std::move(root);
  }
  *this = std::move(fresh);
}

}  // namespace rtmba
