// SPDX-License-Identifier: MIT
#include <bit>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/planner/policy_iteration.hpp>

#include "planner/test_models.hpp"

using namespace rtmba;
using rtmba::test::ChainModel;
using rtmba::test::ChainValues;
using rtmba::test::st;
using rtmba::test::TwoArmModel;

namespace {

constexpr double kGamma = 0.9;
constexpr double kExact = 1e-3;

PolicyIterationConfig config() {
  PolicyIterationConfig cfg;
  cfg.gamma = kGamma;
  cfg.tolerance = 1e-7;
  cfg.seed = 3;
  return cfg;
}

template <class M>
PolicyIteration<M> planner_for(M model, PolicyIterationConfig cfg = config()) {
  PolicyIteration<M> pi(M::space(), M::kActions, cfg);
  pi.set_model(std::make_shared<const M>(model));
  return pi;
}

std::vector<std::uint64_t> bits(const PolicyIteration<ChainModel>& pi) {
  std::vector<std::uint64_t> out;
  for (int c = 0; c < 3; ++c) {
    for (const double q : pi.values(st(c + 0.5))) {
      out.push_back(std::bit_cast<std::uint64_t>(q));
    }
  }
  return out;
}

}  // namespace

static_assert(PlannerFor<PolicyIteration<ChainModel>, ChainModel>);

TEST_CASE("PolicyIteration: reaches the hand-computed values of the deterministic chain",
          "[planner][pi]") {
  // V* = (0.81, 0.9, 1): "right" pays 1 at the end of the chain, two and one steps from it.
  auto pi = planner_for(ChainModel{});
  Rng rng = make_rng(1);
  const PlanReport r = pi.plan(st(0.5), Budget{}, rng);
  REQUIRE(r.converged);
  const ChainValues want(kGamma, 1.0);
  for (int c = 0; c < 3; ++c) {
    CAPTURE(c);
    CHECK(pi.value(st(c + 0.5), 0) == Approx(want.right(c)).margin(kExact));
    CHECK(pi.value(st(c + 0.5), 1) == Approx(want.stay(kGamma, c)).margin(kExact));
    CHECK(pi.best_action(st(c + 0.5)) == 0);
    CHECK(pi.policy_action(st(c + 0.5)) == 0);
  }
  CHECK(pi.value(st(0.5), 0) == Approx(0.81).margin(kExact));
  CHECK(pi.value(st(1.5), 0) == Approx(0.9).margin(kExact));
  CHECK(pi.stats().at("states") == 3.0);
  CHECK(pi.stats().at("improvement_sweeps") >= 1.0);
  // Converged: planning again on the same model changes nothing.
  const auto before = bits(pi);
  CHECK(pi.plan(st(0.5), Budget{}, rng).converged);
  CHECK(bits(pi) == before);
}

TEST_CASE("PolicyIteration: reaches the hand-computed values of the stochastic chain",
          "[planner][pi]") {
  auto pi = planner_for(ChainModel{0.8, 1.0});
  Rng rng = make_rng(1);
  REQUIRE(pi.plan(st(0.5), Budget{}, rng).converged);
  const ChainValues want(kGamma, 0.8);
  for (int c = 0; c < 3; ++c) {
    CAPTURE(c);
    CHECK(pi.value(st(c + 0.5), 0) == Approx(want.right(c)).margin(kExact));
    CHECK(pi.value(st(c + 0.5), 1) == Approx(want.stay(kGamma, c)).margin(kExact));
    CHECK(pi.policy_action(st(c + 0.5)) == 0);
  }
}

TEST_CASE("PolicyIteration: switches the policy to the better arm", "[planner][pi]") {
  // Both planners start from the same (seeded) policy, so one of them must change its action.
  auto a = planner_for(TwoArmModel{0.6, 0.7});
  auto b = planner_for(TwoArmModel{0.7, 0.6});
  Rng rng = make_rng(1);
  REQUIRE(a.plan(st(0.5), Budget{}, rng).converged);
  REQUIRE(b.plan(st(0.5), Budget{}, rng).converged);
  CHECK(a.value(st(0.5), 0) == Approx(0.6).margin(kExact));
  CHECK(a.value(st(0.5), 1) == Approx(0.7).margin(kExact));
  CHECK(a.policy_action(st(0.5)) == 1);
  CHECK(a.best_action(st(0.5)) == 1);
  CHECK(b.policy_action(st(0.5)) == 0);
  CHECK(b.best_action(st(0.5)) == 0);
  CHECK(a.stats().at("policy_changes") + b.stats().at("policy_changes") == 1.0);
}

TEST_CASE("PolicyIteration: a model change restarts the evaluation", "[planner][pi]") {
  auto pi = planner_for(ChainModel{});
  Rng rng = make_rng(1);
  REQUIRE(pi.plan(st(0.5), Budget{}, rng).converged);
  pi.set_model(std::make_shared<const ChainModel>(ChainModel{1.0, 2.0}));
  REQUIRE(pi.plan(st(0.5), Budget{}, rng).converged);
  CHECK(pi.value(st(0.5), 0) == Approx(1.62).margin(kExact));
}

