// SPDX-License-Identifier: MIT
// Learning with many state features (benchmarks/features/README.md): TEXPLORE (random forest +
// UCT) on the planar arm of arm.hpp with J joints (2J features, 2J + 1 actions), or the arm's
// hand-written heuristic controller. One line per episode on stdout, tab-separated:
//   mode joints seed episode steps goal table_cells rss_mb rollouts
// (table_cells: UCT's value table cells held; rollouts: UCT's rollouts so far (runs before the
// column was added have 8 columns); rss_mb: the process's resident set now, VmRSS, and
// at the end its peak, VmHWM, on a "# peak_rss_mb" line).
//
//   arm_study --mode threaded|lockstep|heuristic --joints J [--seed S] [--episodes E]
//             [--hz HZ] [--rollouts N] [--bins B] [--max-cells C] [--depth D]
//             [--new-cells B] [--preset many-features|paper] [--out-of-bounds selfloop|clamp]
//             [--root-min-rollouts N] [--plan-ahead 0|1] [--novelty N] [--variance V]
//             [--trace E]
// threaded: ThreadedRTMBA on the RealTime clock at HZ (default 20); lockstep: the sequential
// agent with N rollouts per step (default 50), reproducible bit for bit; bins: per feature
// (default: default_grid_bins(2J)); new-cells: UCTConfig::max_new_cells (default: the
// preset's); preset: TexploreOptions::many_features() (the default) or
// paper(); root-min-rollouts: UCTConfig::root_min_rollouts (default: the preset's); novelty,
// variance: --explore variancenovelty with these weights n and v (ExploreMode::kVarianceNovelty,
// the model wrapped by make_exploration_model(); default: the preset's exploration); trace:
// lockstep only, "terminal" and "step" lines (see Tracer below).
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <rtmba/agent/texplore.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/experiment/runner.hpp>

#include "arm.hpp"

namespace {

// A field of /proc/self/status in MB (VmRSS, VmHWM), -1 if absent.
double status_mb(const std::string& field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field + ":", 0) == 0) {
      return std::stod(line.substr(field.size() + 1)) / 1024.0;
    }
  }
  return -1.0;
}

struct Args {
  std::string mode = "threaded";
  int joints = 3;
  std::uint64_t seed = 1;
  int episodes = 30;
  double hz = 20.0;
  std::int64_t rollouts = 50;
  int bins = 0;
  std::int64_t max_cells = 0;
  int depth = -1;
  int new_cells = -1;  // -1: the preset's
  std::string preset = "many-features";
  bool clamp = false;      // --out-of-bounds clamp
  int root_min = -1;       // --root-min-rollouts N (default: the preset's)
  int trace = -1;          // --trace E: the episode whose steps are traced (lockstep only)
  int ahead = -1;          // --plan-ahead 0|1 (threaded only; default: the preset's)
  double novelty = -1.0;   // --novelty N: explore variancenovelty with n = N (default: preset's)
  double variance = -1.0;  // --variance V: explore variancenovelty with v = V (default: preset's)
};

