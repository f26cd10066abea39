// SPDX-License-Identifier: MIT
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/env/cart_pole.hpp>
#include <rtmba/util/binary_io.hpp>

using namespace rtmba;
using Catch::Matchers::Contains;

namespace {

using Floats = std::array<float, 4>;

State cp_state(const Floats& f) {
  State s(4);
  s << f[0], f[1], f[2], f[3];
  return s;
}

State cp_state(double x, double v, double theta, double omega) {
  State s(4);
  s << x, v, theta, omega;
  return s;
}

// The state holds single-precision values: compare them exactly.
void require_state(const CartPole& env, const Floats& f) {
  const State s = env.sensation();
  REQUIRE(s.size() == 4);
  for (int i = 0; i < 4; ++i) {
    CAPTURE(i);
    CHECK(s[i] == static_cast<double>(f[static_cast<std::size_t>(i)]));
  }
}

std::vector<std::uint8_t> saved(const CartPole& env) {
  BinaryWriter w;
  env.save(w);
  return w.take();
}

void load_all(CartPole& env, const std::vector<std::uint8_t>& bytes) {
  BinaryReader r(bytes, "test");
  env.load(r);
  r.expect_end("environment");
}

}  // namespace

TEST_CASE("CartPole: a push from rest follows the formulas", "[env][cart_pole]") {
  CartPole env;
  require_state(env, {0, 0, 0, 0});
  // By hand, at theta = 0: temp = F / 1.1, theta'' = -temp / (0.5 (4/3 - 0.1 / 1.1)),
  // x'' = temp - 0.05 theta'' / 1.1; the Euler step moves x and theta with the old velocities.
  REQUIRE(env.apply(CartPole::kRight) == 1.0);
  const State s = env.sensation();
  const double temp = 10.0 / 1.1;
  const double theta_acc = -temp / (0.5 * (4.0 / 3.0 - 0.1 / 1.1));
  const double x_acc = temp - 0.05 * theta_acc / 1.1;
  CHECK(s[0] == 0.0);
  CHECK(s[1] == Approx(0.02 * x_acc).epsilon(1e-6));
  CHECK(s[2] == 0.0);
  CHECK(s[3] == Approx(0.02 * theta_acc).epsilon(1e-6));
  // The reference's single-precision values (its CartPole.cc, compiled with g++ 12).
  require_state(env, {0, 0.195121959F, 0, -0.292682916F});
  REQUIRE(env.apply(CartPole::kRight) == 1.0);
  require_state(env, {0.00390243903F, 0.390243918F, -0.00585365808F, -0.585365832F});
  // Pushing left from rest mirrors it.
  CartPole left;
  left.apply(CartPole::kLeft);
  require_state(left, {0, -0.195121959F, 0, 0.292682916F});
}

TEST_CASE("CartPole: the episode ends past 12 degrees or 2.4 m, with reward 0",
          "[env][cart_pole]") {
  CartPole env;
  env.set_state(cp_state({0, 0, 0.2F, 0.5F}));  // 0.2 + 0.02 * 0.5 = 0.21 > 12 degrees
  CHECK_FALSE(env.terminal());
  CHECK(env.apply(CartPole::kLeft) == 0.0);
  CHECK(env.terminal());
  env.set_state(cp_state({2.39F, 1.0F, 0, 0}));  // 2.39 + 0.02 = 2.41 > 2.4
  CHECK(env.apply(CartPole::kRight) == 0.0);
  CHECK(env.terminal());
  env.set_state(cp_state({-2.39F, -1.0F, 0, 0}));
  CHECK(env.apply(CartPole::kLeft) == 0.0);
  CHECK(env.terminal());
  env.set_state(cp_state({2.3F, 1.0F, 0, 0}));
  CHECK(env.apply(CartPole::kRight) == 1.0);
  CHECK_FALSE(env.terminal());
}

TEST_CASE("CartPole: the velocities are clipped", "[env][cart_pole]") {
  CartPole env;
  env.set_state(cp_state({0, 3.0F, 0, 0}));
  env.apply(CartPole::kRight);
  CHECK(env.sensation()[1] == 3.0);
  env.set_state(cp_state({0, -3.0F, 0, 0}));
  env.apply(CartPole::kLeft);
  CHECK(env.sensation()[1] == -3.0);
  // Falling right at full angular speed: clipped to the float nearest pi.
  env.set_state(cp_state({0, 0, 0.1F, 3.14F}));
  env.apply(CartPole::kLeft);
  CHECK(env.sensation()[3] == static_cast<double>(CartPole::kMaxAngularVelocity));
  CHECK(env.sensation()[3] > std::acos(-1.0));
}

