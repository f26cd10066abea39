// SPDX-License-Identifier: MIT
// Unit tests of the current-state seqlock (agent/detail/current_state.hpp), alone.

#include <atomic>
#include <cstdint>
#include <stop_token>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/detail/current_state.hpp>

namespace {

using rtmba::State;
using rtmba::detail::CurrentState;

State filled(int n, double x) {
  State s(n);
  for (int i = 0; i < n; ++i) {
    s[i] = x + static_cast<double>(i);
  }
  return s;
}

}  // namespace

TEST_CASE("CurrentState: versions count publishes and reads return the latest state",
          "[threaded][current_state]") {
  for (const int n : {1, 2, rtmba::kMaxFeatures}) {
    CAPTURE(n);
    CurrentState cs(n);
    CHECK(cs.size() == n);
    State out;
    CHECK(cs.read(out) == 0);
    REQUIRE(out.size() == n);
    CHECK(out == State::Zero(n));
    cs.publish(filled(n, 1.0));
    cs.publish(filled(n, 5.0));
    CHECK(cs.version() == 2);
    CHECK(cs.read(out) == 2);
    CHECK(out == filled(n, 5.0));
  }
}

TEST_CASE("CurrentState: a state is read with the action published with it",
          "[threaded][current_state]") {
  CurrentState cs(2);
  State out;
  rtmba::Action taken = 7;
  CHECK(cs.read(out, taken) == 0);
  CHECK(taken == -1);  // nothing published
  cs.publish(filled(2, 1.0), 3);
  CHECK(cs.read(out, taken) == 1);
  CHECK(out == filled(2, 1.0));
  CHECK(taken == 3);
  cs.publish(filled(2, 2.0));  // without an action
  CHECK(cs.read(out, taken) == 2);
  CHECK(taken == -1);
}

TEST_CASE("CurrentState: readers never see a torn state", "[threaded][current_state]") {
  const int n = rtmba::kMaxFeatures;
  CurrentState cs(n);
  std::atomic<bool> done{false};
  std::atomic<std::uint64_t> torn{0};
  std::atomic<std::uint64_t> reads{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < 2; ++r) {
    readers.emplace_back([&] {
      State out;
      std::uint64_t last = 0;
      while (!done.load()) {
        const std::uint64_t v = cs.read(out);
        // publish k stores k + i in feature i; versions never go back
        if (v < last || (v > 0 && out != filled(n, out[0])) ||
            (v > 0 && out[0] != static_cast<double>(v))) {
          torn.fetch_add(1);
        }
        last = v;
        reads.fetch_add(1);
      }
    });
  }
  for (int k = 1; k <= 50000; ++k) {
    cs.publish(filled(n, static_cast<double>(k)));
  }
  while (reads.load() < 1000) {
    cs.publish(filled(n, static_cast<double>(cs.version() + 1)));
  }
  done.store(true);
  for (std::thread& t : readers) {
    t.join();
  }
  CHECK(torn.load() == 0);
}

TEST_CASE("CurrentState: wait_newer sleeps until a newer publish or a stop",
          "[threaded][current_state]") {
  CurrentState cs(2);
  cs.publish(filled(2, 1.0));
  std::stop_source stop;
  CHECK(cs.wait_newer(0, stop.get_token()));  // already newer: returns at once
  bool woke = false;
  std::thread sleeper([&] { woke = cs.wait_newer(1, stop.get_token()); });
  cs.publish(filled(2, 2.0));
  sleeper.join();
  CHECK(woke);
  std::thread stopped([&] { woke = cs.wait_newer(2, stop.get_token()); });
  stop.request_stop();
  stopped.join();
  CHECK_FALSE(woke);
  CHECK(cs.version() == 2);
}
