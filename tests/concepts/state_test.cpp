// SPDX-License-Identifier: MIT
// State: sizes 1 to kMaxFeatures, inline storage up to kInlineFeatures, refused sizes, copies and
// moves, the comma initializer and the arithmetic the planners use.
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/types.hpp>

#include "support/support.hpp"

using namespace rtmba;
using rtmba::test::st;

namespace {

// true if the features live inside the object itself (no heap block).
bool is_inline(const State& s) {
  const auto* lo = reinterpret_cast<const unsigned char*>(&s);
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  return p >= lo && p < lo + sizeof(State);
}

// A state of n features 1, 2, ..., n.
State counting(State::Index n) {
  State s(n);
  for (State::Index i = 0; i < n; ++i) {
    s[i] = static_cast<double>(i + 1);
  }
  return s;
}

void check_counting(const State& s, State::Index n) {
  REQUIRE(s.size() == n);
  for (State::Index i = 0; i < n; ++i) {
    REQUIRE(s[i] == static_cast<double>(i + 1));
  }
}

}  // namespace

TEST_CASE("State: limits and layout", "[concepts][state]") {
  STATIC_REQUIRE(kMaxFeatures >= 64);
  STATIC_REQUIRE(kInlineFeatures >= 14);  // a 7-joint arm: angles and velocities
  STATIC_REQUIRE(sizeof(State) == 128);
  STATIC_REQUIRE(std::is_nothrow_move_constructible_v<State>);
  STATIC_REQUIRE(std::is_nothrow_move_assignable_v<State>);
  STATIC_REQUIRE(std::is_nothrow_default_constructible_v<State>);
  STATIC_REQUIRE(std::is_nothrow_swappable_v<State>);
}

TEST_CASE("State: every size from 0 to kMaxFeatures is zero-filled and holds its values",
          "[concepts][state]") {
  const State empty;
  CHECK(empty.size() == 0);
  CHECK(empty.empty());
  CHECK(empty.begin() == empty.end());
  for (const State::Index n : {State::Index{1}, State::Index{2}, State::Index{kInlineFeatures},
                               State::Index{kInlineFeatures + 1}, State::Index{20},
                               State::Index{64}, State::Index{kMaxFeatures}}) {
    CAPTURE(n);
    const State z(n);
    REQUIRE(z.size() == n);
    REQUIRE(z.end() - z.begin() == n);
    for (const double x : z) {
      REQUIRE(x == 0.0);
    }
    CHECK(is_inline(z) == (n <= kInlineFeatures));
    check_counting(counting(n), n);
    const State c = State::Constant(n, -2.5);
    REQUIRE(c.size() == n);
    CHECK(c[n - 1] == -2.5);
    CHECK(c(0) == -2.5);
    CHECK(State::Zero(n) == z);
  }
}

TEST_CASE("State: an oversized or negative size is refused with the size and the limit",
          "[concepts][state]") {
  CHECK_THROWS_TYPE_WITH(State(kMaxFeatures + 1), std::length_error,
                         "State: size 1025 exceeds the limit of 1024 features (kMaxFeatures)");
  CHECK_THROWS_TYPE_WITH(State(-1), std::invalid_argument,
                         "State: size -1 is negative, expected 0 to 1024");
  CHECK_THROWS_AS(State(std::numeric_limits<State::Index>::max()), std::length_error);
  CHECK_THROWS_AS(State(std::numeric_limits<State::Index>::min()), std::invalid_argument);
  CHECK_THROWS_AS(State::Zero(kMaxFeatures + 1), std::length_error);
  CHECK_THROWS_AS(State::Constant(-3, 1.0), std::invalid_argument);
  // A refused resize leaves the state as it was.
  State s = counting(3);
  CHECK_THROWS_AS(s.resize(kMaxFeatures + 1), std::length_error);
  CHECK_THROWS_AS(s.resize(-1), std::invalid_argument);
  check_counting(s, 3);
}

TEST_CASE("State: at() checks the index", "[concepts][state]") {
  State s = counting(3);
  CHECK(s.at(2) == 3.0);
  s.at(0) = 7.0;
  CHECK(s[0] == 7.0);
  CHECK_THROWS_TYPE_WITH(s.at(3), std::out_of_range, "State: index 3 is outside [0, 3)");
  CHECK_THROWS_AS(std::as_const(s).at(-1), std::out_of_range);
}