double to_double(const std::string& flag, const std::string& v, double lo, double hi) {
  std::size_t used = 0;
  double x = 0.0;
  try {
    x = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size() || !(x >= lo && x <= hi)) {
    throw std::invalid_argument(flag + " is " + v + ", expected a number in [" +
                                std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return x;
}

long long to_int(const std::string& flag, const std::string& v, long long lo, long long hi) {
  std::size_t used = 0;
  long long x = 0;
  try {
    x = std::stoll(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size() || x < lo || x > hi) {
    throw std::invalid_argument(flag + " is " + v + ", expected an integer in [" +
                                std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return x;
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) {
      throw std::invalid_argument(flag + " needs a value");
    }
    const std::string v = argv[++i];
    if (flag == "--mode") {
      if (v != "threaded" && v != "lockstep" && v != "heuristic") {
        throw std::invalid_argument("--mode is " + v +
                                    ", expected threaded, lockstep or heuristic");
      }
      a.mode = v;
    } else if (flag == "--joints") {
      a.joints = static_cast<int>(to_int(flag, v, 1, features::Arm::kMaxJoints));
    } else if (flag == "--seed") {
      a.seed = static_cast<std::uint64_t>(to_int(flag, v, 0, 1LL << 62));
    } else if (flag == "--episodes") {
      a.episodes = static_cast<int>(to_int(flag, v, 1, 100000));
    } else if (flag == "--hz") {
      a.hz = static_cast<double>(to_int(flag, v, 1, 1000));
    } else if (flag == "--rollouts") {
      a.rollouts = to_int(flag, v, 1, 1000000);
    } else if (flag == "--bins") {
      a.bins = static_cast<int>(to_int(flag, v, 2, 1000));
    } else if (flag == "--max-cells") {
      a.max_cells = to_int(flag, v, 0, 1LL << 40);
    } else if (flag == "--preset") {
      if (v != "paper" && v != "many-features") {
        throw std::invalid_argument("--preset is " + v + ", expected paper or many-features");
      }
      a.preset = v;
    } else if (flag == "--new-cells") {
      a.new_cells = static_cast<int>(to_int(flag, v, 0, 1000000));
    } else if (flag == "--out-of-bounds") {
      if (v != "selfloop" && v != "clamp") {
        throw std::invalid_argument("--out-of-bounds is " + v + ", expected selfloop or clamp");
      }
      a.clamp = v == "clamp";
    } else if (flag == "--depth") {
      a.depth = static_cast<int>(to_int(flag, v, 1, 10000));
    } else if (flag == "--root-min-rollouts") {
      a.root_min = static_cast<int>(to_int(flag, v, 0, 1000000));
    } else if (flag == "--plan-ahead") {
      a.ahead = static_cast<int>(to_int(flag, v, 0, 1));
    } else if (flag == "--novelty") {
      a.novelty = to_double(flag, v, 0.0, 1000.0);
    } else if (flag == "--variance") {
      a.variance = to_double(flag, v, 0.0, 1000.0);
    } else if (flag == "--trace") {
      a.trace = static_cast<int>(to_int(flag, v, 0, 99999));
    } else {
      throw std::invalid_argument("unknown flag " + flag);
    }
  }
  if (a.trace >= 0 && a.mode != "lockstep") {
    throw std::invalid_argument("--trace needs --mode lockstep (a reproducible run), not --mode " +
                                a.mode);
  }
  return a;
}

// --trace: what the sequential agent believed at each step. Every episode gets a "terminal"
// line: its steps, the steps where the model gave termination a probability above 0 though the
// real step did not end the episode (hoped terminals), those of a probability of at least 0.5
// (false terminals), the largest such probability, and the closest miss: the tip's least distance
// to the target after a step that did not end the episode (the goal radius is Arm::kGoalRadius).
// The traced episode gets a "step" line per step: the tip's distance to the target, the planner's
// largest value at the state, the model's probability of termination for the action taken, and
// whether the step ended the episode. The model and the planner are read after the step and before
// the agent learns from it.
template <class Agent>
struct Tracer {
  const Args& args;
  const features::Arm& env;
  const Agent& agent;
  int episode = -1;  // learn() runs one episode per run_episodes() call: counted here
  int hoped_terminals = 0;
  int false_terminals = 0;
  double worst = 0.0;
  double closest = 0.0;

  void on_episode_start(int /*trial*/, int /*episode*/) {
    ++episode;
    hoped_terminals = 0;
    false_terminals = 0;
    worst = 0.0;
    closest = std::numeric_limits<double>::infinity();
  }

  void on_step(const rtmba::StepRecord& r) {
    const double p = agent.model().predict(r.state, r.action).termination;
    if (!r.terminal) {
      closest = std::min(closest, env.distance(r.next_state));
      hoped_terminals += p > 0.0 ? 1 : 0;
      false_terminals += p >= 0.5 ? 1 : 0;
      worst = std::max(worst, p);
    }
    if (episode == args.trace) {
      const std::vector<double> v = agent.planner().values(r.state);
      std::printf("step\t%d\t%d\t%.4f\t%.2f\t%.3f\t%d\n", episode, r.step + 1,
                  env.distance(r.state), *std::max_element(v.begin(), v.end()), p,
                  r.terminal ? 1 : 0);
    }
  }

  void on_episode_end(const rtmba::EpisodeRecord& r) const {
    std::printf("terminal\t%d\t%d\t%d\t%d\t%.3f\t%.4f\n", episode, r.steps, hoped_terminals,
                false_terminals, worst, closest);
  }
};

// Threaded runs: after every episode an "approach" line on stderr (stdout stays the table):
// the episode, its steps, the tip's closest distance to the target, its distance at the end,
// and the steps that left the state unchanged (the arm pressed against its joint limits).
struct Approach {
  const features::Arm& env;
  int episode = -1;
  double closest = 0.0;
  double last = 0.0;
  int still = 0;

  void on_episode_start(int /*trial*/, int /*episode*/) {
    ++episode;
    closest = std::numeric_limits<double>::infinity();
    still = 0;
  }

  void on_step(const rtmba::StepRecord& r) {
    last = env.distance(r.next_state);
    closest = std::min(closest, last);
    still += r.next_state == r.state ? 1 : 0;
  }

  void on_episode_end(const rtmba::EpisodeRecord& r) const {
    std::fprintf(stderr, "approach\t%d\t%d\t%.4f\t%.4f\t%d\n", episode, r.steps, closest, last,
                 still);
  }
};

void line(const Args& a, int episode, int steps, bool goal, double cells, double rollouts) {
  std::printf("%s\t%d\t%llu\t%d\t%d\t%d\t%.0f\t%.1f\t%.0f\n", a.mode.c_str(), a.joints,
              static_cast<unsigned long long>(a.seed), episode, steps, goal ? 1 : 0, cells,
              status_mb("VmRSS"), rollouts);
  std::fflush(stdout);
}

template <class Agent, class Clock, class Observer = rtmba::NoObserver>
void learn(const Args& a, features::Arm& env, Agent& agent, Clock clock, Observer&& observer = {}) {
  for (int e = 0; e < a.episodes; ++e) {
    rtmba::RunnerConfig rc;
    rc.episodes = 1;
    rc.seed_agent = false;
    const auto rec = rtmba::run_episodes(env, agent, rc, observer, clock);
    const auto& st = rec.front().agent_stats;
    const auto it = st.find("planner.table_cells");
    const auto ro = st.find("planner.rollouts");
    line(a, e, rec.front().steps, rec.front().terminal, it != st.end() ? it->second : -1.0,
         ro != st.end() ? ro->second : -1.0);
  }
}

// The threaded agent runs on the RealTime clock at a.hz with the approach lines, the sequential
// one in lockstep (with the trace when asked).
template <class Agent>
void run_agent(const Args& a, features::Arm& env, Agent& agent) {
  if constexpr (requires { agent.stop(); }) {
    learn(a, env, agent, rtmba::RealTime(a.hz), Approach{env});
    agent.stop();
  } else if (a.trace >= 0) {
    learn(a, env, agent, rtmba::Lockstep{}, Tracer<Agent>{a, env, agent});
  } else {
    learn(a, env, agent, rtmba::Lockstep{});
  }
}

int run(const Args& a) {
  features::Arm env(features::ArmConfig{.joints = a.joints, .seed = a.seed});
  const int nf = 2 * a.joints;
  const int bins = a.bins > 0 ? a.bins : rtmba::default_grid_bins(nf);
  std::printf(
      "# preset=%s mode=%s joints=%d features=%d actions=%d bins=%d seed=%llu hz=%g "
      "rollouts=%lld max_cells=%lld new_cells=%d out_of_bounds=%s root_min_rollouts=%d "
      "plan_ahead=%d novelty=%g variance=%g\n",
      a.preset.c_str(), a.mode.c_str(), a.joints, nf, env.num_actions(), bins,
      static_cast<unsigned long long>(a.seed), a.hz, static_cast<long long>(a.rollouts),
      static_cast<long long>(a.max_cells), a.new_cells, a.clamp ? "clamp" : "selfloop", a.root_min,
      a.ahead, a.novelty, a.variance);
  if (a.mode == "heuristic") {
    for (int e = 0; e < a.episodes; ++e) {
      env.reset();
      int steps = 0;
      while (!env.terminal() && steps < env.max_steps()) {
        env.apply(env.heuristic(env.sensation()));
        ++steps;
      }
      line(a, e, steps, env.terminal(), 0.0, 0.0);
    }
  } else {
    const rtmba::TaskDescription task =
        rtmba::describe_task(env, rtmba::StateSpace::uniform(env.bounds(), bins));
    rtmba::TexploreOptions o = a.preset == "paper" ? rtmba::TexploreOptions::paper()
                                                   : rtmba::TexploreOptions::many_features();
    o.seed = a.seed;
    o.seconds_per_step = 1.0 / a.hz;
    o.uct.max_cells = a.max_cells;
    if (a.depth > 0) {
      o.uct.max_depth = a.depth;
    }
    if (a.new_cells >= 0) {
      o.uct.max_new_cells = a.new_cells;
    }
    if (a.root_min >= 0) {
      o.uct.root_min_rollouts = a.root_min;
    }
    if (a.ahead >= 0) {
      o.plan_ahead = a.ahead == 1;
    }
    if (a.clamp) {
      o.uct.out_of_bounds = rtmba::OutOfBounds::kClamp;
    }
    if (a.novelty >= 0.0) {
      o.novelty_bonus = a.novelty;
    }
    if (a.variance >= 0.0) {
      o.variance_bonus = a.variance;
    }
    if (a.novelty >= 0.0 || a.variance >= 0.0) {
      o.explore = rtmba::ExploreMode::kVarianceNovelty;
    }
    if (rtmba::needs_exploration_model(o) && a.mode == "threaded") {
      auto agent = rtmba::make_exploring_texplore_threaded(task, o);
      run_agent(a, env, agent);
    } else if (rtmba::needs_exploration_model(o)) {
      auto agent = rtmba::make_exploring_texplore_sequential(
          task, o, rtmba::Budget::iterations_only(a.rollouts));
      run_agent(a, env, agent);
    } else if (a.mode == "threaded") {
      auto agent = rtmba::make_texplore_threaded(task, o);
      run_agent(a, env, agent);
    } else {
      auto agent =
          rtmba::make_texplore_sequential(task, o, rtmba::Budget::iterations_only(a.rollouts));
      run_agent(a, env, agent);
    }
  }
  std::printf("# peak_rss_mb\t%.1f\n", status_mb("VmHWM"));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(parse(argc, argv));
  } catch (const std::exception& e) {
    std::cerr << "arm_study: " << e.what() << "\n";
    return 2;
  }
}
