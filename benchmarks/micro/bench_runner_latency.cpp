// SPDX-License-Identifier: MIT
//
// Where the experiment runner's act() latency comes from (docs/latency.md). The agent is the one
// `rtmba run --agent texplore --env mcar --deterministic` runs: make_texplore_threaded (random
// forest + UCT, one planning thread), on deterministic Mountain Car behind a type-erased
// environment (every call virtual, the environment on the heap, as the command's).
//   Runner:   run_episodes with FixedRate(25), 5 episodes; the counters are the medians over
//             episodes 1-4 (episode 0 grows the model from nothing) of each episode's
//             act_latency p50, p99 and max, as the command prints them per episode, and the
//             worst episode's p99. placement: 0 = where the scheduler puts the threads; 1 = the
//             caller and the agent's background threads pinned to CPU 0; 2 = the caller on
//             CPU 0, the background threads on CPU 1.
//   Paired:   one agent, one run; the pause before each call cycles through five kinds, so every
//             kind meets the same load and the same agent: sleep_until 40 ms (25 Hz), spin 40 ms,
//             sleep to 200 us before the deadline then spin (40 ms), sleep_until 10 ms (100 Hz)
//             and 1 ms (1000 Hz). Each call's sensation (through the erased environment) and the
//             agent's call are timed apart; <kind>_p50_us / _p99_us are the call's, sense_* the
//             sensation's after 40 ms of sleep, sense_call_* the two together (what the runner
//             timed before it read the sensation first); caller_page_faults counts the caller
//             thread's page faults over the recorded calls.
//   Unpaced:  100,000 calls back to back, each bracketed (outside its timed section) by
//             getrusage(RUSAGE_THREAD): of the calls over 1 ms, how many were preempted
//             (involuntary context switch) and how many took a page fault, and their median.

#include <algorithm>
#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

#include <rtmba/agent/texplore.hpp>
#include <rtmba/concepts.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/stats.hpp>

#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

namespace {

using Clock = std::chrono::steady_clock;

constexpr std::uint64_t kSeed = 1;  // the command's default experiment seed

// Any Environment behind virtual calls, as the command's AnyEnvironment (src/cli), which a
// benchmark built against the installed library cannot include.
class ErasedEnv {
 public:
  template <rtmba::Environment E>
  explicit ErasedEnv(E env) : impl_(std::make_unique<Impl<E>>(std::move(env))) {}

  [[nodiscard]] rtmba::State sensation() const { return impl_->sensation(); }

  double apply(rtmba::Action a) { return impl_->apply(a); }

  [[nodiscard]] bool terminal() const { return impl_->terminal(); }

  void reset() { impl_->reset(); }

  [[nodiscard]] int num_actions() const { return impl_->num_actions(); }

  [[nodiscard]] rtmba::FeatureBounds bounds() const { return impl_->bounds(); }

  [[nodiscard]] rtmba::RewardRange reward_range() const { return impl_->reward_range(); }

  [[nodiscard]] int max_steps() const { return impl_->max_steps(); }

  std::vector<rtmba::Experience> seed_experiences() { return impl_->seed_experiences(); }

 private:
  struct Base {
    Base() = default;
    Base(const Base&) = delete;
    Base& operator=(const Base&) = delete;
    Base(Base&&) = delete;
    Base& operator=(Base&&) = delete;
    virtual ~Base() = default;
    [[nodiscard]] virtual rtmba::State sensation() const = 0;
    virtual double apply(rtmba::Action a) = 0;
    [[nodiscard]] virtual bool terminal() const = 0;
    virtual void reset() = 0;
    [[nodiscard]] virtual int num_actions() const = 0;
    [[nodiscard]] virtual rtmba::FeatureBounds bounds() const = 0;
    [[nodiscard]] virtual rtmba::RewardRange reward_range() const = 0;
    [[nodiscard]] virtual int max_steps() const = 0;
    virtual std::vector<rtmba::Experience> seed_experiences() = 0;
  };

  template <class E>
  struct Impl final : Base {
    explicit Impl(E e) : env(std::move(e)) {}

