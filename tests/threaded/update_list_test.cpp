// SPDX-License-Identifier: MIT
// Unit tests of the update list (agent/detail/update_list.hpp), alone.

#include <cstdint>
#include <stop_token>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/detail/update_list.hpp>

#include "support/support.hpp"

namespace {

using rtmba::Experience;
using rtmba::detail::UpdateList;
using rtmba::test::st;
using namespace std::chrono_literals;

Experience numbered(std::uint64_t i) {
  return Experience{st(static_cast<double>(i)), 0, static_cast<double>(i), st(0.0), false};
}

std::vector<double> rewards(const UpdateList::Batch& b) {
  std::vector<double> out;
  for (const Experience& e : b.items) {
    out.push_back(e.reward);
  }
  return out;
}

}  // namespace

TEST_CASE("UpdateList: take returns the whole list in order and finish counts it",
          "[threaded][update_list]") {
  UpdateList list(3);
  for (std::uint64_t i = 0; i < 600; ++i) {  // more than two chunks
    list.append(numbered(i));
  }
  CHECK(list.appended() == 600);
  CHECK_FALSE(list.wait_learned(0ns));
  std::stop_source stop;
  UpdateList::Batch b;
  REQUIRE(list.take(stop.get_token(), b));
  REQUIRE(b.items.size() == 600);
  for (std::size_t i = 0; i < b.items.size(); ++i) {
    CHECK(b.items[i].reward == static_cast<double>(i));
  }
  CHECK(list.finish(b, true) == 0);
  CHECK(b.items.empty());
  CHECK(b.chunks.empty());
  CHECK(list.learned() == 600);
  CHECK(list.wait_learned(0ns));
  list.append(numbered(600));  // reuses a recycled chunk
  REQUIRE(list.take(stop.get_token(), b));
  CHECK(rewards(b) == std::vector<double>{600.0});
  list.finish(b, true);
  CHECK(list.learned() == 601);
}

TEST_CASE("UpdateList: a failed batch is retried first and dropped after max_attempts",
          "[threaded][update_list]") {
  UpdateList list(2);
  std::stop_source stop;
  UpdateList::Batch b;
  list.append(numbered(0));
  REQUIRE(list.take(stop.get_token(), b));
  CHECK(list.finish(b, false) == 0);  // first failure: carried over
  CHECK_FALSE(list.wait_learned(0ns));
  list.append(numbered(1));
  REQUIRE(list.take(stop.get_token(), b));
  CHECK(rewards(b) == std::vector<double>{0.0, 1.0});  // the carried batch first
  CHECK(list.finish(b, false) == 2);                   // second failure: dropped
  CHECK(list.dropped() == 2);
  CHECK(list.learned() == 0);
  CHECK(list.wait_learned(0ns));  // learned + dropped == appended
  list.append(numbered(2));
  REQUIRE(list.take(stop.get_token(), b));
  CHECK(rewards(b) == std::vector<double>{2.0});  // nothing learned twice
  CHECK(list.finish(b, true) == 0);
  CHECK(list.learned() == 1);
}

TEST_CASE("UpdateList: direct updates only while nothing is out, pending or carried",
          "[threaded][update_list]") {
  UpdateList list(3);
  REQUIRE(list.begin_direct());
  CHECK_FALSE(list.begin_direct());  // one update at a time
  list.end_direct(4);
  CHECK(list.appended() == 4);
  CHECK(list.learned() == 4);
  list.append(numbered(0));
  CHECK_FALSE(list.begin_direct());  // pending: would reorder
  std::stop_source stop;
  UpdateList::Batch b;
  REQUIRE(list.take(stop.get_token(), b));
  CHECK_FALSE(list.begin_direct());  // a batch is out
  list.finish(b, false);
  CHECK_FALSE(list.begin_direct());  // carried over: would reorder
  list.append(numbered(1));
  REQUIRE(list.take(stop.get_token(), b));
  list.finish(b, true);
  REQUIRE(list.begin_direct());
  list.end_direct(0);  // a failed direct update counts nothing
  CHECK(list.appended() == 6);
  CHECK(list.learned() == 6);
}

TEST_CASE("UpdateList: a sleeping taker wakes for a relayed signal and for a stop",
          "[threaded][update_list]") {
  UpdateList list(3);
  std::stop_source stop;
  UpdateList::Batch b;
  bool took = false;
  std::thread taker([&] { took = list.take(stop.get_token(), b); });
  list.append(numbered(0));  // signals without a system call
  std::uint32_t relayed = 0;
  list.relay(relayed);  // a planning thread passes it on
  taker.join();
  REQUIRE(took);
  CHECK(rewards(b) == std::vector<double>{0.0});
  list.finish(b, true);

  std::thread stopped([&] { took = list.take(stop.get_token(), b); });
  stop.request_stop();
  stopped.join();
  CHECK_FALSE(took);
}

TEST_CASE("UpdateList: one appender and one taker pass every experience once and in order",
          "[threaded][update_list]") {
  constexpr std::uint64_t kCount = 20000;
  UpdateList list(3);
  std::stop_source stop;
  std::vector<double> seen;
  std::thread model([&] {
    UpdateList::Batch b;
    while (list.take(stop.get_token(), b)) {
      for (const Experience& e : b.items) {
        seen.push_back(e.reward);
      }
      list.finish(b, true);
    }
  });
  for (std::uint64_t i = 0; i < kCount; ++i) {
    list.append(numbered(i));
    if (i % 100 == 99) {
      list.wake();
    }
  }
  list.wake();
  REQUIRE(list.wait_learned(std::chrono::seconds(30)));
  stop.request_stop();
  model.join();
  REQUIRE(seen.size() == kCount);
  std::uint64_t out_of_order = 0;
  for (std::size_t i = 0; i < seen.size(); ++i) {
    out_of_order += seen[i] == static_cast<double>(i) ? 0 : 1;
  }
  CHECK(out_of_order == 0);
}
