// SPDX-License-Identifier: MIT
// RandomForestConfig::relative = false: the feature forests learn the absolute next value of each
// feature instead of its change (TEXPLORE's default, relative = true).

#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/model/random_forest.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>

#include "support/support.hpp"

using rtmba::test::st;

namespace {

using rtmba::Action;
using rtmba::Experience;
using rtmba::Prediction;
using rtmba::RandomForest;
using rtmba::RandomForestConfig;
using rtmba::State;

// A two-feature task on [0, 1]^2 with two actions, deterministic: action 0 puts feature 0 at 0.2,
// action 1 puts it at 0.8; feature 1 always goes to 0.5. The reward is -1 for action 0 and 0 for
// action 1; nothing terminates. The next state does not depend on the current one, so an
// absolute model is exact everywhere, while a relative model (which learns next - current, a
// function of the current state) is exact only at the states it was trained on.
double next_f0(Action a) {
  return a == 0 ? 0.2 : 0.8;
}

constexpr double kNextF1 = 0.5;

double reward_of(Action a) {
  return a == 0 ? -1.0 : 0.0;
}

Experience teleport(double x, double y, Action a) {
  return Experience{st(x, y), a, reward_of(a), st(next_f0(a), kNextF1), false};
}

RandomForest teleport_forest(bool relative) {
  RandomForestConfig cfg;
  cfg.relative = relative;
  cfg.seed = 7;
  return RandomForest(2, 2, rtmba::FeatureBounds{st(0.0, 0.0), st(1.0, 1.0)},
                      rtmba::RewardRange{-1.0, 0.0}, cfg);
}

// Every experience of the task on a 5 x 5 grid of start states, both actions.
std::vector<Experience> teleport_grid() {
  std::vector<Experience> out;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      for (Action a = 0; a < 2; ++a) {
        out.push_back(teleport(0.1 + 0.2 * i, 0.1 + 0.2 * j, a));
      }
    }
  }
  return out;
}

// The expected next state of a prediction (its outcomes weighted by probability).
State expected_next(const Prediction& p) {
  State m = st(0.0, 0.0);
  for (const auto& o : p.outcomes) {
    m += o.probability * o.next;
  }
  return m;
}

}  // namespace

TEST_CASE("RandomForest absolute: one experience predicts its next state, not s + change",
          "[model][forest]") {
  // One experience: from (0.6, 0.9) action 0 goes to (0.2, 0.5), a change of (-0.4, -0.4). The
  // trees that hold it have it in a single leaf, so the prediction anywhere is that leaf's value:
  //   absolute: next = (0.2, 0.5) from every state;
  //   relative: next = s + (-0.4, -0.4), e.g. from (0.9, 0.4): (0.5, 0.0).
  const std::vector<Experience> one{teleport(0.6, 0.9, 0)};
  RandomForest absolute = teleport_forest(false);
  RandomForest relative = teleport_forest(true);
  REQUIRE(absolute.update(one));
  REQUIRE(relative.update(one));

  for (const State& s : {st(0.6, 0.9), st(0.9, 0.4), st(0.0, 1.0)}) {
    CAPTURE(s);
    const Prediction pa = absolute.predict(s, 0);
    REQUIRE(pa.outcomes.size() == 1);
    CHECK(pa.outcomes[0].probability == Approx(1.0));
    CHECK(pa.outcomes[0].next[0] == Approx(0.2));
    CHECK(pa.outcomes[0].next[1] == Approx(0.5));

    const Prediction pr = relative.predict(s, 0);
    REQUIRE(pr.outcomes.size() == 1);
    CHECK(pr.outcomes[0].next[0] == Approx(s[0] - 0.4));
    CHECK(pr.outcomes[0].next[1] == Approx(s[1] - 0.4));

    // The reward and termination forests do not depend on the flag.
    CHECK(pa.reward == Approx(-1.0));
    CHECK(pr.reward == Approx(-1.0));
    CHECK(pa.termination == 0.0);
    CHECK(pr.termination == 0.0);
  }
  // The two modes agree only at the training state itself.
  const Prediction at_train = relative.predict(st(0.6, 0.9), 0);
  CHECK(at_train.outcomes[0].next[0] == Approx(0.2));
  CHECK(at_train.outcomes[0].next[1] == Approx(0.5));
}

TEST_CASE("RandomForest absolute: exact predictions and samples of a deterministic task",
          "[model][forest]") {
  RandomForest model = teleport_forest(false);
  REQUIRE(model.update(teleport_grid()));
  rtmba::Rng rng = rtmba::make_rng(3);
  // On and off the training grid, inside the bounds and at their corners.
  for (const State& s :
       {st(0.1, 0.1), st(0.5, 0.7), st(0.0, 0.0), st(1.0, 1.0), st(0.42, 0.05), st(0.95, 0.61)}) {
    for (Action a = 0; a < 2; ++a) {
      CAPTURE(s, a);
      const Prediction p = model.predict(s, a);
      CHECK(p.known);
      REQUIRE(p.outcomes.size() == 1);
      CHECK(p.outcomes[0].probability == Approx(1.0));
      CHECK(p.outcomes[0].next[0] == Approx(next_f0(a)));
      CHECK(p.outcomes[0].next[1] == Approx(kNextF1));
      CHECK(p.reward == Approx(reward_of(a)));
      CHECK(p.termination == 0.0);
      for (int k = 0; k < 5; ++k) {
        const rtmba::Outcome o = model.sample(s, a, rng);
        CHECK(o.next[0] == Approx(next_f0(a)));
        CHECK(o.next[1] == Approx(kNextF1));
        CHECK_FALSE(o.terminal);
      }
    }
  }
}

TEST_CASE("RandomForest relative: the same task is missed at the edges of the state space",
          "[model][forest]") {
  // The relative model learns the change next - s, which varies with s, from start states in
  // [0.1, 0.9]; it predicts s + (a mean of learned changes), whatever its trees' splits.
  //   feature 1: the changes are 0.5 - y, y in [0.1, 0.9], so in [-0.4, 0.4]: from y = 0 it
  //     predicts at most 0.4, from y = 1 at least 0.6;
  //   feature 0: the changes (either action) are 0.2 - x or 0.8 - x, so in [-0.7, 0.7]: from
  //     x = 0 with action 1 it predicts at most 0.7 (not 0.8), from x = 1 with action 0 at
  //     least 0.3 (not 0.2).
  // Each misses the task's next state by at least 0.1, where the absolute model above is exact.
  RandomForest model = teleport_forest(true);
  REQUIRE(model.update(teleport_grid()));
  for (Action a = 0; a < 2; ++a) {
    CAPTURE(a);
    CHECK(expected_next(model.predict(st(0.5, 0.0), a))[1] <= kNextF1 - 0.1 + 1e-9);
    CHECK(expected_next(model.predict(st(0.5, 1.0), a))[1] >= kNextF1 + 0.1 - 1e-9);
  }
  CHECK(expected_next(model.predict(st(0.0, 0.5), 1))[0] <= next_f0(1) - 0.1 + 1e-9);
  CHECK(expected_next(model.predict(st(1.0, 0.5), 0))[0] >= next_f0(0) + 0.1 - 1e-9);
  // The absolute model at the same inputs.
  RandomForest absolute = teleport_forest(false);
  REQUIRE(absolute.update(teleport_grid()));
  CHECK(expected_next(absolute.predict(st(0.0, 0.5), 1))[0] == Approx(next_f0(1)));
  CHECK(expected_next(absolute.predict(st(1.0, 0.5), 0))[0] == Approx(next_f0(0)));
}
