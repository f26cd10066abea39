// SPDX-License-Identifier: MIT
//
// MuJoCo simulator speed (docs/mujoco.md): raw mj_step calls per second on each of the
// project's models, and MujocoEnv ticks per second (one control period of mj_step, the
// forward pass of the new state, the state and the reward) on each task. Built with the MuJoCo
// component only.

#include <cstdint>
#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>

#include <rtmba/mujoco/mujoco_env.hpp>

namespace {

namespace fs = std::filesystem;
using rtmba::Action;

const char* const kTasks[] = {"pendulum.json", "cartpole.json", "cartpole_swingup.json",
                              "acrobot.json", "reacher.json"};

rtmba::MujocoEnv task(std::int64_t i) {
  const fs::path d = fs::path(RTMBA_MUJOCO_DATA_DIR) / kTasks[i];
  return rtmba::MujocoEnv({rtmba::mujoco_model_of(d), d, 1});
}

// One mj_step of the task's model (its own timestep, 5 ms), actions cycling.
void BM_MujocoPhysicsStep(benchmark::State& state) {
  rtmba::MujocoEnv env = task(state.range(0));
  state.SetLabel(kTasks[state.range(0)]);
  mjData* d = mj_makeData(&env.model());
  std::int64_t steps = 0;
  for (auto _ : state) {
    d->ctrl[0] = static_cast<double>(steps % 3) - 1.0;
    mj_step(&env.model(), d);
    if (++steps % 2000 == 0) {
      mj_resetData(&env.model(), d);
    }
  }
  benchmark::DoNotOptimize(d->qpos[0]);
  mj_deleteData(d);
  state.counters["mj_steps"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_MujocoPhysicsStep)->DenseRange(0, 4);

// One tick of the environment: apply (substeps x mj_step + mj_forward), sensation, terminal.
void BM_MujocoEnvTick(benchmark::State& state) {
  rtmba::MujocoEnv env = task(state.range(0));
  state.SetLabel(kTasks[state.range(0)]);
  std::int64_t steps = 0;
  double total = 0.0;
  for (auto _ : state) {
    total += env.apply(static_cast<Action>(steps % env.num_actions()));
    rtmba::State s = env.sensation();
    benchmark::DoNotOptimize(s);
    if (env.terminal() || env.steps() >= env.max_steps()) {
      env.reset();
    }
    ++steps;
  }
  benchmark::DoNotOptimize(total);
  state.counters["ticks"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  state.counters["mj_steps"] =
      benchmark::Counter(static_cast<double>(steps * env.substeps()), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_MujocoEnvTick)->DenseRange(0, 4);

}  // namespace