    [[nodiscard]] rtmba::State sensation() const override { return env.sensation(); }

    double apply(rtmba::Action a) override { return env.apply(a); }

    [[nodiscard]] bool terminal() const override { return env.terminal(); }

    void reset() override { env.reset(); }

    [[nodiscard]] int num_actions() const override { return env.num_actions(); }

    [[nodiscard]] rtmba::FeatureBounds bounds() const override { return env.bounds(); }

    [[nodiscard]] rtmba::RewardRange reward_range() const override { return env.reward_range(); }

    [[nodiscard]] int max_steps() const override { return env.max_steps(); }

    std::vector<rtmba::Experience> seed_experiences() override { return env.seed_experiences(); }

    E env;
  };

  std::unique_ptr<Base> impl_;
};

static_assert(rtmba::Environment<ErasedEnv>);

ErasedEnv make_env() {
  return ErasedEnv(rtmba::MountainCar(rtmba::MountainCarConfig{}));
}

auto make_agent() {
  const rtmba::MountainCar env;
  rtmba::TexploreOptions options;
  options.seed = kSeed;
  return rtmba::make_texplore_threaded(rtmba::describe_task(env), options);
}

double micros(Clock::duration d) {
  return std::chrono::duration<double, std::micro>(d).count();
}

// The median of `v` (nearest rank, as rtmba::summarize_latencies); 0 if empty.
double median(std::vector<double> v) {
  return v.empty() ? 0.0 : rtmba::quantile_in_place(v, 0.5);
}

// Where the threads run: the scheduler's choice, or pinned.
enum Placement : std::int64_t {
  kFree = 0,      // the scheduler's choice
  kTogether = 1,  // the caller and the agent's background threads on CPU 0
  kApart = 2,     // the caller on CPU 0, the background threads on CPU 1
};

// Pins the calling thread to `caller_cpu` and every other thread of the process (the agent's
// background threads; Google Benchmark runs none) to `others_cpu`; false if the OS refused.
bool place_threads(int caller_cpu, int others_cpu) {
  const pid_t self = gettid();
  bool ok = true;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    const pid_t tid = std::stoi(task.path().filename().string());
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<std::size_t>(tid == self ? caller_cpu : others_cpu), &set);
    ok = sched_setaffinity(tid, sizeof(set), &set) == 0 && ok;
  }
  return ok;
}

void BM_Runner(benchmark::State& state) {
  const auto hz = static_cast<double>(state.range(0));
  const int episodes = static_cast<int>(state.range(1));
  const auto placement = static_cast<Placement>(state.range(2));
  cpu_set_t original;  // the caller's CPUs, restored after the run
  if (sched_getaffinity(0, sizeof(original), &original) != 0) {
    state.SkipWithError("sched_getaffinity failed");
    return;
  }
  for (auto _ : state) {
    ErasedEnv env = make_env();
    auto agent = make_agent();
    agent.seed(env.seed_experiences());  // as run_episodes would, before the threads start
    agent.start();
    if (placement != kFree && !place_threads(0, placement == kTogether ? 0 : 1)) {
      state.SkipWithError("sched_setaffinity failed (fewer than 2 CPUs?)");
      break;
    }
    const std::vector<rtmba::EpisodeRecord> records = rtmba::run_episodes(
        env, agent, rtmba::RunnerConfig{.episodes = episodes, .seed_agent = false},
        rtmba::NoObserver{}, rtmba::FixedRate(hz));
    agent.stop();
    std::vector<double> p50;
    std::vector<double> p99;
    std::vector<double> max;
    std::int64_t calls = 0;
    for (std::size_t e = 1; e < records.size(); ++e) {
      const rtmba::LatencySummary& s = records[e].act_latency;
      p50.push_back(s.p50 * 1e6);
      p99.push_back(s.p99 * 1e6);
      max.push_back(s.max * 1e6);
      calls += static_cast<std::int64_t>(s.count);
    }
    state.counters["calls"] = static_cast<double>(calls);
    state.counters["episodes"] = static_cast<double>(p50.size());
    state.counters["p50_us"] = median(p50);
    state.counters["p99_us"] = median(p99);
    state.counters["max_us"] = median(max);
    state.counters["worst_p99_us"] = p99.empty() ? 0.0 : *std::max_element(p99.begin(), p99.end());
  }
  // The next benchmark's threads (which inherit the caller's CPUs) run where they like.
  static_cast<void>(sched_setaffinity(0, sizeof(original), &original));
}

