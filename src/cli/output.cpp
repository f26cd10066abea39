// SPDX-License-Identifier: MIT
#include "cli/output.hpp"

#include <rtmba/version.hpp>

#include "cli/clock_choice.hpp"
#include "cli/faults.hpp"
#include <rtmba_build_info.hpp>
#include <unistd.h>

namespace rtmba::cli {
namespace {

nlohmann::ordered_json state_json(const State& s) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (const double x : s) {
    a.push_back(x);
  }
  return a;
}

}  // namespace

nlohmann::ordered_json config_json(const Registry& registry,
                                   const RunConfig& cfg,
                                   const nlohmann::ordered_json& settings) {
  nlohmann::ordered_json j = {
      {"type", "config"},
      {"version", kVersion},
      {"commit", build_info::kCommit},
      {"dirty", build_info::kDirty},
      {"command", "run"},
      {"agent", cfg.agent},
      {"env", cfg.env},
      {"episodes", cfg.episodes},
      {"trials", cfg.trials},
      {"seed", cfg.seed},
      {"seeds", "trial t: env derive_seed(seed, 2t), agent derive_seed(seed, 2t+1)"},
      {"clock", "lockstep"},
      {"clock_hz", nullptr},
      {"speedup", nullptr},
      {"out", cfg.out},
      {"trace",
       cfg.trace.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(cfg.trace)}};
  const FamilyEntry& family = *registry.family(cfg.agent);
  registry.env(cfg.env)->config_fields(cfg, j);
  write_fault_fields(cfg, j);
  write_clock_fields(cfg, j);
  family.config_fields(cfg, j);
  const bool threaded = family.threaded && family.threaded(cfg);
  j["threaded"] = threaded;
  if (threaded) {
    j["planner_threads"] = cfg.int32("--planner-threads");
  }
  const ClockChoice clock = choose_clock(registry, cfg);
  j["clock"] = clock.name();
  if (clock.kind != ClockChoice::Kind::kLockstep) {
    j["clock_hz"] = clock.hz;
    j["speedup"] = clock.speedup;
  }
  j["preset"] =
      cfg.preset.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(cfg.preset);
  j["preset_values"] = preset_values_json(registry, cfg);
  j["settings"] = settings;
  return j;
}

nlohmann::ordered_json episode_json(const EpisodeRecord& r) {
  nlohmann::ordered_json stats = nlohmann::ordered_json::object();
  for (const auto& [k, v] : r.agent_stats) {
    stats[k] = v;
  }
  nlohmann::ordered_json j = {
      {"type", "episode"},
      {"trial", r.trial},
      {"episode", r.episode},
      {"return", r.episode_return},
      {"steps", r.steps},
      {"terminal", r.terminal},
      {"stopped", r.stopped},
      {"wall_seconds", r.wall_seconds},
      {"act_latency",
       {{"p50", r.act_latency.p50}, {"p99", r.act_latency.p99}, {"max", r.act_latency.max}}},
      {"deadline_misses", r.deadline_misses},
      {"held_steps", r.held_steps},
      {"late_answers", r.late_answers},
      {"max_lateness", r.max_lateness_seconds},
      {"clock_overruns", r.clock_overruns}};
  // The faults' counts, only where the fault is on (docs/faults.md).
  if (r.dropped_readings) {
    j["dropped_readings"] = *r.dropped_readings;
  }
  if (r.max_period_jitter) {
    j["max_period_jitter"] = *r.max_period_jitter;
  }
  j["stats"] = std::move(stats);
  return j;
}

nlohmann::ordered_json step_json(const StepRecord& r) {
  return {{"trial", r.trial},
          {"episode", r.episode},
          {"step", r.step},
          {"state", state_json(r.state)},
          {"action", r.action},
          {"reward", r.reward},
          {"next_state", state_json(r.next_state)},
          {"terminal", r.terminal},
          {"held", r.held}};
}

std::string json_line(const nlohmann::ordered_json& j) {
  return j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

Progress::Progress(int trials, int episodes)
    : enabled_(isatty(STDERR_FILENO) == 1), trials_(trials), episodes_(episodes) {}

void Progress::episode_done(const EpisodeRecord& r) {
  if (!enabled_) {
    return;
  }
  ++done_;
  sum_ += r.episode_return;
  constexpr int kWidth = 30;
  const int filled = done_ * kWidth / episodes_;
  std::fprintf(stderr, "\rtrial %d/%d [%-*s] %d/%d episodes  last %.1f  mean %.1f ", r.trial + 1,
               trials_, kWidth, std::string(static_cast<std::size_t>(filled), '#').c_str(), done_,
               episodes_, r.episode_return, sum_ / done_);
  std::fflush(stderr);
}

void Progress::trial_done() {
  if (enabled_) {
    std::fputc('\n', stderr);
  }
  done_ = 0;
  sum_ = 0.0;
}

}  // namespace rtmba::cli
