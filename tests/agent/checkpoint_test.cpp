// SPDX-License-Identifier: MIT
// Checkpoints of sequential agents: a resumed agent continues exactly where the saved one was
// (same episode lines as an uninterrupted run), mismatches are refused naming both values, and a
// refused file leaves the agent as it was.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/agent/texplore.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/no_model.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/model/tabular_model.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/q_learning.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/planner/value_iteration.hpp>

#include "agent/checkpoint_agents.hpp"
#include <unistd.h>

using namespace rtmba;
using namespace rtmba::test;
using Catch::Matchers::Contains;

namespace {

// An episode line without wall times: what an exact resume must reproduce.
struct Line {
  int episode;
  double ret;
  int steps;
  bool terminal;
  Stats stats;

  bool operator==(const Line&) const = default;
};

std::vector<Line> lines(const std::vector<EpisodeRecord>& records, int first_episode) {
  std::vector<Line> out;
  for (const EpisodeRecord& r : records) {
    Stats s;
    for (const auto& [k, v] : r.agent_stats) {
      if (k.find("seconds") == std::string::npos) {
        s.emplace(k, v);
      }
    }
    out.push_back(Line{first_episode + r.episode, r.episode_return, r.steps, r.terminal, s});
  }
  return out;
}

template <class Make>
void check_exact_resume(Make make, int steps = 25) {
  // Uninterrupted: 20 episodes.
  MountainCar env_a(MountainCarConfig{.stochastic = true, .seed = 11});
  auto a = make(env_a);
  const auto all =
      lines(run_episodes(env_a, a, RunnerConfig{.episodes = 20, .max_steps = steps}), 0);
  // Interrupted: 10 episodes, save, a new agent loads, 10 more.
  MountainCar env_b(MountainCarConfig{.stochastic = true, .seed = 11});
  auto b = make(env_b);
  auto first = lines(run_episodes(env_b, b, RunnerConfig{.episodes = 10, .max_steps = steps}), 0);
  const std::vector<std::uint8_t> bytes = checkpoint_bytes(b);
  auto c = make(env_b);
  load_checkpoint_bytes(c, bytes);
  REQUIRE(checkpoint_bytes(c) == bytes);  // the loaded agent is the saved one
  const auto second = lines(
      run_episodes(env_b, c, RunnerConfig{.episodes = 10, .max_steps = steps, .seed_agent = false}),
      10);
  first.insert(first.end(), second.begin(), second.end());
  REQUIRE(first.size() == all.size());
  for (std::size_t i = 0; i < all.size(); ++i) {
    INFO("episode " << i);
    CHECK(first[i].ret == all[i].ret);
    CHECK(first[i].steps == all[i].steps);
    CHECK(first[i].stats == all[i].stats);
  }
}

}  // namespace

TEST_CASE("checkpoint: forest + UCT resumes exactly", "[agent][checkpoint]") {
  check_exact_resume([](const MountainCar& env) { return forest_uct(env); });
}

// Capped models: 20 episodes of up to `steps` steps under a cap small enough that the models
// forget before the save (after 10 episodes) and after it.
template <class Make>
void check_capped_resume(Make make, const char* forgotten_key, int steps = 25) {
  MountainCar env(MountainCarConfig{.stochastic = true, .seed = 11});
  auto a = make(env);
  const auto records = run_episodes(env, a, RunnerConfig{.episodes = 10, .max_steps = steps});
  REQUIRE(records.back().agent_stats.at(forgotten_key) > 0.0);  // forgot before the save
  check_exact_resume(make, steps);
}

TEST_CASE("checkpoint: capped forest + UCT resumes exactly", "[agent][checkpoint]") {
  check_capped_resume([](const MountainCar& env) { return forest_uct(env, 7, 100); },
                      "model.model_forgotten");
}

