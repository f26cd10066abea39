// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief ThreadedCheckpoint: a consistent cut of a running ThreadedRTMBA and its payload
/// (docs/checkpoints.md).

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>
#include <utility>

#include <rtmba/agent/detail/threaded_core.hpp>
#include <rtmba/agent/threaded_config.hpp>
#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/experience_io.hpp>
#include <rtmba/util/random.hpp>

namespace rtmba {

template <Model M, PlannerFor<M> P>
class ThreadedRTMBA;

/// @brief A consistent cut of a running ThreadedRTMBA, taken by its capture_checkpoint() on the
/// action thread; immutable, so it may be serialized on any thread (checkpoint_bytes(),
/// save_checkpoint() of agent/checkpoint.hpp) while the agent goes on acting. The file is the
/// agent's checkpoint: load it into a ThreadedRTMBA with load_checkpoint().
///
/// @par Thread safety
/// Immutable after capture: any thread may serialize it, several at once.
template <Model M, PlannerFor<M> P>
class ThreadedCheckpoint {
 public:
  /// @brief The agent kind written in checkpoint headers.
  static constexpr std::string_view kCheckpointKind = "ThreadedRTMBA";

  /// @brief The model type written in checkpoint headers.
  static constexpr std::string_view checkpoint_model() { return M::kCheckpointType; }

  /// @brief The planner type written in checkpoint headers.
  static constexpr std::string_view checkpoint_planner() { return P::kCheckpointType; }

  /// @brief The agent's parameters.
  [[nodiscard]] const ThreadedConfig& config() const { return config_; }

  /// @brief Experiences in the cut that the model has not learned yet (queued in the file).
  [[nodiscard]] std::size_t queued() const { return cut_.queued.size(); }

  /// @brief Writes the checkpoint payload (docs/checkpoints.md).
  void save_state(BinaryWriter& w) const {
    w.i64(config_.num_features);
    w.i64(config_.num_actions);
    w.u64(config_.seed);
    w.i64(config_.planner_threads);
    cut_.model->save(w);
    cut_.planner.save(w);
    w.u64(cut_.versions);
    w.u64(cut_.learned);
    w.u64(cut_.dropped);
    w.size(cut_.queued.size());
    for (const Experience& e : cut_.queued) {
      write_experience(w, e);
    }
    w.u64(cut_.plan_steps);
    write_rng(w, rng_);
    w.boolean(prev_state_.has_value());
    if (prev_state_) {
      write_state(w, *prev_state_);
    }
    w.i32(prev_action_);
    w.u64(acts_);
    w.u64(states_out_);
    w.u64(rewards_out_);
  }

 private:
  friend class ThreadedRTMBA<M, P>;

  // The most experiences a checkpoint's update list may hold (as ExperienceMemory's limit).
  static constexpr std::uint64_t kMaxQueued = std::uint64_t{1} << 32U;

  ThreadedCheckpoint(ThreadedConfig config,
                     detail::ThreadedCut<M, P> cut,
                     Rng rng,
                     std::optional<State> prev_state,
                     Action prev_action,
                     std::uint64_t acts,
                     std::uint64_t states_out,
                     std::uint64_t rewards_out)
      : config_(std::move(config)),
        cut_(std::move(cut)),
        rng_(rng),
        prev_state_(std::move(prev_state)),
        prev_action_(prev_action),
        acts_(acts),
        states_out_(states_out),
        rewards_out_(rewards_out) {}

  // Reads what save_state() wrote into fresh objects: the model into a copy of `model`, the
  // planner into `planner` (a copy of the agent's); `config` is the loading agent's, whose sizes
  // and seed the payload must have (the planner thread count is a resource, not learned state:
  // any count loads).
  static ThreadedCheckpoint read(BinaryReader& r,
                                 const ThreadedConfig& config,
                                 const M& model,
                                 P planner) {
    r.same_i64("agent num_features", config.num_features);
    r.same_i64("agent num_actions", config.num_actions);
    r.same_u64("agent seed", config.seed);
    static_cast<void>(r.i64_in("agent planner threads", 1, kMaxPlannerThreads));
    auto loaded_model = std::make_shared<M>(model);
    loaded_model->load(r);
    detail::ThreadedCut<M, P> cut{std::move(loaded_model), std::move(planner), 0, 0, 0, {}, 0};
    cut.planner.load(r);
    cut.versions = r.u64("agent model versions");
    cut.learned = r.u64("agent experiences learned");
    cut.dropped = r.u64("agent experiences dropped");
    const std::size_t n =
        r.count("agent queued experiences", kMaxQueued, experience_min_bytes(config.num_features));
    cut.queued.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      cut.queued.push_back(
          read_experience(r, config.num_features, config.num_actions, "queued experience", i));
    }
    cut.plan_steps = r.u64("agent plan steps");
    const Rng rng = read_rng(r, "agent generator");
    std::optional<State> prev;
    if (r.boolean("agent has a previous state")) {
      prev = read_state(r, config.num_features, "agent previous state");
    }
    const Action prev_action = r.i32_in("agent previous action", 0, config.num_actions - 1);
    const std::uint64_t acts = r.u64("agent act calls");
    const std::uint64_t states_out = r.u64("agent states out of bounds");
    const std::uint64_t rewards_out = r.u64("agent rewards out of range");
    r.expect_end("agent payload");
    return ThreadedCheckpoint(config, std::move(cut), rng, std::move(prev), prev_action, acts,
                              states_out, rewards_out);
  }

  ThreadedConfig config_;
  detail::ThreadedCut<M, P> cut_;
  Rng rng_;
  std::optional<State> prev_state_;
  Action prev_action_;
  std::uint64_t acts_;
  std::uint64_t states_out_;
  std::uint64_t rewards_out_;
};

}  // namespace rtmba
