// SPDX-License-Identifier: MIT
// State of up to kInlineFeatures features never touches the heap: this file replaces the global
// operator new/delete of the concepts_tests program with counting versions (counting only while a
// test asks, on its own thread), so every allocation a State makes is seen.
#include <cstddef>
#include <cstdlib>
#include <new>
#include <utility>

#include <catch2/catch.hpp>

#include <rtmba/types.hpp>

namespace {

thread_local bool g_counting = false;        // this thread's allocations are being counted
thread_local std::size_t g_allocations = 0;  // operator new calls while counting

// Where escape() puts a state's data, so the compiler cannot drop an allocation as unused.
const double* volatile g_sink = nullptr;

void escape(const rtmba::State& s) {
  g_sink = s.data();
}

void* counted_alloc(std::size_t n) {
  if (g_counting) {
    ++g_allocations;
  }
  if (void* p = std::malloc(n == 0 ? 1 : n)) {
    return p;
  }
  throw std::bad_alloc();
}

// The allocations `f` makes on this thread.
template <class F>
std::size_t allocations_of(F&& f) {
  g_allocations = 0;
  g_counting = true;
  try {
    std::forward<F>(f)();
  } catch (...) {
    g_counting = false;
    throw;
  }
  g_counting = false;
  return g_allocations;
}

}  // namespace

// Every unaligned form is replaced, so that no allocation of one family is freed by another
// (AddressSanitizer checks that); the aligned forms keep the library's new and delete.
void* operator new(std::size_t n, const std::nothrow_t& /*tag*/) noexcept {
  try {
    return counted_alloc(n);
  } catch (const std::bad_alloc&) {
    return nullptr;
  }
}

void* operator new[](std::size_t n, const std::nothrow_t& tag) noexcept {
  return operator new(n, tag);
}

void operator delete(void* p, const std::nothrow_t& /*tag*/) noexcept {
  std::free(p);
}

void operator delete[](void* p, const std::nothrow_t& /*tag*/) noexcept {
  std::free(p);
}

void* operator new(std::size_t n) {
  return counted_alloc(n);
}

void* operator new[](std::size_t n) {
  return counted_alloc(n);
}

void operator delete(void* p) noexcept {
  std::free(p);
}

void operator delete[](void* p) noexcept {
  std::free(p);
}

void operator delete(void* p, std::size_t /*n*/) noexcept {
  std::free(p);
}

void operator delete[](void* p, std::size_t /*n*/) noexcept {
  std::free(p);
}

using rtmba::State;

TEST_CASE("State: sizes up to kInlineFeatures never allocate", "[concepts][state]") {
  // The counter works: a heap-sized State allocates once.
  CHECK(allocations_of([] {
          const State big(rtmba::kInlineFeatures + 1);
          escape(big);
        }) == 1);

  for (const State::Index n : {State::Index{1}, State::Index{2}, State::Index{4}, State::Index{14},
                               State::Index{rtmba::kInlineFeatures}}) {
    CAPTURE(n);
    const std::size_t count = allocations_of([n] {
      State a(n);
      a[0] = 1.0;
      State b = a;                  // copy
      State c = std::move(b);       // move
      b = c;                        // copy-assign
      c = State::Constant(n, 2.0);  // move-assign
      State d = a + c - a * 0.5;    // arithmetic
      d.resize(1);                  // resize within the inline capacity
      d.resize(n);
      a.swap(d);
      const State e = State::Zero(n);
      escape(a);
      escape(e);
      return e == a;
    });
    CHECK(count == 0);
  }
}

TEST_CASE("State: the comma initializer allocates nothing for an inline state",
          "[concepts][state]") {
  std::size_t count = 0;
  count = allocations_of([] {
    State s(4);
    s << 1.0, 2.0, 3.0, 4.0;
  });
  CHECK(count == 0);
  count = allocations_of([] {
    State s(rtmba::kInlineFeatures);
    State t = State::Zero(rtmba::kInlineFeatures);
    State u = s + t;
    s = u;
    t = std::move(u);
  });
  CHECK(count == 0);
}

TEST_CASE("State: a heap state allocates once per copy and never per move", "[concepts][state]") {
  State big(64);
  CHECK(allocations_of([&] {
          const State copy = big;
          escape(copy);
        }) == 1);
  CHECK(allocations_of([&] {
          State moved = std::move(big);
          big = std::move(moved);
        }) == 0);
  CHECK(big.size() == 64);
  State same(64);
  CHECK(allocations_of([&] { same = big; }) == 0);  // same size: copied in place
}
