// SPDX-License-Identifier: MIT
// Checkpoints of a running ThreadedRTMBA: the cut is consistent (every experience is in the
// saved model or queued, exactly once, the batch the model thread is learning included), a
// loaded agent is the saved one, and refused files leave the agent as it was.
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string_view>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/planner/q_learning.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/state_space.hpp>

#include "agent/checkpoint_agents.hpp"

using namespace rtmba;
using namespace rtmba::test;
using Catch::Matchers::Contains;

namespace {

constexpr std::chrono::seconds kWait{30};

// Holds the model thread inside update() while the test looks at the agent.
class Gate {
 public:
  void hold() {
    std::lock_guard lk(mu_);
    held_ = true;
  }

  void release() {
    {
      std::lock_guard lk(mu_);
      held_ = false;
    }
    cv_.notify_all();
  }

  void pass() {
    std::unique_lock lk(mu_);
    ++inside_;
    cv_.notify_all();
    cv_.wait(lk, [&] { return !held_; });
    --inside_;
  }

  void wait_inside() {
    std::unique_lock lk(mu_);
    cv_.wait(lk, [&] { return inside_ > 0; });
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;  // waits on mu_
  bool held_ = false;           // guarded by mu_
  int inside_ = 0;              // guarded by mu_: threads inside pass()
};

// An ExperienceMemory whose update() passes a Gate: it records every experience learned, in
// order, so a test sees losses and duplicates.
struct GatedMemory {
  static constexpr std::string_view kCheckpointType = "ExperienceMemory";

  ExperienceMemory memory{2, 3};
  std::shared_ptr<Gate> gate = std::make_shared<Gate>();

  bool update(std::span<const Experience> batch) {
    gate->pass();
    return memory.update(batch);
  }

  [[nodiscard]] Prediction predict(const State& s, Action a) const { return memory.predict(s, a); }

  [[nodiscard]] Outcome sample(const State& s, Action a, Rng& rng) const {
    return memory.sample(s, a, rng);
  }

  [[nodiscard]] Stats stats() const { return memory.stats(); }

  [[nodiscard]] int num_features() const { return 2; }

  [[nodiscard]] int num_actions() const { return 3; }

  void save(BinaryWriter& w) const { memory.save(w); }

