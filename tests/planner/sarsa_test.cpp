// SPDX-License-Identifier: MIT
#include <cstdint>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/model/no_model.hpp>
#include <rtmba/planner/sarsa.hpp>

#include "support/support.hpp"

using namespace rtmba;
using rtmba::test::st;

namespace {

// Two cells: [0, 1) and [1, 2).
StateSpace two_cells() {
  return StateSpace({Axis{0.0, 2.0, 2}});
}

using SarsaAgent = SequentialAgent<NoModel, Sarsa>;

SarsaAgent mcar_agent(const MountainCar& env, std::uint64_t seed) {
  SarsaConfig c;
  c.epsilon = 0.2;
  return SarsaAgent(NoModel{}, Sarsa(StateSpace::uniform(env.bounds(), 10), env.num_actions(), c),
                    SequentialAgentConfig{0, 0, Budget{}, seed});
}

std::vector<EpisodeRecord> run(MountainCar& env, SarsaAgent& agent, int episodes) {
  NoObserver none;
  return run_episodes(env, agent, RunnerConfig{.episodes = episodes, .max_steps = 300}, none,
                      Lockstep{});
}

// The planner's learned state (the agent's checkpoint also holds wall-clock step times).
std::vector<std::uint8_t> learned(const SarsaAgent& agent) {
  BinaryWriter w;
  agent.planner().save(w);
  return w.take();
}

}  // namespace

TEST_CASE("Sarsa: defaults are the reference's alpha 0.3 epsilon 0.1 gamma 0.99 Q0 0 lambda 0.1",
          "[planner][sarsa]") {
  const SarsaConfig cfg;
  CHECK(cfg.alpha == 0.3);
  CHECK(cfg.epsilon == 0.1);
  CHECK(cfg.gamma == 0.99);
  CHECK(cfg.initial_value == 0.0);
  CHECK(cfg.lambda == 0.1);
  CHECK_THROWS_WITH(Sarsa(two_cells(), 2, SarsaConfig{0.3, 0.1, 0.99, 0.0, 1.5}),
                    Catch::Contains("lambda") && Catch::Contains("1.5"));
}

TEST_CASE("Sarsa: a three-step episode with traces matches the hand-computed values",
          "[planner][sarsa]") {
  Sarsa q(two_cells(), 2, SarsaConfig{0.5, 0.0, 0.9, 0.0, 0.5});
  Rng rng = make_rng(1, 0);
  // Seed experiences (no action chosen yet): one-step backups without traces.
  q.observe(Experience{st(0.5), 1, 1.0, st(1.5), true});  // Q(0,1) = 0.5
  q.observe(Experience{st(1.5), 0, 2.0, st(0.5), true});  // Q(1,0) = 1
  REQUIRE(q.value(st(0.5), 1) == 0.5);
  REQUIRE(q.value(st(1.5), 0) == 1.0);
  REQUIRE(q.trace(st(0.5), 1) == 0.0);

  // First action at cell 0: greedy a = 1, its trace 1.
  q.plan(st(0.5), Budget{}, rng);
  REQUIRE(q.select_action(st(0.5), rng) == 1);
  CHECK(q.trace(st(0.5), 1) == 1.0);

  // Step 1: r = -1 to cell 1, where a' = 0 (Q = 1). Target -1 + 0.9 * 1 = -0.1:
  // Q(0,1) = 0.5 + 0.5 * 1 * (-0.1 - 0.5) = 0.2; its trace decays to 0.5.
  q.observe(Experience{st(0.5), 1, -1.0, st(1.5), false});
  CHECK(q.value(st(0.5), 1) == 0.5);  // held until the next action is chosen
  q.plan(st(1.5), Budget{}, rng);
  REQUIRE(q.select_action(st(1.5), rng) == 0);
  CHECK(q.value(st(0.5), 1) == Approx(0.2).epsilon(1e-15));
  CHECK(q.trace(st(0.5), 1) == 0.5);
  CHECK(q.trace(st(1.5), 0) == 1.0);

  // Step 2: r = 0 back to cell 0, a' = 1 (0.2 > 0). Target 0.9 * 0.2 = 0.18:
  // Q(0,1) = 0.2 + 0.5 * 0.5 * (0.18 - 0.2) = 0.195; Q(1,0) = 1 + 0.5 * (0.18 - 1) = 0.59.
  // Then (0,1)'s trace is replaced by 1, (1,0)'s is 0.5.
  q.observe(Experience{st(1.5), 0, 0.0, st(0.5), false});
  q.plan(st(0.5), Budget{}, rng);
  REQUIRE(q.select_action(st(0.5), rng) == 1);
  CHECK(q.value(st(0.5), 1) == Approx(0.195).epsilon(1e-14));
  CHECK(q.value(st(1.5), 0) == Approx(0.59).epsilon(1e-14));
  CHECK(q.trace(st(0.5), 1) == 1.0);
  CHECK(q.trace(st(1.5), 0) == 0.5);

  // Step 3, terminal with r = 3: toward 3 alone, then no traces.
  // Q(0,1) = 0.195 + 0.5 * (3 - 0.195) = 1.5975; Q(1,0) = 0.59 + 0.25 * (3 - 0.59) = 1.1925.
  q.observe(Experience{st(0.5), 1, 3.0, st(0.5), true});
  CHECK(q.value(st(0.5), 1) == Approx(1.5975).epsilon(1e-14));
  CHECK(q.value(st(1.5), 0) == Approx(1.1925).epsilon(1e-14));
  CHECK(q.value(st(0.5), 0) == 0.0);
  CHECK(q.trace(st(0.5), 1) == 0.0);
  CHECK(q.trace(st(1.5), 0) == 0.0);
  CHECK(q.stats().at("sarsa_backups") == 7.0);
  CHECK(q.stats().at("sarsa_traces") == 0.0);
}

