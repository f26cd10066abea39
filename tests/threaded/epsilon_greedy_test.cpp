// SPDX-License-Identifier: MIT
// --explore epsilongreedy and greedy: the action after the planner's, in both agents.
#include <array>
#include <cstdint>

#include <catch2/catch.hpp>

#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/agent/threaded_rtmba.hpp>

#include <threaded/fakes.hpp>

namespace {

using rtmba::test::config;
using rtmba::test::FakeModel;
using rtmba::test::SerialPlanner;
using rtmba::test::st;

constexpr int kSteps = 600;

// How often each of the 3 actions is taken at state 0, where the planner's action is 0.
template <class A>
std::array<int, 3> action_counts(A& agent) {
  std::array<int, 3> n{};
  ++n.at(static_cast<std::size_t>(agent.first_action(st(0.0))));
  for (int i = 1; i < kSteps; ++i) {
    ++n.at(static_cast<std::size_t>(agent.next_action(-1.0, st(0.0))));
  }
  agent.last_action(-1.0);
  return n;
}

rtmba::SequentialAgentConfig sequential(double epsilon) {
  rtmba::SequentialAgentConfig c;
  c.num_features = 1;
  c.num_actions = 3;
  c.budget = rtmba::Budget::iterations_only(1);
  c.seed = 11;
  c.epsilon = epsilon;
  return c;
}

rtmba::ThreadedConfig threaded(double epsilon) {
  rtmba::ThreadedConfig c = config();
  c.epsilon = epsilon;
  return c;
}

}  // namespace

TEST_CASE(
    "explore: greedy takes the planner's action, epsilon-greedy a random one with "
    "probability epsilon",
    "[threaded][agent][explore]") {
  SECTION("sequential") {
    rtmba::SequentialAgent<FakeModel, SerialPlanner> greedy(FakeModel{}, SerialPlanner{},
                                                            sequential(0.0));
    CHECK(action_counts(greedy) == std::array<int, 3>{kSteps, 0, 0});
    // epsilon 0.5: a random action half the time, so each other action 1/6 of the steps (100).
    rtmba::SequentialAgent<FakeModel, SerialPlanner> half(FakeModel{}, SerialPlanner{},
                                                          sequential(0.5));
    const auto n = action_counts(half);
    CHECK(n[1] > 60);
    CHECK(n[1] < 140);
    CHECK(n[2] > 60);
    CHECK(n[2] < 140);
    CHECK(n[0] + n[1] + n[2] == kSteps);
  }
  SECTION("threaded") {
    rtmba::ThreadedRTMBA<FakeModel, SerialPlanner> greedy(FakeModel{}, SerialPlanner{},
                                                          threaded(0.0));
    CHECK(action_counts(greedy) == std::array<int, 3>{kSteps, 0, 0});
    // epsilon 1: always uniform, 200 each expected.
    rtmba::ThreadedRTMBA<FakeModel, SerialPlanner> random(FakeModel{}, SerialPlanner{},
                                                          threaded(1.0));
    const auto n = action_counts(random);
    for (const int k : n) {
      CHECK(k > 150);
      CHECK(k < 250);
    }
  }
  SECTION("epsilon outside [0, 1] is refused with the limit") {
    CHECK_THROWS_WITH((rtmba::SequentialAgent<FakeModel, SerialPlanner>(
                          FakeModel{}, SerialPlanner{}, sequential(1.5))),
                      Catch::Contains("epsilon") && Catch::Contains("1.5"));
    CHECK_THROWS_WITH((rtmba::ThreadedRTMBA<FakeModel, SerialPlanner>(FakeModel{}, SerialPlanner{},
                                                                      threaded(-0.1))),
                      Catch::Contains("epsilon") && Catch::Contains("-0.1"));
  }
}
