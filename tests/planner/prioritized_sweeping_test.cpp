// SPDX-License-Identifier: MIT
#include <bit>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/planner/prioritized_sweeping.hpp>

#include "planner/test_models.hpp"

using namespace rtmba;
using rtmba::test::ChainModel;
using rtmba::test::ChainValues;
using rtmba::test::st;
using rtmba::test::TwoArmModel;

namespace {

constexpr double kGamma = 0.9;
constexpr double kExact = 1e-3;

// A tiny threshold and no initial noise, so the queue runs the values to the fixed point.
PrioritizedSweepingConfig config() {
  PrioritizedSweepingConfig cfg;
  cfg.gamma = kGamma;
  cfg.threshold = 1e-9;
  cfg.q_init_lo = 0.0;
  cfg.q_init_hi = 0.0;
  cfg.seed = 3;
  return cfg;
}

template <class M>
PrioritizedSweeping<M> planner_for(M model, PrioritizedSweepingConfig cfg = config()) {
  PrioritizedSweeping<M> ps(M::space(), M::kActions, cfg);
  ps.set_model(std::make_shared<const M>(model));
  return ps;
}

std::vector<std::uint64_t> bits(const PrioritizedSweeping<ChainModel>& ps) {
  std::vector<std::uint64_t> out;
  for (int c = 0; c < 3; ++c) {
    for (const double q : ps.values(st(c + 0.5))) {
      out.push_back(std::bit_cast<std::uint64_t>(q));
    }
  }
  return out;
}

}  // namespace

static_assert(PlannerFor<PrioritizedSweeping<ChainModel>, ChainModel>);

TEST_CASE("PrioritizedSweeping: reaches the hand-computed values of the deterministic chain",
          "[planner][sweeping]") {
  auto ps = planner_for(ChainModel{});
  Rng rng = make_rng(1);
  const PlanReport r = ps.plan(st(0.5), Budget{}, rng);
  REQUIRE(r.converged);
  const ChainValues want(kGamma, 1.0);
  for (int c = 0; c < 3; ++c) {
    CAPTURE(c);
    CHECK(ps.value(st(c + 0.5), 0) == Approx(want.right(c)).margin(kExact));
    CHECK(ps.value(st(c + 0.5), 1) == Approx(want.stay(kGamma, c)).margin(kExact));
    CHECK(ps.best_action(st(c + 0.5)) == 0);
  }
  CHECK(ps.value(st(0.5), 0) == Approx(0.81).margin(kExact));
  CHECK(ps.stats().at("states") == 3.0);
  CHECK(ps.stats().at("queued") == 0.0);
  CHECK(ps.stats().at("pops") >= 1.0);
}

TEST_CASE("PrioritizedSweeping: reaches the hand-computed values of the stochastic chain",
          "[planner][sweeping]") {
  auto ps = planner_for(ChainModel{0.8, 1.0});
  Rng rng = make_rng(1);
  REQUIRE(ps.plan(st(0.5), Budget{}, rng).converged);
  const ChainValues want(kGamma, 0.8);
  for (int c = 0; c < 3; ++c) {
    CAPTURE(c);
    CHECK(ps.value(st(c + 0.5), 0) == Approx(want.right(c)).margin(kExact));
    CHECK(ps.value(st(c + 0.5), 1) == Approx(want.stay(kGamma, c)).margin(kExact));
  }
}

TEST_CASE("PrioritizedSweeping: the threshold stops small changes from propagating",
          "[planner][sweeping]") {
  // With the reference's 0.01, a change of V(2) by 0.001 is not propagated back along the chain.
  PrioritizedSweepingConfig cfg = config();
  cfg.threshold = 0.01;
  auto ps = planner_for(ChainModel{}, cfg);
  Rng rng = make_rng(1);
  REQUIRE(ps.plan(st(0.5), Budget{}, rng).converged);
  const double before = ps.value(st(0.5), 0);
  ps.set_model(std::make_shared<const ChainModel>(ChainModel{1.0, 1.001}));
  REQUIRE(ps.plan(st(0.5), Budget{}, rng).converged);
  // Every re-queried state-action is backed up once, in cell order, so cell 1 still sees the
  // old V(2); the 0.001 change of V(2) is below the threshold and is not queued.
  CHECK(ps.value(st(2.5), 0) == Approx(1.001).margin(1e-12));
  CHECK(ps.value(st(2.5), 1) == Approx(0.9009).margin(1e-12));
  CHECK(ps.value(st(1.5), 0) == Approx(0.9).margin(1e-12));
  CHECK(ps.value(st(0.5), 0) == Approx(0.81).margin(1e-12));
  CHECK(before == Approx(0.81).margin(1e-12));
  // A large change is propagated to every state.
  ps.set_model(std::make_shared<const ChainModel>(ChainModel{1.0, 2.0}));
  REQUIRE(ps.plan(st(0.5), Budget{}, rng).converged);
  CHECK(ps.value(st(0.5), 0) == Approx(1.62).margin(1e-3));
}

