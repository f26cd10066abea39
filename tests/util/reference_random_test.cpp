// SPDX-License-Identifier: MIT
// The reference's generator, draw for draw. The expected values were printed by the reference
// implementation's own rl_common/Random.h (Random(2) and Random(11), the generators its runner
// builds for --seed 1 and --seed 10) with the same calls in the same order.
#include <array>
#include <cstdint>
#include <stdexcept>

#include <catch2/catch.hpp>

#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/reference_random.hpp>

using namespace rtmba;
using Catch::Matchers::Contains;

namespace {

struct Expected {
  std::int64_t seed;
  std::array<float, 5> uniform;
  std::array<int, 5> discrete;
  std::array<bool, 5> bernoulli;
  float wide;
};

// Printed with %.9g (exact for a float).
constexpr std::array<Expected, 2> kExpected = {{
    {2,
     {0.85889715F, 0.133598208F, 0.00531556504F, 0.697414637F, 0.702817202F},
     {0, 7, 8, 8, 2},
     {true, false, false, true, true},
     1.45932317F},
    {11,
     {0.823376417F, 0.86549449F, 0.734790146F, 0.764987946F, 0.257591307F},
     {3, 3, 0, 4, 9},
     {true, false, false, false, false},
     1.78412247F},
}};

}  // namespace

TEST_CASE("ReferenceRandom reproduces the reference's draws", "[util][random]") {
  for (const Expected& e : kExpected) {
    ReferenceRandom r(e.seed);
    for (const float x : e.uniform) {
      CHECK(r.uniform(0.0F, 1.0F) == x);
    }
    for (const int x : e.discrete) {
      CHECK(r.uniform_discrete(0, 9) == x);
    }
    for (const bool x : e.bernoulli) {
      CHECK(r.bernoulli(0.3F) == x);
    }
    CHECK(r.uniform(-2.4F, 2.4F) == e.wide);
  }
}

TEST_CASE("EnvRandom's reference kind is the reference's generator seeded 1 + seed",
          "[util][random]") {
  EnvRandom env(EnvRng::kReference, 1);
  ReferenceRandom ref(2);
  CHECK(env.kind() == EnvRng::kReference);
  for (int i = 0; i < 100; ++i) {
    CHECK(env.uniform_discrete(0, 3) == ref.uniform_discrete(0, 3));
    CHECK(env.bernoulli(0.2) == ref.bernoulli(0.2F));
    CHECK(env.uniform(-0.05, 0.05) == static_cast<double>(ref.uniform(-0.05F, 0.05F)));
  }
}

TEST_CASE("EnvRandom's rtmba kind follows util/random.hpp", "[util][random]") {
  EnvRandom env(EnvRng::kRtmba, 7);
  Rng rng = make_rng(7);
  for (int i = 0; i < 100; ++i) {
    CHECK(env.uniform_discrete(2, 5) == uniform_int(rng, 2, 5));
    CHECK(env.bernoulli(0.5) == bernoulli(rng, 0.5));
    CHECK(env.uniform(-1.0, 1.0) == uniform(rng, -1.0, 1.0));
  }
}

TEST_CASE("ReferenceRandom refuses seeds it cannot leave", "[util][random]") {
  CHECK_THROWS_WITH(ReferenceRandom(0), Contains("seed is 0") && Contains("1 to 2147483646"));
  CHECK_THROWS_WITH(ReferenceRandom(2147483647), Contains("2147483647"));
  CHECK_THROWS_WITH(EnvRandom(EnvRng::kReference, 2147483646ULL), Contains("2147483646"));
}

TEST_CASE("EnvRandom saves and loads both kinds, and refuses the other kind",
          "[util][random][checkpoint]") {
  for (const EnvRng kind : {EnvRng::kRtmba, EnvRng::kReference}) {
    EnvRandom a(kind, 3);
    static_cast<void>(a.uniform(0.0, 1.0));
    BinaryWriter w;
    a.save(w);
    EnvRandom b(kind, 99);
    BinaryReader r(w.data(), "test");
    b.load(r, "env generator");
    for (int i = 0; i < 50; ++i) {
      CHECK(a.uniform_discrete(0, 1000) == b.uniform_discrete(0, 1000));
    }
    const EnvRng other = kind == EnvRng::kRtmba ? EnvRng::kReference : EnvRng::kRtmba;
    EnvRandom c(other, 3);
    BinaryReader r2(w.data(), "test");
    CHECK_THROWS_AS(c.load(r2, "env generator"), CheckpointError);
  }
}