TEST_CASE("CartPole: the stochastic variant's starts and force noise", "[env][cart_pole]") {
  CartPole env({.stochastic = true, .seed = 3});
  double max_x = 0;
  double max_theta = 0;
  for (int i = 0; i < 5000; ++i) {
    env.reset();
    const State s = env.sensation();
    REQUIRE(std::abs(s[0]) <= 0.5);
    REQUIRE(std::abs(s[1]) <= 0.5);
    REQUIRE(std::abs(s[2]) <= 0.0625);
    REQUIRE(std::abs(s[3]) <= 0.0625);
    max_x = std::max(max_x, std::abs(s[0]));
    max_theta = std::max(max_theta, std::abs(s[2]));
  }
  CHECK(max_x > 0.49);
  CHECK(max_theta > 0.06);
  // From rest, the first velocity is tau x'' with x'' linear in the force F = 10 + 10 U(-0.5,
  // 0.5): v' = 0.0195122 F spreads uniformly over [0.0975610, 0.292683], mean 0.195122.
  double sum = 0;
  double lo = 1;
  double hi = 0;
  int below_mean = 0;
  constexpr int kDraws = 10000;
  for (int i = 0; i < kDraws; ++i) {
    env.set_state(cp_state({0, 0, 0, 0}));
    env.apply(CartPole::kRight);
    const double v = env.sensation()[1];
    sum += v;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    below_mean += v < 0.195122 ? 1 : 0;
  }
  CHECK(sum / kDraws == Approx(0.195122).margin(0.002));
  CHECK(lo == Approx(0.0975610).margin(0.001));
  CHECK(hi == Approx(0.292683).margin(0.001));
  CHECK(lo >= 0.0975610 - 1e-6);
  CHECK(hi <= 0.292683 + 1e-6);
  CHECK(below_mean == Approx(kDraws / 2).margin(200));
}

// The expected values were produced by compiling the reference's CartPole.cc with its Random.h
// (g++ 12) and running CartPole(Random(1 + 1), true), getSeedings(), then these actions.
TEST_CASE("CartPole: with the reference's generator an episode is the reference's",
          "[env][cart_pole]") {
  CartPole env({.stochastic = true, .rng = EnvRng::kReference, .seed = 1});
  require_state(env, {0.35889715F, -0.366401792F, -0.0618355535F, 0.0246768296F});
  const std::vector<Experience> seeds = env.seed_experiences();
  REQUIRE(seeds.size() == 4);
  const std::array<Floats, 4> from{{{-2.4F, -0.1F, 0, 0},
                                    {2.4F, 0.2F, 0.1F, 0.2F},
                                    {0.4F, 0.3F, 0.2F, 0.3F},
                                    {-0.3F, 0.05F, -0.2F, -0.4F}}};
  const std::array<Floats, 4> to{{{-2.40200019F, -0.255547851F, 0, 0.233321771F},
                                  {2.40400004F, 0.305978239F, 0.104000002F, 0.0711778551F},
                                  {0.406000018F, 0.155446008F, 0.206F, 0.570917606F},
                                  {-0.299000025F, 0.318331152F, -0.208000004F, -0.852882385F}}};
  for (std::size_t i = 0; i < 4; ++i) {
    CAPTURE(i);
    CHECK(seeds[i].state == cp_state(from[i]));
    CHECK(seeds[i].action == static_cast<Action>(i % 2));
    CHECK(seeds[i].next == cp_state(to[i]));
    CHECK(seeds[i].terminal == (i < 2));
    CHECK(seeds[i].reward == (i < 2 ? 0.0 : 1.0));
  }
  require_state(env, {0.334860206F, -0.259386122F, -0.0534295663F, -0.018418882F});

  struct Step {
    Action a;
    double reward;
    bool terminal;
    Floats next;
  };

  const std::vector<Step> steps{
      {1, 1, false, {0.329672486F, -0.0872929692F, -0.0537979454F, -0.291891068F}},
      {1, 1, false, {0.327926636F, 0.0596656501F, -0.0596357659F, -0.527819037F}},
      {0, 1, false, {0.329119951F, -0.205690145F, -0.0701921433F, -0.148015469F}},
      {0, 1, false, {0.325006157F, -0.340439677F, -0.0731524527F, 0.0329915285F}},
      {1, 1, false, {0.31819737F, -0.0896872878F, -0.0724926218F, -0.363618761F}},
      {0, 1, false, {0.316403627F, -0.255627543F, -0.0797649994F, -0.136656269F}},
      {0, 1, false, {0.311291069F, -0.441560149F, -0.0824981257F, 0.117929801F}},
      {0, 1, false, {0.302459866F, -0.604854643F, -0.0801395327F, 0.3378115F}},
      {0, 1, false, {0.290362775F, -0.841593385F, -0.0733833015F, 0.668244123F}},
      {0, 1, false, {0.2735309F, -0.998038173F, -0.0600184202F, 0.88072443F}},
      {0, 1, false, {0.253570139F, -1.12642956F, -0.0424039327F, 1.05532992F}},
      {0, 1, false, {0.231041551F, -1.41169441F, -0.0212973356F, 1.47037959F}},
      {0, 1, false, {0.202807665F, -1.65864825F, 0.008110255F, 1.83446538F}},
      {0, 1, false, {0.1696347F, -1.91257882F, 0.0447995625F, 2.21773314F}},
      {0, 1, false, {0.131383121F, -2.02213573F, 0.0891542286F, 2.39507031F}},
      {0, 1, false, {0.0909404084F, -2.21634269F, 0.137055635F, 2.71140027F}},
      {0, 1, false, {0.0466135554F, -2.31661105F, 0.191283643F, 2.90056086F}},
      {0, 0, true, {0.000281333923F, -2.49617529F, 0.249294862F, 3.14159274F}},
  };
  for (std::size_t t = 0; t < steps.size(); ++t) {
    CAPTURE(t);
    CHECK(env.apply(steps[t].a) == steps[t].reward);
    require_state(env, steps[t].next);
    CHECK(env.terminal() == steps[t].terminal);
  }
}