BENCHMARK(BM_Runner)
    ->ArgNames({"hz", "episodes", "placement"})
    ->Args({25, 5, kFree})
    ->Args({25, 5, kTogether})
    ->Args({25, 5, kApart})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

rusage thread_usage() {
  rusage u{};
  getrusage(RUSAGE_THREAD, &u);
  return u;
}

// How the caller waits for its next tick.
enum class Wait { kSleep, kSpin, kSleepThenSpin };

struct PauseKind {
  const char* name;
  Wait wait;
  std::chrono::milliseconds pause;
  std::vector<double> call{};   // us
  std::vector<double> sense{};  // us
};

constexpr auto kSpinLead = std::chrono::microseconds(200);  // sleep-then-spin: the spun part

void wait_until(Clock::time_point t, Wait w) {
  if (w == Wait::kSleepThenSpin) {
    std::this_thread::sleep_until(t - kSpinLead);
  }
  if (w == Wait::kSleep) {
    std::this_thread::sleep_until(t);
  } else {
    while (Clock::now() < t) {
    }
  }
}

void BM_Paired(benchmark::State& state) {
  const int calls = static_cast<int>(state.range(0));
  const int warmup = static_cast<int>(state.range(1));  // calls before any is recorded
  for (auto _ : state) {
    std::array<PauseKind, 5> kinds{
        {{"sleep40", Wait::kSleep, std::chrono::milliseconds(40)},
         {"spin40", Wait::kSpin, std::chrono::milliseconds(40)},
         {"sleepspin40", Wait::kSleepThenSpin, std::chrono::milliseconds(40)},
         {"sleep10", Wait::kSleep, std::chrono::milliseconds(10)},
         {"sleep1", Wait::kSleep, std::chrono::milliseconds(1)}}};
    // The records' memory is touched before the run, so that recording faults in no page.
    const auto prefault = [calls](std::vector<double>& v) {
      v.assign(static_cast<std::size_t>(calls), 0.0);
      v.clear();
    };
    for (PauseKind& k : kinds) {
      prefault(k.call);
      prefault(k.sense);
    }
    ErasedEnv env = make_env();
    auto agent = make_agent();
    agent.seed(env.seed_experiences());
    std::vector<double> sense_call;  // sleep40: sensation + call, as the runner timed them before
    prefault(sense_call);
    rusage recorded_from{};  // the caller's usage when recording starts
    bool in_episode = false;
    int steps = 0;
    rtmba::Action a = 0;
    auto tick = Clock::now();
    for (int i = 0; i < calls; ++i) {
      if (i == warmup) {
        recorded_from = thread_usage();
      }
      PauseKind& k = kinds[static_cast<std::size_t>(i) % kinds.size()];
      tick = std::max(tick + k.pause, Clock::now());
      wait_until(tick, k.wait);
      if (in_episode) {  // the world's step, as the runner's: apply, then the episode's end
        const double r = env.apply(a);
        ++steps;
        if (env.terminal() || steps >= env.max_steps()) {
          if (env.terminal()) {
            agent.last_action(r);
          } else {
            static_cast<void>(agent.next_action(r, env.sensation()));
          }
          env.reset();
          in_episode = false;
          steps = 0;
        } else {
          const auto t0 = Clock::now();
          const rtmba::State s = env.sensation();
          const auto t1 = Clock::now();
          a = agent.next_action(r, s);
          const auto t2 = Clock::now();
          if (i >= warmup) {
            k.sense.push_back(micros(t1 - t0));
            k.call.push_back(micros(t2 - t1));
            if (&k == kinds.data()) {
              sense_call.push_back(micros(t2 - t0));
            }
          }
          continue;
        }
      }
      a = agent.first_action(env.sensation());  // not recorded: one per episode
      in_episode = true;
    }
    const rusage recorded_to = thread_usage();
    agent.stop();
    // Page faults of the caller's thread while it recorded (its pauses, the world's steps and
    // the agent's calls).
    state.counters["caller_page_faults"] =
        static_cast<double>(recorded_to.ru_minflt + recorded_to.ru_majflt -
                            recorded_from.ru_minflt - recorded_from.ru_majflt);
    for (PauseKind& k : kinds) {
      const std::string n = k.name;
      state.counters[n + "_calls"] = static_cast<double>(k.call.size());
      const rtmba::LatencySummary s = rtmba::summarize_latencies(k.call);
      state.counters[n + "_p50_us"] = s.p50;
      state.counters[n + "_p99_us"] = s.p99;
    }
    const rtmba::LatencySummary sense = rtmba::summarize_latencies(kinds[0].sense);
    state.counters["sense_p50_us"] = sense.p50;
    state.counters["sense_p99_us"] = sense.p99;
    const rtmba::LatencySummary both = rtmba::summarize_latencies(sense_call);
    state.counters["sense_call_p50_us"] = both.p50;
    state.counters["sense_call_p99_us"] = both.p99;
  }
}