TEST_CASE("PolicyIteration: the same seed and budget give the same values bit for bit",
          "[planner][pi]") {
  auto a = planner_for(ChainModel{0.8, 1.0});
  auto b = planner_for(ChainModel{0.8, 1.0});
  Rng ra = make_rng(5);
  Rng rb = make_rng(6);  // the planner draws nothing
  a.plan(st(0.5), Budget::iterations_only(7), ra);
  b.plan(st(0.5), Budget::iterations_only(7), rb);
  CHECK(bits(a) == bits(b));
  PolicyIterationConfig other = config();
  other.seed = 4;
  auto c = planner_for(ChainModel{0.8, 1.0}, other);
  c.plan(st(0.5), Budget::iterations_only(1), rb);
  a.plan(st(0.5), Budget::iterations_only(0), ra);
  CHECK(c.value(st(0.5), 1) != a.value(st(0.5), 1));
}

TEST_CASE("PolicyIteration: a checkpoint round trip continues exactly",
          "[planner][pi][checkpoint]") {
  auto pi = planner_for(ChainModel{0.8, 1.0});
  Rng rng = make_rng(1);
  pi.plan(st(0.5), Budget::iterations_only(4), rng);  // mid-evaluation
  pi.observe(Experience{st(1.5), 0, 0.0, st(2.5), false});
  BinaryWriter w;
  pi.save(w);
  const std::vector<std::uint8_t> bytes = w.take();
  PolicyIteration<ChainModel> loaded(ChainModel::space(), ChainModel::kActions, config());
  BinaryReader r(bytes, "test");
  loaded.load(r);
  loaded.adopt_model(pi.model());
  CHECK(bits(loaded) == bits(pi));
  CHECK(loaded.stats() == pi.stats());
  Rng r2 = make_rng(1);
  pi.plan(st(0.5), Budget{}, rng);
  loaded.plan(st(0.5), Budget{}, r2);
  CHECK(bits(loaded) == bits(pi));
  CHECK(loaded.stats() == pi.stats());

  SECTION("other settings are refused and leave the planner unchanged") {
    PolicyIterationConfig other = config();
    other.gamma = 0.5;
    PolicyIteration<ChainModel> mismatch(ChainModel::space(), ChainModel::kActions, other);
    const auto before = bits(mismatch);
    BinaryReader rm(bytes, "test");
    CHECK_THROWS_WITH(mismatch.load(rm), Catch::Contains("gamma"));
    CHECK(bits(mismatch) == before);
  }
  SECTION("a truncated checkpoint is refused") {
    for (const std::size_t cut : {bytes.size() - 1, bytes.size() / 2, std::size_t{3}}) {
      CAPTURE(cut);
      const std::vector<std::uint8_t> part(bytes.begin(),
                                           bytes.begin() + static_cast<std::ptrdiff_t>(cut));
      PolicyIteration<ChainModel> fresh(ChainModel::space(), ChainModel::kActions, config());
      BinaryReader rt(part, "test");
      CHECK_THROWS_AS(fresh.load(rt), CheckpointError);
      CHECK(fresh.stats().at("states") == 0.0);
    }
  }
}

TEST_CASE("PolicyIteration: refuses bad input", "[planner][pi]") {
  auto pi = planner_for(ChainModel{});
  Rng rng = make_rng(1);
  const State two = st(0.5, 0.5);
  CHECK_THROWS_AS(pi.best_action(two), std::invalid_argument);
  CHECK_THROWS_AS(pi.plan_step(two, rng), std::invalid_argument);
  CHECK_THROWS_AS(pi.plan(st(std::numeric_limits<double>::quiet_NaN()), Budget{}, rng),
                  std::invalid_argument);
  CHECK_THROWS_AS(pi.value(st(0.5), 2), std::out_of_range);
  CHECK_THROWS_AS(pi.observe(Experience{st(0.5), 5, 0.0, st(0.5), false}), std::out_of_range);
  CHECK_THROWS_AS(pi.observe(Experience{two, 0, 0.0, two, false}), std::invalid_argument);
  CHECK(pi.stats().at("evaluation_sweeps") == 0.0);
  PolicyIterationConfig bad = config();
  bad.gamma = 1.0;
  CHECK_THROWS_WITH(PolicyIteration<ChainModel>(ChainModel::space(), 2, bad),
                    "PolicyIteration: gamma is 1, expected a value in [0, 1)");
  bad = config();
  bad.max_sweeps = 0;
  CHECK_THROWS_WITH(PolicyIteration<ChainModel>(ChainModel::space(), 2, bad),
                    "PolicyIteration: max_sweeps is 0, expected a value in [1, 1000000000]");
  bad = config();
  bad.tolerance = -1.0;
  CHECK_THROWS_AS(PolicyIteration<ChainModel>(ChainModel::space(), 2, bad), std::invalid_argument);
  CHECK_THROWS_AS(PolicyIteration<ChainModel>(ChainModel::space(), 0, config()),
                  std::invalid_argument);
}