TEST_CASE("checkpoint: capped R-Max resumes exactly", "[agent][checkpoint]") {
  check_capped_resume([](const MountainCar& env) { return rmax(env, 100); },
                      "model.model_forgotten");
}

TEST_CASE("checkpoint: capped Dyna resumes exactly", "[agent][checkpoint]") {
  // A cap above one chunk of 256 experiences: the memory saves a partly forgotten first chunk.
  check_capped_resume([](const MountainCar& env) { return dyna(env, 272); }, "model.forgotten", 40);
}

TEST_CASE("checkpoint: forest + value iteration resumes exactly", "[agent][checkpoint]") {
  check_exact_resume([](const MountainCar& env) { return forest_vi(env); });
}

TEST_CASE("checkpoint: R-Max (tabular + value iteration) resumes exactly", "[agent][checkpoint]") {
  check_exact_resume([](const MountainCar& env) { return rmax(env); });
}

TEST_CASE("checkpoint: Q-learning resumes exactly", "[agent][checkpoint]") {
  check_exact_resume([](const MountainCar& env) { return qlearner(env); });
}

TEST_CASE("checkpoint: Dyna resumes exactly", "[agent][checkpoint]") {
  check_exact_resume([](const MountainCar& env) { return dyna(env); });
}

TEST_CASE("checkpoint: mismatches are refused naming both values, the agent unchanged",
          "[agent][checkpoint]") {
  MountainCar env(MountainCarConfig{.seed = 2});
  auto trained = forest_uct(env);
  (void)run_episodes(env, trained, RunnerConfig{.episodes = 1, .max_steps = 15});
  const std::vector<std::uint8_t> bytes = checkpoint_bytes(trained);

  SECTION("another planner type") {
    auto other = forest_vi(env);
    const auto before = checkpoint_bytes(other);
    REQUIRE_THROWS_WITH(load_checkpoint_bytes(other, bytes),
                        Contains("planner type is 'UCT' in the checkpoint but 'ValueIteration'"));
    REQUIRE(checkpoint_bytes(other) == before);
  }
  SECTION("another model type") {
    auto other = qlearner(env);
    REQUIRE_THROWS_WITH(load_checkpoint_bytes(other, bytes),
                        Contains("model type is 'RandomForest' in the checkpoint but 'NoModel'"));
  }
  SECTION("another setting") {
    auto other = forest_uct(env, /*seed=*/99);
    const auto before = checkpoint_bytes(other);
    REQUIRE_THROWS_WITH(load_checkpoint_bytes(other, bytes), Contains("seed is"));
    REQUIRE(checkpoint_bytes(other) == before);
  }
  SECTION("another max_experiences") {
    auto other = forest_uct(env, 7, 100);
    const auto before = checkpoint_bytes(other);
    REQUIRE_THROWS_WITH(load_checkpoint_bytes(other, bytes),
                        Contains("RandomForest max_experiences is 0 in the checkpoint but 100"));
    REQUIRE(checkpoint_bytes(other) == before);
  }
  SECTION("a newer format version") {
    std::vector<std::uint8_t> newer = bytes;
    newer[8] = static_cast<std::uint8_t>(kCheckpointFormatVersion + 1);
    auto other = forest_uct(env);
    REQUIRE_THROWS_WITH(
        load_checkpoint_bytes(other, newer),
        Contains("format version is " + std::to_string(kCheckpointFormatVersion + 1)) &&
            Contains("newer"));
  }
  SECTION("a flipped payload bit") {
    std::vector<std::uint8_t> bad = bytes;
    bad[bad.size() / 2] ^= 0x10U;
    auto other = forest_uct(env);
    const auto before = checkpoint_bytes(other);
    REQUIRE_THROWS_WITH(load_checkpoint_bytes(other, bad), Contains("checksum"));
    REQUIRE(checkpoint_bytes(other) == before);
  }
}