TEST_CASE("CartPole: set_state refuses what is not a state", "[env][cart_pole]") {
  CartPole env;
  CHECK_THROWS_WITH(env.set_state(State(3)), Contains("state has 3 features, expected 4"));
  CHECK_THROWS_WITH(env.set_state(cp_state(2.6, 0, 0, 0)),
                    Contains("CartPole::set_state: position is 2.6"));
  CHECK_THROWS_WITH(env.set_state(cp_state(0, 3.5, 0, 0)), Contains("velocity is 3.5"));
  CHECK_THROWS_WITH(env.set_state(cp_state(0, 0, 0.3, 0)), Contains("angle is 0.3"));
  State nan = cp_state({0, 0, 0, 0});
  nan[3] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(env.set_state(nan), std::invalid_argument);
  require_state(env, {0, 0, 0, 0});
  CHECK_THROWS_AS(env.apply(2), std::out_of_range);
  CHECK_THROWS_WITH(CartPole({.max_steps = 0}), Contains("max_steps is 0"));
  CHECK(env.state_space().size() == 10000);
  CHECK(env.state_space(3).size() == 81);
}

TEST_CASE("CartPole: a loaded copy goes on exactly; another configuration is refused",
          "[env][cart_pole]") {
  for (const EnvRng kind : {EnvRng::kRtmba, EnvRng::kReference}) {
    const CartPoleConfig cfg{.stochastic = true, .rng = kind, .seed = 4};
    CartPole env(cfg);
    static_cast<void>(env.seed_experiences());
    for (int t = 0; t < 5; ++t) {
      env.apply(t % 2);
    }
    const std::vector<std::uint8_t> bytes = saved(env);
    CartPole copy(cfg);
    load_all(copy, bytes);
    CHECK(saved(copy) == bytes);
    for (int t = 0; t < 500; ++t) {
      if (env.terminal()) {
        env.reset();
        copy.reset();
      }
      const Action a = (t / 3) % 2;
      REQUIRE(env.apply(a) == copy.apply(a));
      REQUIRE(env.sensation() == copy.sensation());
    }
  }
  CartPole env({.stochastic = true, .seed = 3});
  const std::vector<std::uint8_t> bytes = saved(env);
  CartPole other({.stochastic = true, .seed = 4});
  const std::vector<std::uint8_t> before = saved(other);
  CHECK_THROWS_WITH(load_all(other, bytes),
                    Contains("CartPole seed is 3 in the checkpoint but 4 in the environment"));
  CHECK(saved(other) == before);
  CartPole deterministic({.stochastic = false, .seed = 3});
  CHECK_THROWS_WITH(load_all(deterministic, bytes), Contains("CartPole stochastic is 1"));
  // An angular velocity of 4 (the last field) is refused and changes nothing.
  std::vector<std::uint8_t> bad = bytes;
  const double omega = 4.0;
  std::memcpy(bad.data() + bad.size() - sizeof omega, &omega, sizeof omega);
  CartPole same({.stochastic = true, .seed = 3});
  same.apply(0);
  const std::vector<std::uint8_t> kept = saved(same);
  CHECK_THROWS_WITH(load_all(same, bad), Contains("CartPole angular velocity is 4"));
  CHECK(saved(same) == kept);
}
