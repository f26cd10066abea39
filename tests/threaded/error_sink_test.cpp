// SPDX-License-Identifier: MIT
// Unit tests of the error sink (agent/detail/error_sink.hpp), alone.

#include <atomic>
#include <future>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/detail/error_sink.hpp>

using rtmba::detail::ErrorSink;

TEST_CASE("ErrorSink: counts errors, keeps the last and calls the callback",
          "[threaded][error_sink]") {
  std::vector<std::string> seen;
  ErrorSink sink([&](const std::string& m) { seen.push_back(m); });
  CHECK(sink.errors() == 0);
  CHECK(sink.last_error().empty());
  sink.report("model update", "boom");
  sink.report("plan_step", "bang");
  CHECK(sink.errors() == 2);
  CHECK(sink.last_error() == "plan_step: bang");
  CHECK(seen == std::vector<std::string>{"model update: boom", "plan_step: bang"});
}

TEST_CASE("ErrorSink: a throwing callback is swallowed and no callback is fine",
          "[threaded][error_sink]") {
  ErrorSink throwing([](const std::string&) { throw std::runtime_error("callback fails"); });
  CHECK_NOTHROW(throwing.report("a", "b"));
  CHECK(throwing.errors() == 1);
  ErrorSink none(nullptr);
  none.report("a", "b");
  CHECK(none.last_error() == "a: b");
}

TEST_CASE("ErrorSink: close waits for a running callback and stops later ones",
          "[threaded][error_sink]") {
  std::promise<void> entered;
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<int> calls{0};
  std::atomic<bool> finished{false};
  ErrorSink sink([&](const std::string&) {
    if (calls.fetch_add(1) == 0) {
      entered.set_value();
      released.wait();
      finished.store(true);
    }
  });
  std::thread reporter([&] { sink.report("model update", "first"); });
  entered.get_future().wait();
  bool finished_when_closed = false;
  std::thread closer([&] {
    sink.close();
    finished_when_closed = finished.load();
  });
  release.set_value();
  closer.join();
  reporter.join();
  CHECK(finished_when_closed);
  sink.report("plan_step", "after close");
  CHECK(calls.load() == 1);
  CHECK(sink.errors() == 2);
  CHECK(sink.last_error() == "plan_step: after close");
}

TEST_CASE("ErrorSink: priority outcomes and the current exception's message",
          "[threaded][error_sink]") {
  ErrorSink sink(nullptr);
  sink.note_priority(true, "");
  sink.note_priority(false, "not permitted");
  CHECK(sink.priority_lowered() == 1);
  CHECK(sink.priority_failures() == 1);
  CHECK(sink.priority_error() == "not permitted");
  CHECK(sink.errors() == 0);
  try {
    throw std::runtime_error("what");
  } catch (...) {
    CHECK(ErrorSink::current_error() == "what");
  }
  try {
    throw 3;
  } catch (...) {
    CHECK(ErrorSink::current_error() == "unknown exception");
  }
}