TEST_CASE("checkpoint: save_checkpoint writes a file load_checkpoint reads",
          "[agent][checkpoint]") {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("rtmba_checkpoint_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  MountainCar env(MountainCarConfig{.seed = 5});
  auto a = dyna(env);
  (void)run_episodes(env, a, RunnerConfig{.episodes = 2, .max_steps = 50});
  save_checkpoint(a, dir / "dyna.ckpt");
  const CheckpointInfo info = read_checkpoint_info(dir / "dyna.ckpt");
  CHECK(info.agent == "SequentialAgent");
  CHECK(info.model == "ExperienceMemory");
  CHECK(info.planner == "Dyna");
  CHECK(info.num_features == 2);
  CHECK(info.num_actions == 3);
  auto b = dyna(env);
  load_checkpoint(b, dir / "dyna.ckpt");
  CHECK(checkpoint_bytes(b) == checkpoint_bytes(a));
  CHECK(b.model().size() == a.model().size());
  REQUIRE_THROWS_WITH(load_checkpoint(b, dir / "missing.ckpt"), Contains("missing.ckpt"));
  std::filesystem::remove_all(dir);
}

namespace {

// The payload of checkpoint bytes of forest_uct(env) (seed 7) without the forest's combo
// field (version 3), which follows its reward range and max_experiences.
std::vector<std::uint8_t> without_combo(std::vector<std::uint8_t> payload) {
  BinaryWriter pattern;  // reward range, max_experiences 0, combo 0 (the average)
  pattern.f64(MountainCar::kStepReward);
  pattern.f64(MountainCar::kGoalReward);
  pattern.u64(0);
  pattern.i64(0);
  const auto at =
      std::search(payload.begin(), payload.end(), pattern.data().begin(), pattern.data().end());
  REQUIRE(at != payload.end());
  payload.erase(at + 24, at + 32);
  return payload;
}

// `payload` under a header of format `version`, its size and checksum rewritten.
std::vector<std::uint8_t> with_header(const CheckpointInfo& info,
                                      std::uint32_t version,
                                      const std::vector<std::uint8_t>& payload) {
  BinaryWriter w;
  w.bytes(std::span(reinterpret_cast<const std::uint8_t*>(kCheckpointMagic.data()),  // NOLINT
                    kCheckpointMagic.size()));
  w.u32(version);
  w.string(info.library_version);
  w.string(info.agent);
  w.string(info.model);
  w.string(info.planner);
  w.i64(info.num_features);
  w.i64(info.num_actions);
  w.size(payload.size());
  w.u32(crc32(payload));
  w.bytes(payload);
  return w.take();
}

// The version-2 file of version-3 checkpoint bytes of forest_uct(env) (seed 7): the same bytes
// without the forest's combo field.
std::vector<std::uint8_t> as_version_2(const std::vector<std::uint8_t>& v3) {
  BinaryReader header(v3, "test");
  const CheckpointInfo info = detail::read_checkpoint_header(header);
  std::vector<std::uint8_t> payload(v3.begin() + static_cast<std::ptrdiff_t>(header.position()),
                                    v3.end());
  return with_header(info, 2, without_combo(std::move(payload)));
}

// The version-1 file of version-3 checkpoint bytes of forest_uct(env) (seed 7): the same bytes
// without the forest's combo field and UCT's state-prior field, which follows its q_init range,
// with the header's version, payload size and checksum rewritten.
std::vector<std::uint8_t> as_version_1(const std::vector<std::uint8_t>& v3) {
  BinaryReader header(v3, "test");
  const CheckpointInfo info = detail::read_checkpoint_header(header);
  std::vector<std::uint8_t> payload = without_combo(std::vector<std::uint8_t>(
      v3.begin() + static_cast<std::ptrdiff_t>(header.position()), v3.end()));
  const UCTConfig uc;
  BinaryWriter pattern;  // q_init range, no prior, rollout and query modes, seed
  pattern.f64(uc.q_init_lo);
  pattern.f64(uc.q_init_hi);
  pattern.i64(0);
  pattern.i64(static_cast<std::int64_t>(uc.rollout));
  pattern.i64(static_cast<std::int64_t>(uc.query));
  pattern.i64(static_cast<std::int64_t>(derive_seed(7, kPlannerSeedStream)));
  const auto at =
      std::search(payload.begin(), payload.end(), pattern.data().begin(), pattern.data().end());
  REQUIRE(at != payload.end());
  payload.erase(at + 16, at + 24);
  return with_header(info, 1, payload);
}

}  // namespace

TEST_CASE("checkpoint: a version-1 file loads into a UCT without a state prior, not with one",
          "[agent][checkpoint]") {
  MountainCar env(MountainCarConfig{.stochastic = true, .seed = 3});
  auto a = forest_uct(env);
  (void)run_episodes(env, a, RunnerConfig{.episodes = 2, .max_steps = 30});
  const std::vector<std::uint8_t> v3 = checkpoint_bytes(a);
  const std::vector<std::uint8_t> v1 = as_version_1(v3);
  REQUIRE(v1.size() == v3.size() - 16);
  REQUIRE(checkpoint_info(v1).format_version == 1);
  auto b = forest_uct(env);
  load_checkpoint_bytes(b, v1);
  CHECK(checkpoint_bytes(b) == v3);  // the same agent, now written as version 3
  const auto prior = [](const State& s) { return -std::abs(s[0]); };
  auto with = forest_uct(env, 7, 0, prior);
  const auto before = checkpoint_bytes(with);
  CHECK_THROWS_WITH(
      load_checkpoint_bytes(with, v1),
      Contains("UCT state_prior is absent (format version 1) in the checkpoint but 1"));
  CHECK(checkpoint_bytes(with) == before);
  // Version 2 and later compare the field both ways.
  CHECK_THROWS_WITH(load_checkpoint_bytes(with, v3),
                    Contains("UCT state_prior is 0 in the checkpoint but 1"));
  auto without = forest_uct(env);
  CHECK_THROWS_WITH(load_checkpoint_bytes(without, before),
                    Contains("UCT state_prior is 1 in the checkpoint but 0"));
}

TEST_CASE("checkpoint: a version-2 file loads into an averaging forest, not another combo",
          "[agent][checkpoint]") {
  MountainCar env(MountainCarConfig{.stochastic = true, .seed = 3});
  auto a = forest_uct(env);
  (void)run_episodes(env, a, RunnerConfig{.episodes = 2, .max_steps = 30});
  const std::vector<std::uint8_t> v3 = checkpoint_bytes(a);
  const std::vector<std::uint8_t> v2 = as_version_2(v3);
  REQUIRE(v2.size() == v3.size() - 8);
  REQUIRE(checkpoint_info(v2).format_version == 2);
  auto b = forest_uct(env);
  load_checkpoint_bytes(b, v2);
  CHECK(checkpoint_bytes(b) == v3);
  auto best = forest_uct(env, 7, 0, {}, ForestCombo::kBest);
  const auto before = checkpoint_bytes(best);
  CHECK_THROWS_WITH(
      load_checkpoint_bytes(best, v2),
      Contains("RandomForest combo is absent (format version 2) in the checkpoint but 1"));
  CHECK(checkpoint_bytes(best) == before);
  CHECK_THROWS_WITH(load_checkpoint_bytes(best, v3),
                    Contains("RandomForest combo is 0 in the checkpoint but 1"));
  // A forest that picks its best tree resumes bit for bit.
  auto c = forest_uct(env, 7, 0, {}, ForestCombo::kBest);
  (void)run_episodes(env, c, RunnerConfig{.episodes = 1, .max_steps = 30});
  auto d = forest_uct(env, 7, 0, {}, ForestCombo::kBest);
  load_checkpoint_bytes(d, checkpoint_bytes(c));
  CHECK(checkpoint_bytes(d) == checkpoint_bytes(c));
}
