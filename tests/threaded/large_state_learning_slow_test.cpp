// SPDX-License-Identifier: MIT
// States of 20 and 64 features through the paper's forest + UCT in both agents: a corridor whose
// first feature is the position and whose other features are constant distractors. The agents
// must learn to walk to the goal (10 steps) instead of wandering (a random walk from the wall
// needs about 100 steps, so nearly every random episode hits the 60-step cap).
#include <algorithm>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/texplore.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/experiment/runner.hpp>

#include <threaded/fakes.hpp>

using namespace rtmba;

namespace {

constexpr double kStep = 0.1;
constexpr int kCap = 60;

// Feature 0: position in [0, 1]; action 0 moves right, action 1 left (a wall at 0). The episode
// ends when the position reaches 1; every step costs -1 (0 on the goal step, as Mountain Car).
class Corridor {
 public:
  explicit Corridor(int features) : features_(features) {}

  [[nodiscard]] State sensation() const {
    State s = State::Constant(features_, 0.5);
    s[0] = x_;
    return s;
  }

  double apply(Action a) {
    x_ = std::clamp(x_ + (a == 0 ? kStep : -kStep), 0.0, 1.0);
    return terminal() ? 0.0 : -1.0;
  }

  [[nodiscard]] bool terminal() const { return x_ >= 1.0 - 1e-9; }

  void reset() { x_ = 0.0; }

  [[nodiscard]] int num_actions() const { return 2; }

  [[nodiscard]] FeatureBounds bounds() const {
    return FeatureBounds{State::Zero(features_), State::Constant(features_, 1.0)};
  }

  [[nodiscard]] RewardRange reward_range() const { return {-1.0, 0.0}; }

  [[nodiscard]] int max_steps() const { return kCap; }

  // One goal transition, as the paper seeds Mountain Car.
  std::vector<Experience> seed_experiences() {
    State before = sensation();
    before[0] = 1.0 - kStep;
    State after = before;
    after[0] = 1.0;
    reset();
    return {Experience{before, 0, 0.0, after, true}};
  }

  // The planning grid: 11 cells along the corridor, one across every distractor.
  [[nodiscard]] StateSpace state_space() const {
    std::vector<Axis> axes(static_cast<std::size_t>(features_), Axis{0.0, 1.0, 1});
    axes[0] = Axis{-0.05, 1.05, 11};
    return StateSpace(std::move(axes));
  }

 private:
  int features_;
  double x_ = 0.0;
};

static_assert(Environment<Corridor>);

double mean_steps(const std::vector<EpisodeRecord>& records, int last) {
  double sum = 0.0;
  for (auto it = records.end() - last; it != records.end(); ++it) {
    sum += it->steps;
  }
  return sum / last;
}

// A runner observer that holds each step until the threaded agent has learned what it was given
// and run `per_step` more plan steps (UCT: rollouts) than at the step before.
template <class A>
struct PlanningFloor {
  A& agent;
  double per_step;
  double target = 0.0;
  int waits_failed = 0;

  void on_step(const StepRecord& /*step*/) {
    target = std::max(target, agent.stats().at("plan_steps")) + per_step;
    const bool learned = agent.wait_learned(rtmba::test::kWait);
    waits_failed += learned && rtmba::test::wait_stat(agent, "plan_steps", target) ? 0 : 1;
  }
};

}  // namespace

TEST_CASE("large states: forest + UCT learns a 20- and a 64-feature corridor in both agents",
          "[threaded][large_state]") {
  for (const int features : {20, 64}) {
    CAPTURE(features);
    Corridor env(features);
    const TaskDescription task = describe_task(env);
    TexploreOptions options;
    options.seed = 3;
    {
      auto agent = make_texplore_sequential(task, options, Budget::iterations_only(100));
      const auto records = run_episodes(env, agent, RunnerConfig{.episodes = 12});
      CHECK(agent.stats().at("experiences_learned") > 0.0);
      CHECK(mean_steps(records, 4) <= 15.0);  // optimal 10; wandering hits the 60-step cap
    }
    {
      auto agent = make_texplore_threaded(task, options);
      // At least the sequential agent's work per step, whatever the machine's load (under a
      // sanitizer on a busy machine the background threads may otherwise get little of the
      // 20-ms period): each step waits for the model to have learned every earlier experience
      // and for 100 more rollouts.
      PlanningFloor floor{agent, 100.0};
      const auto records =
          run_episodes(env, agent, RunnerConfig{.episodes = 12}, floor, FixedRate(50.0));
      agent.stop();
      CHECK(floor.waits_failed == 0);
      CHECK(mean_steps(records, 4) <= 15.0);
    }
  }
}
