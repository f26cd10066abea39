// SPDX-License-Identifier: MIT
// RTMBA learning in real time (issue 5): the threaded forest + UCT agent on deterministic
// Mountain Car with the world paced at 25 Hz (FixedRate), as in the paper's section IV-A. These
// tests measure wall time and learning under a real clock, so they run alone (RUN_SERIAL) and in
// the Release test run only; their bounds leave room for a loaded machine, and the figures of a
// 10-seed study are in benchmarks/paper.
#include <numeric>

#include <catch2/catch.hpp>

#include <rtmba/agent/texplore.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/experiment/runner.hpp>

using namespace rtmba;

namespace {

constexpr int kOptimalSteps = 73;  // from (0, 0), the optimum of deterministic Mountain Car

std::vector<EpisodeRecord> run_rtmba(std::uint64_t seed, int episodes, double hz) {
  const TrialSeeds seeds = trial_seeds(seed, 0);
  MountainCar env(MountainCarConfig{.stochastic = false, .seed = seeds.env});
  auto agent = make_texplore_threaded(describe_task(env), TexploreOptions{.seed = seeds.agent});
  NoObserver none;
  return run_episodes(env, agent, RunnerConfig{.episodes = episodes}, none, FixedRate(hz));
}

double mean_steps(const std::vector<EpisodeRecord>& records, int first, int last) {
  double sum = 0.0;
  for (int e = first; e <= last; ++e) {
    sum += records[static_cast<std::size_t>(e - 1)].steps;
  }
  return sum / (last - first + 1);
}

}  // namespace

TEST_CASE("RTMBA at 25 Hz: learns Mountain Car within 30 episodes, median act() under 4 ms",
          "[realtime][slow][threaded]") {
  const std::uint64_t seed = 1;
  CAPTURE(seed);
  const auto records = run_rtmba(seed, 30, 25.0);
  REQUIRE(records.size() == 30);
  for (const auto& r : records) {
    UNSCOPED_INFO("episode " << r.episode + 1 << ": " << r.steps << " steps, " << r.wall_seconds
                             << " s, act max " << r.act_latency.max * 1e6 << " us");
  }
  // The paper: every RTMBA run finishes its first episode "within 20 seconds"; at 25 Hz that is
  // at most 500 steps. 60 s leaves room for a loaded machine (the measured figure is ~16 s).
  CHECK(records.front().wall_seconds < 60.0);
  // Issue 5: at most 1.5 x the optimal 73 steps over episodes 26-30.
  CHECK(mean_steps(records, 26, 30) <= 1.5 * kOptimalSteps);
  // Every episode reached the goal after the first ten.
  for (int e = 11; e <= 30; ++e) {
    CHECK(records[static_cast<std::size_t>(e - 1)].terminal);
  }
  // The action thread answers without waiting for planning: the episodes' median act() stays
  // under a tenth of the 40 ms period. The bound only catches an act() that plans or waits for
  // the planner; the latency itself (microseconds) is measured and printed by
  // benchmarks/micro/bench_agent_latency.cpp (docs/latency.md).
  std::vector<double> medians;
  for (const auto& r : records) {
    medians.push_back(r.act_latency.p50);
  }
  CHECK(quantile_in_place(medians, 0.5) < 0.004);
}
