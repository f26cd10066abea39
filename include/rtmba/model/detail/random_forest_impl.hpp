// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Definitions of RandomForest's longer private members (included by
/// model/random_forest.hpp).

// Only the end of <rtmba/model/random_forest.hpp> includes this file (the class is declared there),
// so it includes nothing of its own: no include cycle.

namespace rtmba {

inline void RandomForest::validate_arguments() const {
  if (num_features_ < 1 || num_features_ > kMaxFeatures) {
    throw std::invalid_argument("RandomForest: num_features is " + std::to_string(num_features_) +
                                ", expected 1 to " + std::to_string(kMaxFeatures));
  }
  if (num_actions_ < 1) {
    throw std::invalid_argument("RandomForest: num_actions is " + std::to_string(num_actions_) +
                                ", expected at least 1");
  }
  if (bounds_.min.size() != num_features_ || bounds_.max.size() != num_features_) {
    throw std::invalid_argument("RandomForest: bounds have " + std::to_string(bounds_.min.size()) +
                                "/" + std::to_string(bounds_.max.size()) + " features, expected " +
                                std::to_string(num_features_));
  }
  constexpr double kMag = detail::kMaxDeclaredMagnitude;
  for (int i = 0; i < num_features_; ++i) {
    detail::check_range(bounds_.min[i], -kMag, kMag, "bounds.min", "RandomForest");
    detail::check_range(bounds_.max[i], -kMag, kMag, "bounds.max", "RandomForest");
    if (!(bounds_.max[i] > bounds_.min[i])) {
      throw std::invalid_argument("RandomForest: feature " + std::to_string(i) + " has max <= min");
    }
  }
  detail::check_range(rewards_.min, -kMag, kMag, "rewards.min", "RandomForest");
  detail::check_range(rewards_.max, rewards_.min, kMag, "rewards.max", "RandomForest");
  detail::check_limit(cfg_.num_trees, limits::kForestTrees, "num_trees", "RandomForest");
  detail::check_range(cfg_.instance_probability, 0.0, 1.0, "instance_probability", "RandomForest");
  detail::check_range(cfg_.split_drop_fraction, 0.0, 0.99, "split_drop_fraction", "RandomForest");
  detail::check_range(cfg_.merge_tolerance, 0.0, 1.0, "merge_tolerance", "RandomForest");
  detail::check_range(cfg_.min_relative_gain, 0.0, 1.0, "min_relative_gain", "RandomForest");
  detail::check_range(cfg_.contradiction_threshold, 0.0, 1.0, "contradiction_threshold",
                      "RandomForest");
  detail::check_range(cfg_.rebuild_growth_factor, 0.0, 1e9, "rebuild_growth_factor",
                      "RandomForest");
  if (cfg_.rebuild_growth_factor > 0.0 && cfg_.rebuild_growth_factor <= 1.0) {
    throw std::invalid_argument("RandomForest: rebuild_growth_factor is " +
                                std::to_string(cfg_.rebuild_growth_factor) +
                                ", expected 0 (off) or more than 1");
  }
  if (cfg_.max_outcomes < 1 || cfg_.max_depth < 1 || cfg_.max_change_regions < 0) {
    throw std::invalid_argument(
        "RandomForest: max_outcomes and max_depth must be at least 1 and max_change_regions at "
        "least 0 (got " +
        std::to_string(cfg_.max_outcomes) + ", " + std::to_string(cfg_.max_depth) + ", " +
        std::to_string(cfg_.max_change_regions) + ")");
  }
}

inline bool RandomForest::learn(std::span<const Experience> batch) {
  const std::uint32_t base = store_.end_id();
  const int nf = num_features_;
  std::vector<double> rows;
  rows.reserve(batch.size() * store_.stride());
  State state(nf);
  for (const Experience& e : batch) {
    // Learn within the declared bounds (docs/models.md#bounded-models): states and next states
    // clamped to bounds_, rewards to rewards_, each widened by its width, so every target and
    // sum stays finite.
    bool clamped_state = false;
    for (int f = 0; f < nf; ++f) {
      state[f] = detail::clamp_into(e.state[f], bounds_.min[f], bounds_.max[f], clamped_state);
      rows.push_back(state[f]);
    }
    rows.push_back(static_cast<double>(e.action));
    for (int f = 0; f < nf; ++f) {
      // Terminal experiences never reach the feature forests; their target is a placeholder.
      const double next =
          e.terminal ? 0.0
                     : detail::clamp_into(e.next[f], bounds_.min[f], bounds_.max[f], clamped_state);
      rows.push_back(e.terminal ? 0.0 : (cfg_.relative ? next - state[f] : next));
    }
    bool clamped_reward = false;
    rows.push_back(detail::clamp_into(e.reward, rewards_.min, rewards_.max, clamped_reward));
    rows.push_back(e.terminal ? 1.0 : 0.0);
    clamped_states_ += clamped_state ? 1U : 0U;
    clamped_rewards_ += clamped_reward ? 1U : 0U;
  }
  store_.append(rows);

  std::vector<Region> regions;
  Region full{bounds_.min, bounds_.max};
  bool changed = false;
  bool was_empty = true;
  const auto num_trees = static_cast<std::size_t>(cfg_.num_trees);
  std::vector<std::vector<std::uint32_t>> assigned(num_trees);
  auto context = [&](int l) {
    RegressionTree::Context ctx;
    ctx.store = &store_;
    ctx.target = l;
    ctx.num_features = nf;
    ctx.num_actions = num_actions_;
    ctx.config = &tree_cfg_[static_cast<std::size_t>(l)];
    ctx.bounds = full;
    ctx.changes = &regions;
    return ctx;
  };
  if (cfg_.combo == ForestCombo::kBest) {
    score_trees(base, batch.size(), batch);
  }
  std::vector<std::uint32_t> every;  // kSeparate: all of this forest's new rows
  for (int l = 0; l < nf + 2; ++l) {
    Learner& learner = learners_[static_cast<std::size_t>(l)];
    for (auto& v : assigned) {
      v.clear();
    }
    every.clear();
    for (std::size_t i = 0; i < batch.size(); ++i) {
      if (l < nf && batch[i].terminal) {
        continue;
      }
      const auto id = static_cast<std::uint32_t>(base + i);
      every.push_back(id);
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
    const RegressionTree::Context ctx = context(l);
    for (std::size_t t = 0; t < num_trees; ++t) {
      RegressionTree& tree = learner.trees[t];
      was_empty = was_empty && tree.empty();
      changed = tree.update(ctx, assigned[t]) || changed;
    }
    if (cfg_.combo == ForestCombo::kSeparate) {
      ComboState& cs = combo_[static_cast<std::size_t>(l)];
      RegressionTree::Context plan_ctx = ctx;
      plan_ctx.config = &cs.plan_cfg;
      was_empty = was_empty && cs.plan.empty();
      changed = cs.plan.update(plan_ctx, every) || changed;
    }
  }
  const std::size_t keep = detail::experiences_to_keep(store_.size(), cfg_.max_experiences);
  if (keep < store_.size()) {
    // Forget the oldest: out of every tree first (the leaves they leave are recounted from the
    // rows kept), then out of the store.
    const auto first = static_cast<std::uint32_t>(store_.end_id() - keep);
    for (int l = 0; l < nf + 2; ++l) {
      const RegressionTree::Context ctx = context(l);
      Learner& learner = learners_[static_cast<std::size_t>(l)];
      for (RegressionTree& tree : learner.trees) {
        changed = tree.forget(ctx, first) || changed;
      }
      if (cfg_.combo == ForestCombo::kSeparate) {
        ComboState& cs = combo_[static_cast<std::size_t>(l)];
        RegressionTree::Context plan_ctx = ctx;
        plan_ctx.config = &cs.plan_cfg;
        changed = cs.plan.forget(plan_ctx, first) || changed;
      }
    }
    store_.forget_before(first);
  }
  if (changed) {
    ++version_;
    last_changes_ = summarize(std::move(regions), was_empty);
  }
  return changed;
}

inline void RandomForest::score_trees(std::uint32_t base,
                                      std::size_t n,
                                      std::span<const Experience> batch) {
  const int nf = num_features_;
  State state(nf);
  for (std::size_t i = 0; i < n; ++i) {
    const auto id = static_cast<std::uint32_t>(base + i);
    for (int f = 0; f < nf; ++f) {
      state[f] = store_.feature(id, f);  // as learned: clamped to the bounds
    }
    const auto a = static_cast<Action>(batch[i].action);
    for (int l = 0; l < nf + 2; ++l) {
      if (l < nf && batch[i].terminal) {
        continue;  // the feature forests never learn terminal experiences
      }
      const Learner& learner = learners_[static_cast<std::size_t>(l)];
      ComboState& cs = combo_[static_cast<std::size_t>(l)];
      const double target = store_.target(id, l);
      const double tol = tree_cfg_[static_cast<std::size_t>(l)].tolerance;
      const auto kept = static_cast<double>(cs.scored);
      for (std::size_t t = 0; t < learner.trees.size(); ++t) {
        // Correct: the tree gave the target (within the tolerance) more than half its mass.
        bool correct = false;
        if (const RegressionTree::Node* leaf = learner.trees[t].leaf(state, a); leaf != nullptr) {
          std::uint64_t hits = 0;
          for (const RegressionTree::ValueCount& vc : leaf->hist) {
            hits += std::abs(vc.value - target) <= tol ? vc.count : 0U;
          }
          correct = 2 * hits > leaf->count;
        }
        double& acc = cs.accuracy[t];
        acc = (acc * kept + (correct ? 1.0 : 0.0)) / (kept + 1.0);
      }
      ++cs.scored;
    }
  }
}

inline ChangeSet RandomForest::summarize(std::vector<Region> regions, bool was_empty) const {
  ChangeSet cs;
  cs.all = was_empty;
  if (!cs.all) {
    auto less = [](const Region& x, const Region& y) {
      for (State::Index i = 0; i < x.lo.size(); ++i) {
        if (x.lo[i] != y.lo[i]) {
          return x.lo[i] < y.lo[i];
        }
        if (x.hi[i] != y.hi[i]) {
          return x.hi[i] < y.hi[i];
        }
      }
      return false;
    };
    std::sort(regions.begin(), regions.end(), less);
    regions.erase(
        std::unique(regions.begin(), regions.end(),
                    [](const Region& x, const Region& y) { return x.lo == y.lo && x.hi == y.hi; }),
        regions.end());
    for (const Region& r : regions) {
      if (r.lo == bounds_.min && r.hi == bounds_.max) {
        cs.all = true;
      }
    }
    if (regions.size() > static_cast<std::size_t>(cfg_.max_change_regions)) {
      cs.all = true;
    }
  }
  if (!cs.all) {
    cs.regions = std::move(regions);
  }
  return cs;
}

namespace detail {
inline const RegressionTree& forest_tree(const RegressionTree& t) {
  return t;
}

inline const RegressionTree& forest_tree(const RegressionTree* t) {
  return *t;
}
}  // namespace detail

inline const RegressionTree* RandomForest::chosen_tree(int l) const {
  const Learner& learner = learners_[static_cast<std::size_t>(l)];
  if (cfg_.combo == ForestCombo::kSeparate) {
    const RegressionTree& plan = combo_[static_cast<std::size_t>(l)].plan;
    return plan.empty() ? nullptr : &plan;
  }
  if (cfg_.combo == ForestCombo::kBest) {
    const RegressionTree* best = nullptr;
    double acc = -1.0;
    const std::vector<double>& accuracy = combo_[static_cast<std::size_t>(l)].accuracy;
    for (std::size_t t = 0; t < learner.trees.size(); ++t) {
      if (!learner.trees[t].empty() && accuracy[t] > acc) {
        acc = accuracy[t];
        best = &learner.trees[t];
      }
    }
    return best;
  }
  return nullptr;
}

inline bool RandomForest::averaged(
    int l, const State& s, Action a, std::vector<Weighted>& out, double& conf) const {
  const Learner& learner = learners_[static_cast<std::size_t>(l)];
  if (cfg_.combo == ForestCombo::kAverage) {
    return mix(learner.trees, l, s, a, out, conf);
  }
  // The confidence of all the bagged trees; the distribution of the chosen one.
  if (!mix(learner.trees, l, s, a, out, conf)) {
    return false;
  }
  const RegressionTree* chosen = chosen_tree(l);
  if (chosen == nullptr) {
    return false;
  }
  double unused = 1.0;
  const std::array<const RegressionTree*, 1> one{chosen};
  return mix(one, l, s, a, out, unused);
}

template <class Trees>
bool RandomForest::mix(const Trees& trees,
                       int l,
                       const State& s,
                       Action a,
                       std::vector<Weighted>& out,
                       double& conf) const {
  const double tol = tree_cfg_[static_cast<std::size_t>(l)].tolerance;

  struct Entry {
    double value;
    double p;
    std::size_t tree;
  };

  std::vector<Entry> entries;
  std::size_t nonempty = 0;
  for (const auto& x : trees) {
    nonempty += detail::forest_tree(x).empty() ? 0U : 1U;
  }
  conf = 1.0;
  if (nonempty == 0) {
    return false;
  }
  std::size_t k = 0;
  for (const auto& x : trees) {
    const RegressionTree::Node* leaf = detail::forest_tree(x).leaf(s, a);
    if (leaf == nullptr) {
      continue;
    }
    const auto total = static_cast<double>(leaf->count);
    for (const RegressionTree::ValueCount& vc : leaf->hist) {
      entries.push_back(Entry{vc.value, static_cast<double>(vc.count) / total, k});
    }
    ++k;
  }
  std::sort(entries.begin(), entries.end(), [](const Entry& x, const Entry& y) {
    return x.value < y.value || (x.value == y.value && x.tree < y.tree);
  });
  // Merge runs within tol of the run's first value; the merged value is the weighted mean.
  std::vector<std::size_t> key(entries.size());
  out.clear();
  double run_start = 0.0;
  double run_sum = 0.0;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    if (out.empty() || entries[i].value - run_start > tol) {
      if (!out.empty()) {
        out.back().value = run_sum / out.back().weight;
      }
      out.push_back(Weighted{0.0, 0.0});
      run_start = entries[i].value;
      run_sum = 0.0;
    }
    out.back().weight += entries[i].p;
    run_sum += entries[i].p * entries[i].value;
    key[i] = out.size() - 1;
  }
  out.back().value = run_sum / out.back().weight;
  for (Weighted& w : out) {
    w.weight /= static_cast<double>(nonempty);
  }
  if (nonempty > 1) {
    // Tree agreement: 1 - mean KL(p_i || p_j) over ordered pairs / ln(100)
    // (docs/reference.md#random-forest).
    const std::size_t nk = out.size();
    std::vector<double> pt(nonempty * nk, 0.0);
    for (std::size_t i = 0; i < entries.size(); ++i) {
      pt[entries[i].tree * nk + key[i]] += entries[i].p;
    }
    double kl = 0.0;
    for (std::size_t i = 0; i < nonempty; ++i) {
      for (std::size_t j = 0; j < nonempty; ++j) {
        if (i == j) {
          continue;
        }
        for (std::size_t v = 0; v < nk; ++v) {
          const double pi = pt[i * nk + v];
          if (pi > 0.0) {
            const double pj = pt[j * nk + v] > 0.0 ? pt[j * nk + v] : kKlFloor;
            kl += pi * std::log(pi / pj);
          }
        }
      }
    }
    const auto pairs = static_cast<double>(nonempty * (nonempty - 1));
    conf = std::clamp(1.0 - kl / pairs / kKlScale, 0.0, 1.0);
  }
  return true;
}

namespace detail {

// The settings of a forest, written to a checkpoint and compared on load.
inline void forest_settings(const RandomForestConfig& c,
                            const FeatureBounds& b,
                            const RewardRange& rw,
                            int nf,
                            int na,
                            SettingsCoder& s) {
  s.i64("num_features", nf);
  s.i64("num_actions", na);
  s.i64("num_trees", c.num_trees);
  s.f64("instance_probability", c.instance_probability);
  s.f64("split_drop_fraction", c.split_drop_fraction);
  s.i64("relative", c.relative ? 1 : 0);
  s.f64("merge_tolerance", c.merge_tolerance);
  s.i64("max_outcomes", c.max_outcomes);
  s.f64("min_relative_gain", c.min_relative_gain);
  s.f64("contradiction_threshold", c.contradiction_threshold);
  s.f64("rebuild_growth_factor", c.rebuild_growth_factor);
  s.i64("max_depth", c.max_depth);
  s.i64("max_change_regions", c.max_change_regions);
  s.i64("seed", static_cast<std::int64_t>(c.seed));
  for (int i = 0; i < nf; ++i) {
    s.f64("bounds.min", b.min[i]);
    s.f64("bounds.max", b.max[i]);
  }
  s.f64("rewards.min", rw.min);
  s.f64("rewards.max", rw.max);
  s.u64("max_experiences", c.max_experiences);
  // Since checkpoint format version 3; an older file has the average.
  const BinaryReader* r = s.reader();
  if (r == nullptr || r->format_version() == 0 || r->format_version() >= 3) {
    s.i64("combo", static_cast<std::int64_t>(c.combo));
  } else if (c.combo != ForestCombo::kAverage) {
    r->mismatch(s.name("combo"),
                "absent (format version " + std::to_string(r->format_version()) + ")",
                std::to_string(static_cast<int>(c.combo)));
  }
}

}  // namespace detail

inline void RandomForest::save(BinaryWriter& w) const {
  SettingsCoder settings_out("RandomForest", w);
  detail::forest_settings(cfg_, bounds_, rewards_, num_features_, num_actions_, settings_out);
  store_.save(w);
  for (std::size_t i = 0; i < learners_.size(); ++i) {
    const Learner& l = learners_[i];
    write_rng(w, l.rng);
    for (const RegressionTree& t : l.trees) {
      t.save(w);
    }
    if (cfg_.combo == ForestCombo::kBest) {
      w.u64(combo_[i].scored);
      for (const double acc : combo_[i].accuracy) {
        w.f64(acc);
      }
    }
    if (cfg_.combo == ForestCombo::kSeparate) {
      combo_[i].plan.save(w);
    }
  }
  w.u64(version_);
  w.u64(clamped_states_);
  w.u64(clamped_rewards_);
  write_changes(w, last_changes_);
}

inline void RandomForest::load(BinaryReader& r) {
  SettingsCoder settings_in("RandomForest", r);
  detail::forest_settings(cfg_, bounds_, rewards_, num_features_, num_actions_, settings_in);
  RandomForest fresh(*this);
  fresh.store_ = store_.loaded(r, kMaxExperiences);
  const SampleStore& st = fresh.store_;
  const int nf = num_features_;
  if (cfg_.max_experiences > 0 && st.size() > cfg_.max_experiences) {
    r.fail("RandomForest holds " + std::to_string(st.size()) +
           " experiences, expected at most max_experiences " +
           std::to_string(cfg_.max_experiences));
  }
  for (std::uint32_t id = st.first_id(); id < st.end_id(); ++id) {
    for (int f = 0; f < nf; ++f) {
      if (!std::isfinite(st.feature(id, f))) {
        r.fail("sample row " + std::to_string(id) + " has a non-finite feature");
      }
    }
    const double a = st.feature(id, nf);  // the action column
    if (!(a >= 0.0 && a < num_actions_ && a == std::floor(a))) {
      r.fail("sample row " + std::to_string(id) + " has action " + std::to_string(a) +
             ", expected an integer in [0, " + std::to_string(num_actions_) + ")");
    }
    for (int k = 0; k < nf + 2; ++k) {
      if (!std::isfinite(st.target(id, k))) {
        r.fail("sample row " + std::to_string(id) + " has a non-finite target");
      }
    }
    const double term = st.target(id, nf + 1);
    if (term != 0.0 && term != 1.0) {
      r.fail("sample row " + std::to_string(id) + " has termination target " +
             std::to_string(term) + ", expected 0 or 1");
    }
  }
  for (std::size_t i = 0; i < fresh.learners_.size(); ++i) {
    Learner& l = fresh.learners_[i];
    l.rng = read_rng(r, "forest generator");
    for (RegressionTree& t : l.trees) {
      t.load(r, nf, num_actions_, st.first_id(), st.end_id(), cfg_.max_depth);
    }
    if (cfg_.combo == ForestCombo::kBest) {
      fresh.combo_[i].scored = r.u64("RandomForest scored experiences");
      for (double& acc : fresh.combo_[i].accuracy) {
        acc = r.finite("RandomForest tree accuracy");
        if (acc < 0.0 || acc > 1.0) {
          r.fail("RandomForest tree accuracy is " + std::to_string(acc) + ", expected 0 to 1");
        }
      }
    }
    if (cfg_.combo == ForestCombo::kSeparate) {
      fresh.combo_[i].plan.load(r, nf, num_actions_, st.first_id(), st.end_id(), cfg_.max_depth);
    }
  }
  fresh.version_ = r.u64("RandomForest version");
  fresh.clamped_states_ = r.u64("RandomForest clamped states");
  fresh.clamped_rewards_ = r.u64("RandomForest clamped rewards");
  if (fresh.clamped_states_ > st.end_id() || fresh.clamped_rewards_ > st.end_id()) {
    r.fail("RandomForest clamped counts are " + std::to_string(fresh.clamped_states_) + " and " +
           std::to_string(fresh.clamped_rewards_) + ", expected at most the " +
           std::to_string(st.end_id()) + " experiences learned");
  }
  fresh.last_changes_ = read_changes(r, nf, static_cast<std::size_t>(cfg_.max_change_regions));
  *this = std::move(fresh);
}

}  // namespace rtmba