BENCHMARK(BM_Paired)
    ->ArgNames({"calls", "warmup"})
    ->Args({1000, 200})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

void BM_UnpacedStalls(benchmark::State& state) {
  const int calls = static_cast<int>(state.range(0));
  constexpr double kSlowUs = 1000.0;
  for (auto _ : state) {
    ErasedEnv env = make_env();
    auto agent = make_agent();
    agent.seed(env.seed_experiences());
    std::vector<double> latency;
    latency.reserve(static_cast<std::size_t>(calls));
    std::vector<double> slow;
    std::int64_t slow_preempted = 0;
    std::int64_t slow_faulted = 0;
    std::int64_t faulted = 0;
    bool in_episode = false;
    int steps = 0;
    rtmba::Action a = 0;
    for (int i = 0; i < calls; ++i) {
      if (in_episode) {
        const double r = env.apply(a);
        ++steps;
        if (env.terminal() || steps >= env.max_steps()) {
          if (env.terminal()) {
            agent.last_action(r);
          } else {
            static_cast<void>(agent.next_action(r, env.sensation()));
          }
          env.reset();
          in_episode = false;
          steps = 0;
        } else {
          const rtmba::State s = env.sensation();
          const rusage u0 = thread_usage();
          const auto t0 = Clock::now();
          a = agent.next_action(r, s);
          const auto t1 = Clock::now();
          const rusage u1 = thread_usage();
          const double us = micros(t1 - t0);
          latency.push_back(us);
          const bool fault = u1.ru_minflt + u1.ru_majflt != u0.ru_minflt + u0.ru_majflt;
          faulted += fault ? 1 : 0;
          if (us > kSlowUs) {
            slow.push_back(us);
            slow_preempted += u1.ru_nivcsw != u0.ru_nivcsw ? 1 : 0;
            slow_faulted += fault ? 1 : 0;
          }
          continue;
        }
      }
      a = agent.first_action(env.sensation());
      in_episode = true;
    }
    static_cast<void>(agent.wait_learned(std::chrono::seconds(120)));
    agent.stop();
    const rtmba::LatencySummary s = rtmba::summarize_latencies(latency);
    state.counters["calls"] = static_cast<double>(s.count);
    state.counters["p50_us"] = s.p50;
    state.counters["p99_us"] = s.p99;
    state.counters["max_us"] = s.max;
    state.counters["faulted_calls"] = static_cast<double>(faulted);
    state.counters["slow_calls"] = static_cast<double>(slow.size());
    state.counters["slow_preempted"] = static_cast<double>(slow_preempted);
    state.counters["slow_faulted"] = static_cast<double>(slow_faulted);
    state.counters["slow_median_us"] = median(slow);
  }
}

BENCHMARK(BM_UnpacedStalls)
    ->ArgNames({"calls"})
    ->Arg(100000)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