  void load(BinaryReader& r) { memory.load(r); }
};

using Recorder = ThreadedRTMBA<GatedMemory, QLearning>;

Recorder recorder(std::uint64_t seed = 3, int planner_threads = 1) {
  ThreadedConfig c;
  c.seed = seed;
  c.planner_threads = planner_threads;
  c.lower_priority = false;
  State lo(2);
  State hi(2);
  hi << 1.0, 1.0;
  return Recorder(GatedMemory{}, QLearning(StateSpace::uniform(FeatureBounds{lo, hi}, 10), 3), c);
}

State at(int i) {
  State s(2);
  s << 0.001 * (i % 1000), 0.5;
  return s;
}

// The rewards a recorder's model has learned, in order (reward i marks experience i).
std::vector<double> learned_rewards(const Recorder& a) {
  const auto m = a.model();
  std::vector<double> out;
  for (std::size_t i = 0; i < m->memory.size(); ++i) {
    out.push_back(m->memory[i].reward);
  }
  return out;
}

std::vector<std::uint8_t> planner_bytes(const Recorder& a) {
  return a.inspect_planner([](const QLearning& q) {
    BinaryWriter w;
    q.save(w);
    return w.take();
  });
}

std::vector<double> iota(int n) {
  std::vector<double> v;
  for (int i = 0; i < n; ++i) {
    v.push_back(i);
  }
  return v;
}

}  // namespace

TEST_CASE("threaded checkpoint: the batch being learned is queued in the cut, once",
          "[threaded][checkpoint]") {
  Recorder a = recorder();
  a.first_action(at(0));
  REQUIRE(a.wait_learned(kWait));
  a.model()->gate->hold();
  a.next_action(0.0, at(1));  // experience 0: the model thread takes it and waits in update()
  a.model()->gate->wait_inside();
  a.next_action(1.0, at(2));  // experience 1: queued behind it
  const std::vector<std::uint8_t> in_flight = checkpoint_bytes(a);
  a.model()->gate->release();
  REQUIRE(a.wait_learned(kWait));
  CHECK(learned_rewards(a) == iota(2));
  const std::vector<std::uint8_t> after = checkpoint_bytes(a);

  Recorder b = recorder();
  load_checkpoint_bytes(b, in_flight);
  CHECK_FALSE(b.running());
  CHECK(b.model()->memory.size() == 0);  // neither experience is in the saved snapshot
  CHECK(b.stats().at("experiences_learned") == 0.0);
  CHECK(checkpoint_bytes(b) == in_flight);  // the loaded agent is the saved one
  b.start();
  REQUIRE(b.wait_learned(kWait));
  CHECK(learned_rewards(b) == iota(2));  // learned once each, in order
  CHECK(b.stats().at("experiences_learned") == 2.0);
  CHECK(planner_bytes(b) == planner_bytes(a));  // Q-learning saw the same experiences
  CHECK(b.model()->memory.size() == a.model()->memory.size());

  Recorder c = recorder();
  load_checkpoint_bytes(c, after);
  CHECK(c.model()->memory.size() == 2);
  CHECK(checkpoint_bytes(c) == after);
  // The episode goes on where it was: the previous state and action were saved.
  c.start();
  c.next_action(2.0, at(3));
  REQUIRE(c.wait_learned(kWait));
  CHECK(learned_rewards(c) == iota(3));
}

TEST_CASE("threaded checkpoint: cuts taken while running lose and repeat nothing",
          "[threaded][checkpoint]") {
  Recorder a = recorder(3, 2);
  a.first_action(at(0));
  std::vector<std::pair<int, std::vector<std::uint8_t>>> cuts;  // (experiences appended, bytes)
  constexpr int kSteps = 600;
  for (int i = 0; i < kSteps; ++i) {
    a.next_action(static_cast<double>(i), at(i + 1));
    if (i % 41 == 0) {
      cuts.emplace_back(i + 1, checkpoint_bytes(a));
    }
  }
  a.last_action(static_cast<double>(kSteps));
  REQUIRE(a.wait_learned(kWait));
  CHECK(learned_rewards(a) == iota(kSteps + 1));
  for (const auto& [appended, bytes] : cuts) {
    INFO("cut after " << appended << " experiences");
    Recorder b = recorder(3, 1);  // another planner thread count loads
    load_checkpoint_bytes(b, bytes);
    const double learned_at_cut = b.stats().at("experiences_learned");
    CHECK(static_cast<double>(b.model()->memory.size()) == learned_at_cut);
    b.start();
    REQUIRE(b.wait_learned(kWait));
    CHECK(learned_rewards(b) == iota(appended));
    CHECK(b.stats().at("act_calls") == static_cast<double>(appended + 1));  // + first_action
  }
}

TEST_CASE("threaded checkpoint: forest + UCT saved while planning loads as the saved agent",
          "[threaded][checkpoint]") {
  MountainCar env(MountainCarConfig{.stochastic = true, .seed = 11});
  auto a = threaded_forest_uct(env);
  std::vector<std::uint8_t> bytes;
  std::int64_t acts = 0;
  for (int episode = 0; episode < 3; ++episode) {
    env.reset();
    if (episode == 2) {
      // The checkpoint's episode starts at rest in the valley: the goal is 1.1 away and the car
      // gains at most 0.004 in speed per step, so step 20 comes before any goal whatever the
      // threads' timing makes the agent do (a random start could end the episode before it).
      State valley(2);
      valley << -0.5, 0.0;
      env.set_state(valley);
    }
    Action act = a.first_action(env.sensation());
    ++acts;
    for (int step = 0; step < 40; ++step) {
      const double r = env.apply(act);
      if (env.terminal()) {
        a.last_action(r);
        break;
      }
      act = a.next_action(r, env.sensation());
      ++acts;
      if (episode == 2 && step == 20) {
        bytes = checkpoint_bytes(a);  // mid-episode, threads planning
      }
    }
    REQUIRE(a.wait_learned(kWait));  // a model version before the checkpoint's episode
  }
  REQUIRE_FALSE(bytes.empty());
  const CheckpointInfo info = checkpoint_info(bytes);
  CHECK(info.agent == "ThreadedRTMBA");
  CHECK(info.model == "RandomForest");
  CHECK(info.planner == "UCT");

  auto b = threaded_forest_uct(env);
  load_checkpoint_bytes(b, bytes);
  CHECK(checkpoint_bytes(b) == bytes);  // model, planner values, queue and counters
  const Stats s = b.stats();
  CHECK(s.at("act_calls") > 0.0);
  CHECK(s.at("act_calls") < static_cast<double>(acts));
  CHECK(s.at("model_versions") >= 1.0);
  // The loaded agent continues its episode and plans from the loaded values.
  b.start();
  const Action next = b.next_action(-1.0, env.sensation());
  CHECK(next >= 0);
  CHECK(next < 3);
  REQUIRE(b.wait_learned(kWait));
  b.stop();
  CHECK(b.stats().at("experiences_learned") > s.at("experiences_learned"));
}

TEST_CASE("threaded checkpoint: a captured cut is serialized on another thread as the agent acts",
          "[threaded][checkpoint]") {
  Recorder a = recorder();
  a.first_action(at(0));
  for (int i = 0; i < 5; ++i) {
    a.next_action(static_cast<double>(i), at(i + 1));
  }
  const ThreadedCheckpoint<GatedMemory, QLearning> cut = a.capture_checkpoint();
  std::vector<std::uint8_t> bytes;
  std::thread saver([&] { bytes = checkpoint_bytes(cut); });
  for (int i = 5; i < 50; ++i) {  // the action thread goes on meanwhile
    a.next_action(static_cast<double>(i), at(i + 1));
  }
  saver.join();
  Recorder b = recorder();
  load_checkpoint_bytes(b, bytes);
  CHECK(b.stats().at("act_calls") == 6.0);
  b.start();
  REQUIRE(b.wait_learned(kWait));
  CHECK(learned_rewards(b) == iota(5));
}

TEST_CASE("threaded checkpoint: a load while running restarts the threads on the loaded state",
          "[threaded][checkpoint]") {
  Recorder a = recorder();
  a.first_action(at(0));
  for (int i = 0; i < 5; ++i) {
    a.next_action(static_cast<double>(i), at(i + 1));
  }
  REQUIRE(a.wait_learned(kWait));
  const std::vector<std::uint8_t> five = checkpoint_bytes(a);
  for (int i = 5; i < 9; ++i) {
    a.next_action(static_cast<double>(i), at(i + 1));
  }
  REQUIRE(a.wait_learned(kWait));
  REQUIRE(a.running());
  load_checkpoint_bytes(a, five);
  CHECK(a.running());
  CHECK(learned_rewards(a) == iota(5));
  a.next_action(5.0, at(6));
  REQUIRE(a.wait_learned(kWait));
  CHECK(learned_rewards(a) == iota(6));
}

TEST_CASE("threaded checkpoint: mismatches are refused and leave the agent unchanged",
          "[threaded][checkpoint]") {
  Recorder a = recorder(3);
  a.first_action(at(0));
  a.next_action(0.0, at(1));
  REQUIRE(a.wait_learned(kWait));
  const std::vector<std::uint8_t> bytes = checkpoint_bytes(a);

  Recorder other_seed = recorder(4);
  other_seed.first_action(at(0));
  other_seed.next_action(7.0, at(1));
  REQUIRE(other_seed.wait_learned(kWait));
  other_seed.stop();
  const std::vector<std::uint8_t> before = checkpoint_bytes(other_seed);
  CHECK_THROWS_WITH(load_checkpoint_bytes(other_seed, bytes),
                    Contains("agent seed is 3 in the checkpoint but 4"));
  CHECK(checkpoint_bytes(other_seed) == before);

  // A sequential agent's checkpoint is another agent kind.
  MountainCar env(MountainCarConfig{.seed = 1});
  auto seq = forest_uct(env);
  auto threaded = threaded_forest_uct(env);
  const std::vector<std::uint8_t> fresh = checkpoint_bytes(threaded);
  CHECK_THROWS_WITH(load_checkpoint_bytes(threaded, checkpoint_bytes(seq)),
                    Contains("agent kind is 'SequentialAgent' in the checkpoint but "
                             "'ThreadedRTMBA'"));
  CHECK(checkpoint_bytes(threaded) == fresh);

  // A truncated file is refused too.
  a.stop();
  const std::vector<std::uint8_t> stopped = checkpoint_bytes(a);
  const std::vector<std::uint8_t> truncated(bytes.begin(), bytes.end() - 9);
  CHECK_THROWS_AS(load_checkpoint_bytes(a, truncated), CheckpointError);
  CHECK(checkpoint_bytes(a) == stopped);
}