TEST_CASE("PrioritizedSweeping: an observed state-action is backed up and its predecessors too",
          "[planner][sweeping]") {
  auto ps = planner_for(TwoArmModel{0.6, 0.5});
  Rng rng = make_rng(1);
  ps.observe(Experience{st(0.5), 1, 0.5, st(0.5), true});
  REQUIRE(ps.plan(st(0.5), Budget{}, rng).converged);
  CHECK(ps.value(st(0.5), 0) == Approx(0.6).margin(kExact));
  CHECK(ps.value(st(0.5), 1) == Approx(0.5).margin(kExact));
  CHECK(ps.best_action(st(0.5)) == 0);
  CHECK(ps.stats().at("pops") >= 1.0);
}

TEST_CASE("PrioritizedSweeping: the same seed and budget give the same values bit for bit",
          "[planner][sweeping]") {
  PrioritizedSweepingConfig cfg = config();
  cfg.q_init_hi = 0.01;  // the reference's noise
  auto a = planner_for(ChainModel{0.8, 1.0}, cfg);
  auto b = planner_for(ChainModel{0.8, 1.0}, cfg);
  Rng ra = make_rng(5);
  Rng rb = make_rng(6);  // the planner draws nothing
  a.plan(st(0.5), Budget::iterations_only(5), ra);
  b.plan(st(0.5), Budget::iterations_only(5), rb);
  CHECK(bits(a) == bits(b));
  cfg.seed = 4;
  auto c = planner_for(ChainModel{0.8, 1.0}, cfg);
  c.plan(st(0.5), Budget::iterations_only(5), rb);
  CHECK(bits(c) != bits(a));
}

TEST_CASE("PrioritizedSweeping: a checkpoint round trip continues exactly",
          "[planner][sweeping][checkpoint]") {
  PrioritizedSweepingConfig cfg = config();
  cfg.q_init_hi = 0.01;
  auto ps = planner_for(ChainModel{0.8, 1.0}, cfg);
  Rng rng = make_rng(1);
  ps.plan(st(0.5), Budget::iterations_only(2), rng);  // the queue is not empty yet
  REQUIRE(ps.stats().at("queued") > 0.0);
  ps.observe(Experience{st(1.5), 0, 0.0, st(2.5), false});
  BinaryWriter w;
  ps.save(w);
  const std::vector<std::uint8_t> bytes = w.take();
  PrioritizedSweeping<ChainModel> loaded(ChainModel::space(), ChainModel::kActions, cfg);
  BinaryReader r(bytes, "test");
  loaded.load(r);
  loaded.adopt_model(ps.model());
  CHECK(bits(loaded) == bits(ps));
  CHECK(loaded.stats() == ps.stats());
  Rng r2 = make_rng(1);
  ps.plan(st(0.5), Budget{}, rng);
  loaded.plan(st(0.5), Budget{}, r2);
  CHECK(bits(loaded) == bits(ps));
  CHECK(loaded.stats() == ps.stats());

  SECTION("other settings are refused and leave the planner unchanged") {
    PrioritizedSweepingConfig other = cfg;
    other.threshold = 0.5;
    PrioritizedSweeping<ChainModel> mismatch(ChainModel::space(), ChainModel::kActions, other);
    BinaryReader rm(bytes, "test");
    CHECK_THROWS_WITH(mismatch.load(rm), Catch::Contains("threshold"));
    CHECK(mismatch.stats().at("states") == 0.0);
  }
  SECTION("a truncated checkpoint is refused") {
    for (const std::size_t cut : {bytes.size() - 1, bytes.size() / 2, std::size_t{3}}) {
      CAPTURE(cut);
      const std::vector<std::uint8_t> part(bytes.begin(),
                                           bytes.begin() + static_cast<std::ptrdiff_t>(cut));
      PrioritizedSweeping<ChainModel> fresh(ChainModel::space(), ChainModel::kActions, cfg);
      BinaryReader rt(part, "test");
      CHECK_THROWS_AS(fresh.load(rt), CheckpointError);
      CHECK(fresh.stats().at("states") == 0.0);
    }
  }
}

TEST_CASE("PrioritizedSweeping: refuses bad input", "[planner][sweeping]") {
  auto ps = planner_for(ChainModel{});
  Rng rng = make_rng(1);
  const State two = st(0.5, 0.5);
  CHECK_THROWS_AS(ps.best_action(two), std::invalid_argument);
  CHECK_THROWS_AS(ps.plan_step(two, rng), std::invalid_argument);
  CHECK_THROWS_AS(ps.value(st(0.5), 2), std::out_of_range);
  CHECK_THROWS_AS(ps.observe(Experience{st(0.5), 5, 0.0, st(0.5), false}), std::out_of_range);
  CHECK_THROWS_AS(ps.observe(Experience{two, 0, 0.0, two, false}), std::invalid_argument);
  CHECK(ps.stats().at("backups") == 0.0);
  PrioritizedSweepingConfig bad = config();
  bad.gamma = 1.0;
  CHECK_THROWS_WITH(PrioritizedSweeping<ChainModel>(ChainModel::space(), 2, bad),
                    "PrioritizedSweeping: gamma is 1, expected a value in [0, 1)");
  bad = config();
  bad.threshold = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(PrioritizedSweeping<ChainModel>(ChainModel::space(), 2, bad),
                  std::invalid_argument);
  bad = config();
  bad.max_updates = 0;
  CHECK_THROWS_WITH(PrioritizedSweeping<ChainModel>(ChainModel::space(), 2, bad),
                    "PrioritizedSweeping: max_updates is 0, expected a value in [1, 1000000000]");
}
