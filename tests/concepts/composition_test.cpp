// SPDX-License-Identifier: MIT
// The library's own compositions satisfy the concepts (kept here, not in the headers, so that no
// header includes another component only to assert this).
#include <catch2/catch.hpp>

#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/no_model.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/q_learning.hpp>

using namespace rtmba;

TEST_CASE("concepts: the model-free compositions satisfy PlannerFor and Agent", "[concepts]") {
  STATIC_REQUIRE(PlannerFor<QLearning, NoModel>);
  STATIC_REQUIRE(PlannerFor<Dyna, ExperienceMemory>);
  STATIC_REQUIRE(Agent<SequentialAgent<NoModel, QLearning>>);
  STATIC_REQUIRE(Agent<SequentialAgent<ExperienceMemory, Dyna>>);
}