TEST_CASE("Sarsa: lambda 0 is one-step Sarsa and a new episode clears the traces",
          "[planner][sarsa]") {
  Sarsa q(two_cells(), 2, SarsaConfig{1.0, 0.0, 0.5, 0.0, 0.0});
  Rng rng = make_rng(2, 0);
  q.observe(Experience{st(1.5), 1, 4.0, st(1.5), true});  // seed: Q(1,1) = 4
  q.plan(st(0.5), Budget{}, rng);
  const Action a0 = q.select_action(st(0.5), rng);
  q.observe(Experience{st(0.5), a0, 1.0, st(1.5), false});
  q.plan(st(1.5), Budget{}, rng);
  REQUIRE(q.select_action(st(1.5), rng) == 1);
  // alpha 1: Q(0,a0) = 1 + 0.5 * 4 = 3; lambda 0 leaves only the new trace.
  CHECK(q.value(st(0.5), a0) == 3.0);
  CHECK(q.trace(st(0.5), a0) == 0.0);
  CHECK(q.trace(st(1.5), 1) == 1.0);
  // An episode cut off without a terminal step: the next episode's first plan() clears traces.
  q.plan(st(0.5), Budget{}, rng);
  CHECK(q.trace(st(1.5), 1) == 0.0);
  CHECK(q.value(st(1.5), 1) == 4.0);
}

TEST_CASE("Sarsa: a SequentialAgent is reproducible by seed and resumes from a checkpoint",
          "[planner][sarsa][checkpoint]") {
  const auto episodes = [](std::uint64_t seed) {
    MountainCar env(MountainCarConfig{.seed = 3});
    SarsaAgent agent = mcar_agent(env, seed);
    std::vector<int> steps;
    for (const EpisodeRecord& r : run(env, agent, 4)) {
      steps.push_back(r.steps);
    }
    return std::pair{steps, learned(agent)};
  };
  const auto [a, bytes_a] = episodes(11);
  const auto [b, bytes_b] = episodes(11);
  const auto [c, bytes_c] = episodes(12);
  CHECK(a == b);
  CHECK(bytes_a == bytes_b);
  CHECK(bytes_a != bytes_c);

  // Two episodes, checkpoint, two more == four in one go (the environment restarted alike).
  MountainCar env(MountainCarConfig{.seed = 3});
  SarsaAgent first = mcar_agent(env, 11);
  run(env, first, 2);
  const std::vector<std::uint8_t> mid = checkpoint_bytes(first);
  SarsaAgent resumed = mcar_agent(env, 11);
  load_checkpoint_bytes(resumed, mid);
  CHECK(learned(resumed) == learned(first));
  MountainCar env2 = env;
  const auto rest_first = run(env, first, 2);
  const auto rest_resumed = run(env2, resumed, 2);
  REQUIRE(rest_first.size() == rest_resumed.size());
  for (std::size_t i = 0; i < rest_first.size(); ++i) {
    CHECK(rest_first[i].steps == rest_resumed[i].steps);
    CHECK(rest_first[i].episode_return == rest_resumed[i].episode_return);
  }
  CHECK(learned(first) == learned(resumed));
  CHECK(first.planner().stats().at("sarsa_backups") > 0.0);

  // Another lambda is refused, naming the setting.
  SarsaConfig other;
  other.epsilon = 0.2;
  other.lambda = 0.5;
  SarsaAgent wrong(NoModel{},
                   Sarsa(StateSpace::uniform(env.bounds(), 10), env.num_actions(), other),
                   SequentialAgentConfig{0, 0, Budget{}, 11});
  CHECK_THROWS_WITH(load_checkpoint_bytes(wrong, mid), Catch::Contains("lambda"));
}
