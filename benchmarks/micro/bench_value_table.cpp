// SPDX-License-Identifier: MIT
// ValueTable at 2, 4, 6, 10 and 14 features (docs/models.md#planning-memory): the memory per cell
// written, and the action thread's read (StateSpace::index + best_action / select_action) and a
// planner's write (update) of a table holding 50,000 written cells (2 features: the paper's
// 100 x 100 grid, every cell; more: 20 bins per feature). 2F + 1 actions, as a task whose actions
// push each feature up or down or do nothing. Timings are never pass/fail.
#include <algorithm>
#include <cstdint>
#include <vector>

#include <benchmark/benchmark.h>

#include <rtmba/planner/value_table.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>

namespace {

using rtmba::CellView;
using rtmba::State;
using rtmba::StateSpace;
using rtmba::ValueTable;

constexpr std::int64_t kWritten = 50000;

StateSpace grid(int features) {
  return StateSpace(std::vector<rtmba::Axis>(static_cast<std::size_t>(features),
                                             {0.0, 1.0, features == 2 ? 100 : 20}));
}

// A table with kWritten random cells written (fewer if the grid is smaller), and their states.
struct Filled {
  explicit Filled(int features)
      : table(grid(features), 2 * features + 1, rtmba::ValueTableConfig{0.0, 0.01, 1, 1}) {
    rtmba::Rng rng = rtmba::make_rng(7);
    const std::int64_t n = std::min(kWritten, table.size());
    for (std::int64_t i = 0; i < n; ++i) {
      State s(features);
      for (int f = 0; f < features; ++f) {
        s[f] = rtmba::uniform01(rng);
      }
      const std::int64_t id = table.space().index(s);
      table.update(id, [i](CellView c) { c.q[static_cast<std::size_t>(i) % c.q.size()] = 1.0; });
      states.push_back(s);
    }
  }

  ValueTable table;
  std::vector<State> states;
};

void BM_MemoryPerCell(benchmark::State& st) {
  const int features = static_cast<int>(st.range(0));
  for (auto _ : st) {
    const ValueTable empty(grid(features), 2 * features + 1);
    const Filled f(features);
    benchmark::DoNotOptimize(f.table.allocated_cells());
    st.counters["cells"] = static_cast<double>(f.table.allocated_cells());
    st.counters["bytes_per_cell"] =
        static_cast<double>(f.table.memory_bytes() - empty.memory_bytes()) /
        static_cast<double>(f.table.allocated_cells());
  }
}

void BM_ActRead(benchmark::State& st) {
  const int features = static_cast<int>(st.range(0));
  const Filled f(features);
  rtmba::Rng rng = rtmba::make_rng(3);
  std::size_t i = 0;
  for (auto _ : st) {
    const State& s = f.states[i++ % f.states.size()];
    benchmark::DoNotOptimize(f.table.best_action(f.table.space().index_unchecked(s)));
    benchmark::DoNotOptimize(f.table.select_action(f.table.space().index_unchecked(s), rng));
  }
}

void BM_Update(benchmark::State& st) {
  const int features = static_cast<int>(st.range(0));
  Filled f(features);
  std::size_t i = 0;
  for (auto _ : st) {
    const State& s = f.states[i++ % f.states.size()];
    f.table.update(f.table.space().index_unchecked(s), [](CellView c) {
      c.q[0] += 0.1 * (1.0 - c.q[0]);
      ++c.visits;
    });
  }
}

void features(benchmark::internal::Benchmark* b) {
  for (const int f : {2, 4, 6, 10, 14}) {
    b->Arg(f);
  }
}

}  // namespace

BENCHMARK(BM_MemoryPerCell)->Apply(features)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ActRead)->Apply(features);
BENCHMARK(BM_Update)->Apply(features);
