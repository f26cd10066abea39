// SPDX-License-Identifier: MIT
// Unit tests of the worker lifecycle (agent/detail/workers.hpp), alone.

#include <atomic>
#include <chrono>
#include <future>
#include <memory>
#include <mutex>
#include <set>
#include <stop_token>
#include <thread>
#include <utility>

#include <catch2/catch.hpp>

#include <rtmba/agent/detail/workers.hpp>

#include <threaded/fakes.hpp>

using rtmba::detail::Workers;
using rtmba::test::kPromptMs;
using rtmba::test::ms_since;
using namespace std::chrono_literals;

namespace {

// Bodies that run until stopped, recording their indices.
struct Recorder {
  std::mutex mu;
  std::set<int> started;  // guarded by mu
  std::atomic<int> finished{0};
};

auto until_stopped(const std::shared_ptr<Recorder>& r) {
  return [r](const std::stop_token& st, int i) {
    {
      std::lock_guard lk(r->mu);
      r->started.insert(i);
    }
    while (!st.stop_requested()) {
      std::this_thread::yield();
    }
    r->finished.fetch_add(1);
  };
}

}  // namespace

TEST_CASE("Workers: start runs every index, stop joins them", "[threaded][workers]") {
  auto rec = std::make_shared<Recorder>();
  Workers w(10s);
  CHECK_FALSE(w.running());
  w.start(4, until_stopped(rec));
  CHECK(w.running());
  w.start(4, until_stopped(rec));  // no-op while running
  CHECK(w.stop());
  CHECK_FALSE(w.running());
  CHECK(w.alive() == 0);
  CHECK(rec->finished.load() == 4);
  CHECK(rec->started == std::set<int>{0, 1, 2, 3});
  CHECK_FALSE(w.stop());  // already stopped
}

TEST_CASE("Workers: stop detaches a straggler within the wait", "[threaded][workers]") {
  auto release = std::make_shared<std::promise<void>>();
  auto done = std::make_shared<std::promise<void>>();
  std::shared_future<void> released = release->get_future().share();
  std::future<void> finished = done->get_future();
  Workers w(20ms);
  w.start(1, [released, done](const std::stop_token&, int) {
    released.wait();  // ignores the stop request, like a model update in flight
    done->set_value();
  });
  const auto t0 = std::chrono::steady_clock::now();
  CHECK_FALSE(w.stop());
  CHECK(ms_since(t0) < kPromptMs);
  CHECK_FALSE(w.running());
  CHECK(w.alive() == 1);
  release->set_value();
  finished.wait();  // the detached thread finishes alone, with what it co-owns
  w.start(1, [](const std::stop_token&, int) {});  // a new run counts its own threads
  // stop() joins only threads that leave within its 20 ms: wait until the new one has finished
  // (on a loaded machine it may not even have started yet).
  rtmba::test::wait_until([&] { return w.alive() == 0; });
  CHECK(w.stop());
}

TEST_CASE("Workers: moving hands the threads over", "[threaded][workers]") {
  auto rec = std::make_shared<Recorder>();
  Workers a(10s);
  a.start(2, until_stopped(rec));
  Workers b(std::move(a));
  CHECK(b.running());
  CHECK_FALSE(a.running());  // NOLINT(bugprone-use-after-move): the moved-from state is specified
  Workers c(10s);
  c.start(1, until_stopped(rec));
  c = std::move(b);  // stops c's own thread first
  CHECK(rec->finished.load() == 1);
  CHECK(c.running());
  CHECK(c.stop());
  CHECK(rec->finished.load() == 3);
}