TEST_CASE("State: copies and moves, inline and on the heap", "[concepts][state]") {
  for (const State::Index n :
       {State::Index{1}, State::Index{kInlineFeatures}, State::Index{kInlineFeatures + 1},
        State::Index{64}, State::Index{kMaxFeatures}}) {
    CAPTURE(n);
    const State a = counting(n);
    State copy = a;  // NOLINT(performance-unnecessary-copy-initialization)
    check_counting(copy, n);
    copy[0] = 100.0;
    CHECK(a[0] == 1.0);  // deep copy
    CHECK(copy.data() != a.data());

    State src = counting(n);
    const double* block = src.data();
    State moved = std::move(src);
    check_counting(moved, n);
    CHECK(src.size() == 0);  // NOLINT(bugprone-use-after-move): a moved-from state is empty
    if (n > kInlineFeatures) {
      CHECK(moved.data() == block);  // the heap block was taken, not copied
    }

    // Assignments between every pair of storage kinds (inline/heap, same/other size).
    for (const State::Index m : {State::Index{2}, n, State::Index{40}}) {
      CAPTURE(m);
      State dst = counting(m);
      dst = a;
      check_counting(dst, n);
      State dst2 = counting(m);
      State tmp = a;
      dst2 = std::move(tmp);
      check_counting(dst2, n);
      State back = counting(m);
      back = State();  // to empty
      CHECK(back.size() == 0);
    }
    State self = counting(n);
    self = *&self;  // self-assignment
    check_counting(self, n);

    State x = counting(n);
    State y = State::Constant(3, 9.0);
    swap(x, y);
    check_counting(y, n);
    CHECK(x == State::Constant(3, 9.0));
  }
}

TEST_CASE("State: resize keeps the leading features and zero-fills new ones", "[concepts][state]") {
  State s = counting(4);
  s.resize(6);
  CHECK(s == st(1, 2, 3, 4, 0, 0));
  s.resize(2);
  CHECK(s == st(1, 2));
  s.resize(40);  // onto the heap
  REQUIRE(s.size() == 40);
  CHECK(s[1] == 2.0);
  CHECK(s[39] == 0.0);
  CHECK_FALSE(is_inline(s));
  s.resize(3);  // back inside
  CHECK(s == st(1, 2, 0));
  CHECK(is_inline(s));
  s.resize(0);
  CHECK(s.empty());
}

TEST_CASE("State: the comma initializer fills exactly size() values", "[concepts][state]") {
  State s(3);
  s << 1, 2, 3;
  CHECK(s == st(1, 2, 3));
  State one(1);
  one << 0.5;
  CHECK(one[0] == 0.5);
  State big(64);
  auto init = (big << 0.0);
  for (int i = 1; i < 64; ++i) {
    init, static_cast<double>(i);
  }
  CHECK(big[63] == 63.0);

  SECTION("too many values throw at the first extra one; the state holds the first size()") {
    State t(2);
    CHECK_THROWS_TYPE_WITH((t << 1, 2, 3), std::length_error,
                           "State: comma initializer given more than 2 values for a state of "
                           "size 2");
    CHECK(t == st(1, 2));
  }
  SECTION("too few values throw when the statement ends") {
    State t(3);
    CHECK_THROWS_TYPE_WITH((t << 1, 2), std::length_error,
                           "State: comma initializer given 2 values for a state of size 3");
    CHECK(t == st(1, 2, 0));
  }
  SECTION("an empty state takes no values") {
    State t;
    CHECK_THROWS_TYPE_WITH(t << 1, std::length_error,
                           "State: comma initializer given values for a state of size 0");
  }
}

TEST_CASE("State: arithmetic is feature-wise and refuses mismatched sizes", "[concepts][state]") {
  const State a = st(1, 2);
  const State b = st(0.5, -1);
  CHECK(a + b == st(1.5, 1));
  CHECK(a - b == st(0.5, 3));
  CHECK(a * 2.0 == st(2, 4));
  CHECK(2.0 * a == st(2, 4));
  CHECK(-a == st(-1, -2));
  State c = a;
  c += b;
  c -= a;
  CHECK(c == b);
  c *= 4.0;
  CHECK(c == st(2, -4));
  // As the planners use it: x + (next - query).
  CHECK(State(a + (st(3, 3) - st(1, 1))) == st(3, 4));
  // Over the heap too.
  const State h = counting(64);
  const State d = h + h - h * 0.5;
  CHECK(d[63] == 96.0);
  CHECK_THROWS_TYPE_WITH(a + counting(3), std::invalid_argument,
                         "State: operator+ on states of size 2 and 3");
  CHECK_THROWS_TYPE_WITH(a - State(), std::invalid_argument,
                         "State: operator- on states of size 2 and 0");
  State e = a;
  CHECK_THROWS_AS(e += counting(64), std::invalid_argument);
  CHECK(e == a);
}

TEST_CASE("State: equality compares size and features, and printing shows them",
          "[concepts][state]") {
  CHECK(st(1, 2) == st(1, 2));
  CHECK(st(1, 2) != st(1, 3));
  CHECK(st(1, 2) != st(1, 2, 0));
  CHECK(State() == State());
  CHECK(State() != State(1));
  CHECK(counting(64) == counting(64));
  State n = st(std::numeric_limits<double>::quiet_NaN());
  CHECK(n != n);  // NOLINT(misc-redundant-expression): NaN is not equal to itself
  std::ostringstream os;
  os << st(0.5, -1) << State();
  CHECK(os.str() == "(0.5, -1)()");
}

TEST_CASE("State: a vector of states of mixed sizes grows and copies correctly",
          "[concepts][state]") {
  std::vector<State> v;
  for (int i = 0; i < 100; ++i) {
    v.push_back(counting(1 + (i * 7) % 70));
  }
  const std::vector<State> copy = v;
  for (int i = 0; i < 100; ++i) {
    check_counting(copy[static_cast<std::size_t>(i)], 1 + (i * 7) % 70);
  }
}
