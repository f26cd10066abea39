// SPDX-License-Identifier: MIT
//
// rtmba-car-study: what limits learning on the random-velocities car task
// (research/docs/car_study.md#what-limits-learning). Six measurements, each printing a markdown
// table (or one row of it):
//
//   model     the TEXPLORE random forest (the CLI's texplore settings) trained on the first N of a
//             fixed set of car transitions, scored on held-out transitions: the fraction of next
//             velocities within 0.1 m/s and of rewards within 1, and the mean absolute errors;
//   planning  UCT (the agent's settings) with rollouts per step and depth varied, planning with a
//             fixed model (the true dynamics, or the forest trained on N transitions): the return
//             on the episodes rtmba run plays as a multiple of the optimum's cost, and the value
//             error at the visited states against the optimum's value-to-go;
//   grid      the same with the planning grid varied (velocity bin width, or N bins per feature);
//   curve     planning's own learning curve: cost / optimum's per window of episodes, the fixed
//             model's planner carrying its values over (--ucb-constant, --q-init: UCT's settings);
//   learn     the same for the learning agent (the sequential TEXPLORE agent, learned or known
//             reward);
//   bound     the return bound UCT's --initial-values bound starts unvisited cells at, against
//             the optimum's value-to-go along the optimum's own trajectory, by kind of episode
//             (with lag, the brake's position observed: the benchmark's car).
//   values    a learned agent from a run checkpoint (rtmba run --save, or a sweep's trial
//             checkpoint; a threaded texplore run of carrandom with --known-reward), its model
//             and a copy of its values fixed and kept: UCT plans R rollouts per step from the
//             car's state for each --root-tries given, on episodes beside the PID's, RTMBA / PID
//             by kind of episode (research/docs/car_study.md#stale-values-at-the-root).
//
// Everything is sequential with iteration budgets and fixed seeds: the same command prints the
// same table.

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/agent/pid_controller.hpp>
#include <rtmba/agent/texplore.hpp>
#include <rtmba/env/car_velocity.hpp>
#include <rtmba/model/known_reward.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>

#include "cli/run_checkpoint.hpp"
#include <rtmba_research/car_optimum.hpp>

namespace {

using rtmba::Action;
using rtmba::CarVelocity;
using rtmba::CarVelocityConfig;
using rtmba::Experience;
using rtmba::State;

// ---- the true dynamics as a model ---------------------------------------------------------------

// The lag-free car's own dynamics as a Model: sample() is CarVelocity::apply() from the queried
// state (set_state(): the true pedals at their targets, which is the whole state without lag), so
// a planner using it has no model error. Learns nothing.
class TrueCarModel {
 public:
  explicit TrueCarModel(const CarVelocityConfig& cfg) : proto_(cfg) {}

  bool update(std::span<const Experience> /*batch*/) { return false; }

  [[nodiscard]] rtmba::Outcome sample(const State& s, Action a, rtmba::Rng& /*rng*/) const {
    CarVelocity sim = proto_;
    sim.set_state(clamped(s));
    rtmba::Outcome o;
    o.reward = sim.apply(a);
    o.next = sim.sensation();
    return o;
  }

  [[nodiscard]] rtmba::Prediction predict(const State& s, Action a) const {
    rtmba::Rng unused = rtmba::make_rng(0);
    const rtmba::Outcome o = sample(s, a, unused);
    rtmba::Prediction p;
    p.outcomes.push_back(rtmba::Transition{o.next, 1.0});
    p.reward = o.reward;
    p.confidence = 1.0;
    p.known = true;
    return p;
  }

  [[nodiscard]] rtmba::Stats stats() const { return {}; }

 private:
  // A query may lie a little outside the bounds (a cell centre of a grid wider than them).
  [[nodiscard]] State clamped(const State& s) const {
    const rtmba::FeatureBounds b = proto_.bounds();
    State c = s;
    for (int i = 0; i < 4; ++i) {
      c[i] = std::clamp(c[i], b.min[i], b.max[i]);
    }
    return c;
  }

  CarVelocity proto_;
};

static_assert(rtmba::Model<TrueCarModel>);

// ---- data ---------------------------------------------------------------------------------------

// carrandom; `position`: the brake's position observed as a fifth feature.
CarVelocityConfig car_config(bool lag, std::uint64_t env_seed, bool position = false) {
  CarVelocityConfig c;
  c.task = rtmba::CarTask::kRandom;
  c.brake_lag = lag;
  c.observe_brake_position = position;
  c.seed = env_seed;
  return c;
}

// `count` transitions of carrandom episodes driven by the PID with, at each step, probability
// `explore` of a uniformly random action instead (so the data covers the pedal levels the PID
// never holds).
std::vector<Experience> collect(
    bool lag, std::uint64_t seed, std::size_t count, double explore, bool position = false) {
  CarVelocity env(car_config(lag, seed, position));
  rtmba::PidController pid({}, env.config().control_hz);
  rtmba::Rng rng = rtmba::make_rng(seed, 7);
  std::vector<Experience> out;
  out.reserve(count);
  while (out.size() < count) {
    env.reset();
    State s = env.sensation();
    Action a = pid.first_action(s);
    for (int t = 0; t < env.max_steps() && out.size() < count; ++t) {
      if (rtmba::bernoulli(rng, explore)) {
        a = static_cast<Action>(rtmba::uniform_index(rng, CarVelocity::kNumActions));
      }
      Experience e;
      e.state = s;
      e.action = a;
      e.reward = env.apply(a);
      e.next = env.sensation();
      e.terminal = false;
      s = e.next;
      out.push_back(e);
      a = pid.next_action(e.reward, s);
    }
  }
  return out;
}

std::string fixed(double x, int digits) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << x;
  return os.str();
}

// A comma-separated list of numbers, each in [lo, hi].
std::vector<double> parse_list(const std::string& list, double lo, double hi, const char* what) {
  std::vector<double> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !(v >= lo && v <= hi)) {
      throw std::invalid_argument(std::string(what) + ": '" + item + "' is not a number in [" +
                                  fixed(lo, 3) + ", " + fixed(hi, 0) + "]");
    }
    out.push_back(v);
  }
  if (out.empty()) {
    throw std::invalid_argument(std::string(what) + ": empty list, expected at least one number");
  }
  return out;
}

std::vector<std::size_t> parse_sizes(const std::string& list, const char* what) {
  std::vector<std::size_t> out;
  for (const double v : parse_list(list, 1.0, 1e7, what)) {
    out.push_back(static_cast<std::size_t>(v));
  }
  return out;
}

rtmba::TexploreOptions texplore_defaults(std::uint64_t seed) {
  rtmba::TexploreOptions o;  // the CLI's texplore defaults (--nmodels 5, --lambda 0.1, ...)
  o.seed = rtmba::trial_seeds(seed, 0).agent;
  return o;
}

// ---- (a) model accuracy -------------------------------------------------------------------------

struct Accuracy {
  double v_within = 0.0;  // fraction of |predicted - true next velocity| <= 0.1 m/s
  double r_within = 0.0;  // fraction of |predicted - true reward| <= 1
  double v_mae = 0.0;
  double r_mae = 0.0;
  double v_sample_within = 0.0;  // the same for one sample (what a rollout draws)
  double v_centre_within = 0.0;  // queried at the planning cell's centre, change added (UCT)
  double r_centre_within = 0.0;
};

template <class M>
Accuracy score(const M& model,
               const std::vector<Experience>& test,
               const rtmba::StateSpace& grid,
               std::uint64_t seed) {
  Accuracy acc;
  rtmba::Rng rng = rtmba::make_rng(seed, 11);
  for (const Experience& e : test) {
    const rtmba::Prediction p = model.predict(e.state, e.action);
    double v = 0.0;
    for (const rtmba::Transition& t : p.outcomes) {
      v += t.probability * t.next[1];
    }
    const double dv = std::abs(v - e.next[1]);
    const double dr = std::abs(p.reward - e.reward);
    acc.v_within += dv <= 0.1 ? 1.0 : 0.0;
    acc.r_within += dr <= 1.0 ? 1.0 : 0.0;
    acc.v_mae += dv;
    acc.r_mae += dr;
    const rtmba::Outcome o = model.sample(e.state, e.action, rng);
    acc.v_sample_within += std::abs(o.next[1] - e.next[1]) <= 0.1 ? 1.0 : 0.0;
    const State c = grid.center(grid.index(e.state));
    const rtmba::Prediction pc = model.predict(c, e.action);
    double vc = 0.0;
    for (const rtmba::Transition& t : pc.outcomes) {
      vc += t.probability * t.next[1];
    }
    acc.v_centre_within += std::abs(e.state[1] + (vc - c[1]) - e.next[1]) <= 0.1 ? 1.0 : 0.0;
    acc.r_centre_within += std::abs(pc.reward - e.reward) <= 1.0 ? 1.0 : 0.0;
  }
  const auto n = static_cast<double>(test.size());
  acc.v_within /= n;
  acc.r_within /= n;
  acc.v_mae /= n;
  acc.r_mae /= n;
  acc.v_sample_within /= n;
  acc.v_centre_within /= n;
  acc.r_centre_within /= n;
  return acc;
}

int run_model(std::uint64_t seed,
              const std::string& sizes_list,
              std::size_t test_size,
              double explore) {
  const std::vector<std::size_t> sizes = parse_sizes(sizes_list, "--sizes");
  const std::size_t most = *std::max_element(sizes.begin(), sizes.end());
  std::cout << "| lag | experiences | next v within 0.1 m/s | reward within 1 | mean abs error v "
               "(m/s) | mean abs error reward | one sample's v within 0.1 | at the cell centre: v "
               "within 0.1 | at the cell centre: reward within 1 | update s |\n"
               "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";

  struct Variant {
    bool lag;
    bool position;  // --brake-position
    const char* name;
  };

  for (const Variant& var : {Variant{false, false, "no lag"}, Variant{true, false, "lag"},
                             Variant{true, true, "lag, brake position observed"}}) {
    const bool lag = var.lag;
    const std::vector<Experience> train =
        collect(lag, rtmba::derive_seed(seed, 1), most, explore, var.position);
    const std::vector<Experience> test =
        collect(lag, rtmba::derive_seed(seed, 2), test_size, explore, var.position);
    const CarVelocity env(car_config(lag, seed, var.position));
    const rtmba::TaskDescription task = rtmba::describe_task(env);
    rtmba::RandomForest model = rtmba::make_texplore_model(task, texplore_defaults(seed));
    std::size_t learned = 0;
    for (const std::size_t n : sizes) {
      const auto t0 = std::chrono::steady_clock::now();
      // The agent learns one batch per step; the study grows the model in the batches between
      // the sizes (its trees are rebuilt where contradicted, as the agent's are).
      if (n > learned) {
        model.update(std::span<const Experience>(train.data() + learned, n - learned));
        learned = n;
      }
      const double secs =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const Accuracy a = score(model, test, task.grid, seed);
      std::cout << "| " << var.name << " | " << n << " | " << fixed(100 * a.v_within, 1) << " % | "
                << fixed(100 * a.r_within, 1) << " % | " << fixed(a.v_mae, 4) << " | "
                << fixed(a.r_mae, 3) << " | " << fixed(100 * a.v_sample_within, 1) << " % | "
                << fixed(100 * a.v_centre_within, 1) << " % | " << fixed(100 * a.r_centre_within, 1)
                << " % | " << fixed(secs, 2) << " |\n";
    }
  }
  return 0;
}

// ---- (b), (c) planning with a fixed model -------------------------------------------------------

struct EpisodeResult {
  double ret = 0.0;
  double optimum = 0.0;
  double value_error = 0.0;      // sum of V_UCT - V* over the probed states
  double value_abs_error = 0.0;  // sum of |V_UCT - V*|
  double value_scale = 0.0;      // sum of |V*|
  int probes = 0;
};

// The discounted return of the optimum's actions from `env`'s state over `steps` steps.
double optimum_value(const CarVelocity& env, int steps, double gamma, double cell) {
  rtmba::research::CarOptimumConfig oc;
  oc.velocity_cell = cell;
  const rtmba::research::CarOptimum best = rtmba::research::solve_car_optimum(env, steps, oc);
  CarVelocity sim = env;
  double v = 0.0;
  double g = 1.0;
  for (const Action a : best.actions) {
    v += g * sim.apply(a);
    g *= gamma;
  }
  return v;
}

// The episodes from `starts`, one after another, with one UCT (the agent's settings, `depth`)
// planning `rollouts` per step on `model`: its values carry over from step to step and from
// episode to episode, as the agent's do. Every `probe_every` steps (0: never) the planner's value
// max_a Q(s, .) after planning is compared with the optimum's discounted value from s.
template <class M>
std::vector<EpisodeResult> play(const std::vector<CarVelocity>& starts,
                                std::shared_ptr<const M> model,
                                const rtmba::StateSpace& grid,
                                int rollouts,
                                int depth,
                                std::uint64_t seed,
                                int probe_every,
                                double value_cell,
                                std::optional<double> ucb_constant,
                                double q_init) {
  const rtmba::TexploreOptions opts = texplore_defaults(seed);
  const rtmba::TaskDescription task = rtmba::describe_task(starts.front(), grid);
  rtmba::UCTConfig uc;
  uc.gamma = opts.uct.gamma;
  uc.lambda = opts.uct.lambda;
  uc.max_depth = depth;
  uc.ucb_constant = ucb_constant;
  uc.q_init_lo = q_init;
  uc.q_init_hi = q_init + 0.01;
  uc.seed = rtmba::derive_seed(opts.seed, rtmba::kPlannerSeedStream);
  rtmba::UCT<M> uct(task.grid, task.num_actions, task.rewards, uc);
  uct.set_model(std::move(model));
  rtmba::Rng rng = rtmba::make_rng(rtmba::derive_seed(opts.seed, rtmba::kAgentSeedStream));
  std::vector<EpisodeResult> results;
  for (const CarVelocity& start : starts) {
    CarVelocity env = start;
    EpisodeResult out;
    const int steps = env.max_steps();
    for (int t = 0; t < steps; ++t) {
      const State s = env.sensation();
      uct.plan(s, rtmba::Budget::iterations_only(rollouts), rng);
      if (probe_every > 0 && t % probe_every == 0) {
        const std::vector<double> q = uct.values(s);
        const double v = *std::max_element(q.begin(), q.end());
        const double star = optimum_value(env, steps, uc.gamma, value_cell);
        out.value_error += v - star;
        out.value_abs_error += std::abs(v - star);
        out.value_scale += std::abs(star);
        ++out.probes;
      }
      out.ret += env.apply(uct.select_action(s, rng));
    }
    out.optimum = rtmba::research::solve_car_optimum(start, steps).episode_return;
    results.push_back(out);
  }
  return results;
}

struct PlanOptions {
  std::uint64_t seed = 1;
  int episodes = 4;
  std::string model = "true";
  std::size_t experiences = 10000;
  double explore = 0.3;
  int probe_every = 20;
  double value_cell = 0.01;
  std::optional<double> ucb_constant;  // unset: UCT's derived 2 * span / (1 - gamma)
  double q_init = 0.0;                 // Q starts in [q_init, q_init + 0.01)
};

// play() with the model opt.model names (the forest trained on opt.experiences transitions of
// the PID with random actions, without lag).
std::vector<EpisodeResult> play_model(const PlanOptions& opt,
                                      const std::vector<CarVelocity>& starts,
                                      const rtmba::StateSpace& grid,
                                      int rollouts,
                                      int depth) {
  if (opt.model == "true") {
    const auto model = std::make_shared<const TrueCarModel>(starts.front().config());
    return play<TrueCarModel>(starts, model, grid, rollouts, depth, opt.seed, opt.probe_every,
                              opt.value_cell, opt.ucb_constant, opt.q_init);
  }
  const std::vector<Experience> train =
      collect(false, rtmba::derive_seed(opt.seed, 1), opt.experiences, opt.explore);
  rtmba::RandomForest forest =
      rtmba::make_texplore_model(rtmba::describe_task(starts.front()), texplore_defaults(opt.seed));
  forest.update(train);
  using Known = rtmba::KnownReward<rtmba::RandomForest>;
  rtmba::RewardFunction reward;
  if (opt.model == "forest-known") {
    reward = [](const State& s, Action /*a*/) { return CarVelocity::reward_of(s); };
  }
  const auto model = std::make_shared<const Known>(std::move(forest), reward);
  return play<Known>(starts, model, grid, rollouts, depth, opt.seed, opt.probe_every,
                     opt.value_cell, opt.ucb_constant, opt.q_init);
}

// ", UCB constant C" and ", initial Q V" when they differ from the agent's.
std::string planner_label(const PlanOptions& opt) {
  std::string label;
  if (opt.ucb_constant) {
    label += ", UCB constant " + fixed(*opt.ucb_constant, 0);
  }
  if (opt.q_init != 0.0) {
    label += ", initial Q " + fixed(opt.q_init, 0);
  }
  return label;
}

std::string model_label(const PlanOptions& opt) {
  return (opt.model == "true"
              ? std::string("true dynamics")
              : opt.model + " (" + std::to_string(opt.experiences) + " experiences)") +
         planner_label(opt);
}

// Runs `play` on the first `episodes` episodes of rtmba run --env carrandom --seed S, for the
// model named by opt.model, and prints one table row.
void plan_row(const PlanOptions& opt,
              const std::string& label,
              const rtmba::StateSpace& grid,
              int rollouts,
              int depth) {
  const CarVelocityConfig cc = car_config(false, rtmba::trial_seeds(opt.seed, 0).env);
  const std::vector<CarVelocity> starts = rtmba::research::car_episode_starts(cc, opt.episodes);
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<EpisodeResult> results = play_model(opt, starts, grid, rollouts, depth);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // All episodes, and the second half (the planner's values warmed up by the first).
  const auto sum = [&](std::size_t from) {
    EpisodeResult total;
    for (std::size_t i = from; i < results.size(); ++i) {
      const EpisodeResult& r = results[i];
      total.ret += r.ret;
      total.optimum += r.optimum;
      total.value_error += r.value_error;
      total.value_abs_error += r.value_abs_error;
      total.value_scale += r.value_scale;
      total.probes += r.probes;
    }
    return total;
  };
  const EpisodeResult total = sum(0);
  const EpisodeResult late = sum(results.size() / 2);
  const double n = opt.episodes;
  std::cout << "| " << label << " | " << rollouts << " | " << depth << " | "
            << fixed(total.ret / n, 1) << " | " << fixed(total.optimum / n, 1) << " | "
            << fixed(total.ret / total.optimum, 2) << " | " << fixed(late.ret / late.optimum, 2)
            << " | ";
  if (total.probes > 0) {
    std::cout << fixed(total.value_error / total.probes, 1) << " | "
              << fixed(total.value_abs_error / total.probes, 1) << " | "
              << fixed(100.0 * total.value_abs_error / std::max(total.value_scale, 1e-9), 0)
              << " % | " << fixed(late.value_abs_error / std::max(late.probes, 1), 1) << " | ";
  } else {
    std::cout << "- | - | - | - | ";
  }
  std::cout << fixed(secs, 1) << " |\n";
  std::cout.flush();
}

void plan_header(const std::string& first) {
  std::cout << "| " << first
            << " | rollouts per step | depth | mean return | optimum | cost / optimum's | "
               "second half: cost / optimum's | mean value error V - V* | mean abs value error | "
               "abs error / abs V* | second half: mean abs value error | s |\n"
               "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
}

std::vector<int> parse_ints(const std::string& list, const char* what) {
  std::vector<int> out;
  for (const std::size_t v : parse_sizes(list, what)) {
    out.push_back(static_cast<int>(v));
  }
  return out;
}

int run_planning(const PlanOptions& opt, const std::string& rollouts, const std::string& depths) {
  const CarVelocity env(car_config(false, 1));
  plan_header("model");
  const std::string label = model_label(opt);
  for (const int d : parse_ints(depths, "--depths")) {
    for (const int r : parse_ints(rollouts, "--rollouts")) {
      plan_row(opt, label, env.state_space(), r, d);
    }
  }
  return 0;
}

// The car's grid with the current velocity's bin `width` (the default 0.1 m/s); the target's
// 0.5 m/s and the pedal levels unchanged.
rtmba::StateSpace car_grid(double width) {
  const CarVelocity env(car_config(false, 1));
  std::vector<rtmba::Axis> axes;
  const rtmba::StateSpace base = env.state_space();
  axes.reserve(4);
  for (int i = 0; i < 4; ++i) {
    axes.push_back(base.axis(i));
  }
  const int bins = static_cast<int>(std::lround(CarVelocity::kMaxVelocity / width)) + 1;
  axes[1] = rtmba::Axis{-width / 2.0, CarVelocity::kMaxVelocity + width / 2.0, bins};
  return rtmba::StateSpace(axes);
}

int run_grid(const PlanOptions& opt,
             const std::string& widths,
             const std::string& nstates,
             int rollouts,
             int depth) {
  plan_header("grid");
  for (const double w : parse_list(widths, 1e-3, CarVelocity::kMaxVelocity, "--widths")) {
    std::ostringstream label;
    label << "car grid, velocity bin " << w << " m/s";
    plan_row(opt, label.str(), car_grid(w), rollouts, depth);
  }
  const CarVelocity env(car_config(false, 1));
  for (const int n : parse_ints(nstates, "--nstates")) {
    plan_row(opt, "--nstates " + std::to_string(n), rtmba::StateSpace::uniform(env.bounds(), n),
             rollouts, depth);
  }
  return 0;
}

// The learning curve of planning alone: per window of `window` episodes, the cost as a multiple
// of the optimum's, the planner's values carrying over (the model is fixed).
int run_curve(const PlanOptions& opt, int rollouts, int depth, int window) {
  const CarVelocityConfig cc = car_config(false, rtmba::trial_seeds(opt.seed, 0).env);
  const std::vector<CarVelocity> starts = rtmba::research::car_episode_starts(cc, opt.episodes);
  const CarVelocity env(cc);
  const std::vector<EpisodeResult> results =
      play_model(opt, starts, env.state_space(), rollouts, depth);
  std::cout << "| " << model_label(opt) << ", " << rollouts << " rollouts, depth " << depth;
  for (std::size_t w = 0; w < results.size(); w += static_cast<std::size_t>(window)) {
    double ret = 0.0;
    double best = 0.0;
    for (std::size_t i = w; i < std::min(results.size(), w + static_cast<std::size_t>(window));
         ++i) {
      ret += results[i].ret;
      best += results[i].optimum;
    }
    std::cout << " | " << fixed(ret / best, 2);
  }
  std::cout << " |\n";
  return 0;
}

// The learning agent itself: the sequential TEXPLORE agent (the forest learning from every step,
// UCT planning `rollouts` per step at `depth`, the exploration constant and initial values of
// `opt`) on the episodes rtmba run --env carrandom --seed S plays, seed experiences first; per
// window of `window` episodes the cost as a multiple of the optimum's.
int run_learn(const PlanOptions& opt, int rollouts, int depth, int window, bool known) {
  const CarVelocityConfig cc = car_config(false, rtmba::trial_seeds(opt.seed, 0).env);
  CarVelocity env(cc);
  const rtmba::TaskDescription task = rtmba::describe_task(env);
  const rtmba::TexploreOptions opts = texplore_defaults(opt.seed);
  using Known = rtmba::KnownReward<rtmba::RandomForest>;
  rtmba::RewardFunction reward;
  if (known) {
    reward = [](const State& s, Action /*a*/) { return CarVelocity::reward_of(s); };
  }
  rtmba::UCTConfig uc;
  uc.gamma = opts.uct.gamma;
  uc.lambda = opts.uct.lambda;
  uc.max_depth = depth;
  uc.ucb_constant = opt.ucb_constant;
  uc.q_init_lo = opt.q_init;
  uc.q_init_hi = opt.q_init + 0.01;
  uc.seed = rtmba::derive_seed(opts.seed, rtmba::kPlannerSeedStream);
  auto agent =
      rtmba::assemble_sequential(Known(rtmba::make_texplore_model(task, opts), reward),
                                 rtmba::UCT<Known>(task.grid, task.num_actions, task.rewards, uc),
                                 task, opts.seed, rtmba::Budget::iterations_only(rollouts));
  const std::vector<CarVelocity> starts = rtmba::research::car_episode_starts(cc, opt.episodes);
  agent.seed(env.seed_experiences());
  std::vector<double> returns;
  std::vector<double> optima;
  for (int e = 0; e < opt.episodes; ++e) {
    double ret = 0.0;
    Action a = agent.first_action(env.sensation());
    for (int t = 0; t < env.max_steps(); ++t) {
      const double r = env.apply(a);
      ret += r;
      if (t + 1 < env.max_steps()) {
        a = agent.next_action(r, env.sensation());
      } else {
        agent.last_action(r);
      }
    }
    returns.push_back(ret);
    const CarVelocity& start = starts[static_cast<std::size_t>(e)];
    optima.push_back(rtmba::research::solve_car_optimum(start, start.max_steps()).episode_return);
    env.reset();
  }
  std::cout << "| learning agent, " << (known ? "known" : "learned") << " reward"
            << planner_label(opt) << ", " << rollouts << " rollouts, depth " << depth;
  for (std::size_t w = 0; w < returns.size(); w += static_cast<std::size_t>(window)) {
    double ret = 0.0;
    double best = 0.0;
    for (std::size_t i = w; i < std::min(returns.size(), w + static_cast<std::size_t>(window));
         ++i) {
      ret += returns[i];
      best += optima[i];
    }
    std::cout << " | " << fixed(ret / best, 2);
  }
  std::cout << " |\n";
  return 0;
}

// ---- (d) the return bound against the optimum's values -----------------------------------------

// The kinds of episode the bound is reported by: the target above the start, below it but above
// 0, at 0 (below the start), and at the start.
constexpr std::array<const char*, 4> kEpisodeKinds = {"speed up", "slow down to v* > 0",
                                                      "slow down to 0", "hold"};

// The index in kEpisodeKinds of an episode from `start` to `target`.
std::size_t episode_kind(double start, double target) {
  if (target > start) {
    return 0;
  }
  if (target < start) {
    return target > 0.0 ? 1 : 2;
  }
  return 3;
}

// For the first `episodes` episodes of rtmba run --env carrandom --lag --brake-position --seed S:
// the optimum's action sequence (solve_car_optimum), replayed; at each step of `steps` the
// bound CarVelocity::return_bound(s, gamma) is compared with the discounted return of the
// optimum's remaining actions from s (its value-to-go within the episode, a lower bound of V*).
// One row per kind of episode and step: the states, the mean value-to-go, the mean bound, the
// mean gap (bound - value) and the gap as a fraction of the mean |value|.
int run_bound(std::uint64_t seed, int episodes, const std::string& step_list) {
  std::vector<int> steps;
  for (const double k : parse_list(step_list, 0.0, 199.0, "--steps")) {
    steps.push_back(static_cast<int>(k));
  }
  const double gamma = texplore_defaults(seed).uct.gamma;
  const CarVelocityConfig cc = car_config(true, rtmba::trial_seeds(seed, 0).env, true);
  const std::vector<CarVelocity> starts = rtmba::research::car_episode_starts(cc, episodes);
  // The lag benchmark's optimum cells and beam (benchmarks/paper/fig_car_random.sh): the default
  // cells take minutes per episode with lag.
  rtmba::research::CarOptimumConfig cells;
  cells.velocity_cell = 0.005;
  cells.brake_cell = 0.01;
  cells.brake_velocity_cell = 0.02;
  cells.max_states = 5000;

  struct Sums {
    int states = 0;
    double value = 0.0;
    double bound = 0.0;
  };

  std::vector<std::vector<Sums>> sums(kEpisodeKinds.size(), std::vector<Sums>(steps.size()));
  for (const CarVelocity& start : starts) {
    const int horizon = start.max_steps();
    const rtmba::research::CarOptimum best =
        rtmba::research::solve_car_optimum(start, horizon, cells);
    // The states along the optimum's trajectory and the rewards it collects.
    std::vector<State> states;
    std::vector<double> rewards;
    CarVelocity sim = start;
    for (const Action a : best.actions) {
      states.push_back(sim.sensation());
      rewards.push_back(sim.apply(a));
    }
    std::vector<double> to_go(rewards.size() + 1, 0.0);
    for (std::size_t t = rewards.size(); t-- > 0;) {
      to_go[t] = rewards[t] + gamma * to_go[t + 1];
    }
    const State& s0 = states.front();
    const std::size_t ki = episode_kind(s0[1], s0[0]);
    for (std::size_t j = 0; j < steps.size(); ++j) {
      const auto t = static_cast<std::size_t>(steps[j]);
      if (t >= states.size()) {
        continue;
      }
      Sums& x = sums[ki][j];
      ++x.states;
      x.value += to_go[t];
      x.bound += CarVelocity::return_bound(cc, states[t], gamma);
    }
  }
  std::cout << "| kind of episode | step | states | optimum's value-to-go | bound | bound - value "
               "| gap / abs value |\n|---|---:|---:|---:|---:|---:|---:|\n";
  for (std::size_t i = 0; i < kEpisodeKinds.size(); ++i) {
    for (std::size_t j = 0; j < steps.size(); ++j) {
      const Sums& x = sums[i][j];
      if (x.states == 0) {
        continue;
      }
      const double v = x.value / x.states;
      const double b = x.bound / x.states;
      std::cout << "| " << kEpisodeKinds[i] << " | " << steps[j] << " | " << x.states << " | "
                << fixed(v, 1) << " | " << fixed(b, 1) << " | " << fixed(b - v, 1) << " | "
                << (v != 0.0 ? fixed(100.0 * (b - v) / std::abs(v), 0) + " %" : std::string("-"))
                << " |\n";
    }
  }
  return 0;
}

// ---- (e) a learned agent's values, re-planned with and without root tries ----------------------

// CarVelocity's actions by number (its class comment).
constexpr std::array<const char*, CarVelocity::kNumActions> kActionNames = {
    "NOTHING", "THROTTLE_UP", "THROTTLE_DOWN", "BRAKE_UP", "BRAKE_DOWN"};

// The lagged PID's return on each of the first `episodes` episodes of `cc` (rtmba run --agent
// pid: PidConfig{}, the car's rate).
std::vector<double> pid_returns(const CarVelocityConfig& cc, int episodes) {
  CarVelocity env(cc);
  std::vector<double> out;
  for (int e = 0; e < episodes; ++e) {
    env.reset();
    rtmba::PidController pid(rtmba::PidConfig{}, cc.control_hz);
    Action a = pid.first_action(env.sensation());
    double ret = 0.0;
    for (int t = 0; t < env.max_steps(); ++t) {
      const double r = env.apply(a);
      ret += r;
      a = pid.next_action(r, env.sensation());
    }
    out.push_back(ret);
  }
  return out;
}

// A run checkpoint's learned agent: a threaded texplore run of carrandom with --known-reward (the
// lag benchmark's), rebuilt from the run's configuration and loaded. Refuses any other run.
struct LoadedAgent {
  using KM = rtmba::KnownReward<rtmba::RandomForest>;
  CarVelocityConfig car;
  std::shared_ptr<const KM> model;
  std::unique_ptr<rtmba::UCT<KM>> planner;
  std::int64_t episodes = 0;
};

LoadedAgent load_agent(const std::string& path) {
  const std::vector<std::uint8_t> bytes = rtmba::read_file(path, rtmba::kMaxCheckpointBytes);
  const rtmba::cli::RunCheckpoint c = rtmba::cli::decode(bytes, path);
  const nlohmann::ordered_json& id = c.identity;
  const auto text = [&](const char* key) {
    return id.contains(key) && id.at(key).is_string() ? id.at(key).get<std::string>() : "";
  };
  if (text("agent") != "texplore" || text("env") != "carrandom" ||
      !id.value("known_reward", false) || !id.value("threaded", false)) {
    throw std::invalid_argument(
        path +
        ": a run checkpoint of rtmba run --agent texplore --env "
        "carrandom --known-reward (threaded) is needed; this one is --agent " +
        text("agent") + " --env " + text("env"));
  }
  LoadedAgent out;
  out.episodes = c.episodes;
  out.car.task = rtmba::CarTask::kRandom;
  out.car.brake_lag = id.at("lag").get<bool>();
  out.car.observe_brake_position = id.at("brake_position").get<bool>();
  out.car.observe_brake_velocity = id.at("brake_velocity").get<bool>();
  out.car.control_hz = id.at("hz").get<double>();
  const CarVelocity proto(out.car);
  rtmba::TaskDescription task = rtmba::describe_task(proto);
  rtmba::TexploreOptions o;
  o.uct.gamma = id.at("gamma").get<double>();
  o.uct.lambda = id.at("lambda").get<double>();
  o.uct.max_depth = id.at("max_depth").get<int>();
  o.initial_values = text("initial_values") == "bound" ? rtmba::InitialValues::kReturnBound
                                                       : rtmba::InitialValues::kOptimistic;
  o.uct.query =
      text("uct_query") == "center" ? rtmba::QueryPoint::kCellCenter : rtmba::QueryPoint::kActual;
  if (!id.at("ucb_constant").is_null()) {
    o.uct.ucb_constant = id.at("ucb_constant").get<double>();
  }
  o.forest.num_trees = id.at("nmodels").get<int>();
  o.forest.max_experiences = id.at("max_experiences").get<std::size_t>();
  o.planner_threads = id.at("planner_threads").get<int>();
  o.seed = id.at("settings").at("agent_seed").get<std::uint64_t>();
  const rtmba::RewardFunction reward = [](const State& s, Action /*a*/) {
    return CarVelocity::reward_of(s);
  };
  rtmba::ThreadedConfig tc;
  tc.planner_threads = o.planner_threads;
  auto agent = rtmba::assemble_threaded(
      LoadedAgent::KM(rtmba::make_texplore_model(task, o), reward),
      rtmba::make_texplore_planner<LoadedAgent::KM>(task, o), task, o.seed, tc);
  rtmba::load_checkpoint_bytes(agent, c.agent, path);
  out.model = agent.model();
  out.planner = std::make_unique<rtmba::UCT<LoadedAgent::KM>>(
      agent.inspect_planner([](const rtmba::UCT<LoadedAgent::KM>& p) { return p; }));
  return out;
}

// The checkpoint's agent with its model fixed, re-planning `rollouts` per step (greedy actions)
// on the first `episodes` episodes of carrandom with environment seed `env_seed`, for each root
// tries value (each from the checkpoint's values, carried over the episodes), beside the PID.
int run_values(const std::string& path,
               const std::string& model_from,
               std::uint64_t env_seed,
               int episodes,
               int rollouts,
               const std::string& tries_list,
               int show_episode,
               int show_steps) {
  const LoadedAgent agent = load_agent(path);
  // --model-from: another checkpoint's model under these values (its car must be the same).
  std::shared_ptr<const LoadedAgent::KM> model = agent.model;
  if (!model_from.empty()) {
    const LoadedAgent other = load_agent(model_from);
    const CarVelocityConfig& a = agent.car;
    const CarVelocityConfig& b = other.car;
    if (a.brake_lag != b.brake_lag || a.observe_brake_position != b.observe_brake_position ||
        a.observe_brake_velocity != b.observe_brake_velocity || a.control_hz != b.control_hz) {
      throw std::invalid_argument("--model-from " + model_from + ": another car than " + path +
                                  "'s (lag, observed brake, rate)");
    }
    model = other.model;
  }
  CarVelocityConfig cc = agent.car;
  cc.seed = env_seed;
  const std::vector<double> pid = pid_returns(cc, episodes);
  std::cout
      << "Checkpoint " << path << " (" << agent.episodes << " episodes"
      << (model_from.empty() ? "" : "; the model of " + model_from) << ", " << model->inner().size()
      << " experiences), environment seed " << env_seed << ", " << episodes << " episodes, "
      << rollouts << " rollouts per step:\n\n"
      << "| root tries | RTMBA / PID | speed up | slow down to v* > 0 | slow down to 0 | hold "
         "| RTMBA mean | PID mean | s |\n|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  std::ostringstream shown;  // --show-episode's steps, printed after the table
  for (const double tries : parse_list(tries_list, 0.0, 1e6, "--root-tries")) {
    rtmba::UCTConfig uc = agent.planner->config();
    uc.root_tries = static_cast<int>(tries);
    rtmba::UCT<LoadedAgent::KM> planner(agent.planner->space(), agent.planner->num_actions(),
                                        CarVelocity(cc).reward_range(), uc);
    rtmba::BinaryWriter w;
    agent.planner->save(w);
    rtmba::BinaryReader r(w.data(), path);
    planner.load(r);
    planner.set_model(model);
    CarVelocity env(cc);
    rtmba::Rng rng = rtmba::make_rng(env_seed, 1);
    std::array<double, kEpisodeKinds.size()> rt{};
    std::array<double, kEpisodeKinds.size()> base{};
    const auto t0 = std::chrono::steady_clock::now();
    for (int e = 0; e < episodes; ++e) {
      env.reset();
      const State s0 = env.sensation();
      double ret = 0.0;
      const bool show = e + 1 == show_episode;
      if (show) {
        shown << "\nEpisode " << show_episode << " (" << fixed(s0[1], 0) << " -> "
              << fixed(s0[0], 0) << " m/s), root tries " << uc.root_tries
              << ": the values after planning and the greedy action\n\n| step | velocity | "
                 "throttle target | brake target | brake position | action | Q(NOTHING) | "
                 "Q(THROTTLE_UP) | Q(THROTTLE_DOWN) | Q(BRAKE_UP) | Q(BRAKE_DOWN) |\n"
                 "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
      }
      for (int t = 0; t < env.max_steps(); ++t) {
        const State s = env.sensation();
        planner.plan(s, rtmba::Budget::iterations_only(rollouts), rng);
        const Action a = planner.best_action(s);
        if (show && t < show_steps) {
          shown << "| " << t << " | " << fixed(s[1], 3) << " | " << fixed(s[2], 1) << " | "
                << fixed(s[3], 1) << " | "
                << (cc.observe_brake_position ? fixed(s[4], 3) : std::string("-")) << " | "
                << kActionNames[static_cast<std::size_t>(a)] << " |";
          for (const double q : planner.values(s)) {
            shown << ' ' << fixed(q, 1) << " |";
          }
          shown << '\n';
        }
        ret += env.apply(a);
      }
      const std::size_t k = episode_kind(s0[1], s0[0]);
      rt[k] += ret;
      base[k] += pid[static_cast<std::size_t>(e)];
    }
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    double rt_all = 0.0;
    double pid_all = 0.0;
    std::cout << "| " << uc.root_tries << " | ";
    std::string kinds;
    for (std::size_t k = 0; k < kEpisodeKinds.size(); ++k) {
      rt_all += rt[k];
      pid_all += base[k];
      kinds += (base[k] != 0.0 ? fixed(rt[k] / base[k], 3) : std::string("-")) + " | ";
    }
    std::cout << fixed(rt_all / pid_all, 3) << " | " << kinds << fixed(rt_all / episodes, 1)
              << " | " << fixed(pid_all / episodes, 1) << " | " << fixed(secs, 0) << " |\n"
              << std::flush;
  }
  std::cout << shown.str();
  return 0;
}

int run(int argc, char** argv) {
  CLI::App app{
      "What limits learning on carrandom: model accuracy, planning budget and depth, grid "
      "resolution (research/docs/car_study.md#what-limits-learning); prints markdown tables"};
  app.require_subcommand(1);
  std::uint64_t seed = 1;
  app.add_option("--seed", seed, "experiment seed (episodes: those of rtmba run --seed S)");

  CLI::App* model = app.add_subcommand("model", "forest accuracy on held-out transitions");
  std::string sizes = "100,300,1000,3000,10000";
  std::size_t test_size = 2000;
  double explore = 0.3;
  model->add_option("--sizes", sizes, "training sizes, comma-separated");
  model->add_option("--test", test_size, "held-out transitions")->check(CLI::Range(1, 1000000));
  model->add_option("--explore", explore, "probability of a random action instead of the PID's")
      ->check(CLI::Range(0.0, 1.0));

  PlanOptions popt;
  const auto plan_options = [&](CLI::App* sub) {
    sub->add_option("--episodes", popt.episodes, "episodes (start states)")
        ->check(CLI::Range(1, 1000));
    sub->add_option("--model", popt.model,
                    "true: the car's own dynamics; forest: the random forest trained on "
                    "--experiences transitions; forest-known: the same with the task's reward")
        ->check(CLI::IsMember({"true", "forest", "forest-known"}));
    sub->add_option("--experiences", popt.experiences, "training transitions of the forest")
        ->check(CLI::Range(1, 10000000));
    sub->add_option("--probe-every", popt.probe_every,
                    "compare the value with the optimum's every this many steps (0: never)")
        ->check(CLI::Range(0, 1000));
    sub->add_option("--value-cell", popt.value_cell, "velocity cell of the optimum's value")
        ->check(CLI::Range(1e-5, 1.0));
    sub->add_option("--ucb-constant", popt.ucb_constant,
                    "UCT's exploration constant (default: 2 * reward span / (1 - gamma))")
        ->check(CLI::Range(0.0, 1e9));
    sub->add_option("--q-init", popt.q_init,
                    "UCT's initial values: uniform in [Q, Q + 0.01) (default 0, as the agent's)")
        ->check(CLI::Range(-1e6, 1e6));
  };
  CLI::App* planning = app.add_subcommand("planning", "rollouts per step and depth");
  plan_options(planning);
  std::string rollouts = "10,50,200,1000";
  std::string depths = "20,50,200";
  planning->add_option("--rollouts", rollouts, "rollouts per step, comma-separated");
  planning->add_option("--depths", depths, "UCT depths, comma-separated");

  CLI::App* grid = app.add_subcommand("grid", "the planning grid's resolution");
  plan_options(grid);
  std::string widths = "0.025,0.05,0.1,0.2,0.5";
  std::string nstates = "10,25,50,100";
  int grid_rollouts = 200;
  int grid_depth = 50;
  grid->add_option("--widths", widths, "velocity bin widths (m/s) of the car grid");
  grid->add_option("--nstates", nstates, "uniform grids: bins per feature");
  grid->add_option("--rollouts", grid_rollouts, "rollouts per step")->check(CLI::Range(1, 1000000));
  grid->add_option("--depth", grid_depth, "UCT depth")->check(CLI::Range(0, 100000));
  CLI::App* curve = app.add_subcommand(
      "curve", "cost / optimum's per window of episodes, planning on a fixed model (one row)");
  plan_options(curve);
  int curve_rollouts = 200;
  int curve_depth = 200;
  int window = 5;
  curve->add_option("--rollouts", curve_rollouts, "rollouts per step")
      ->check(CLI::Range(1, 1000000));
  curve->add_option("--depth", curve_depth, "UCT depth")->check(CLI::Range(0, 100000));
  curve->add_option("--window", window, "episodes per window")->check(CLI::Range(1, 1000));
  CLI::App* learn = app.add_subcommand(
      "learn", "the learning agent: cost / optimum's per window of episodes (one row)");
  plan_options(learn);
  bool known = false;
  learn->add_option("--rollouts", curve_rollouts, "rollouts per step")
      ->check(CLI::Range(1, 1000000));
  learn->add_option("--depth", curve_depth, "UCT depth")->check(CLI::Range(0, 100000));
  learn->add_option("--window", window, "episodes per window")->check(CLI::Range(1, 1000));
  learn->add_flag("--known-reward", known, "plan with the task's reward (KnownReward)");
  CLI::App* bound = app.add_subcommand(
      "bound", "the return bound (--initial-values bound) against the optimum's values, with lag");
  int bound_episodes = 50;
  std::string bound_steps = "0,10,20,40";
  bound->add_option("--episodes", bound_episodes, "episodes (start states)")
      ->check(CLI::Range(1, 1000));
  bound->add_option("--steps", bound_steps, "steps of each episode compared, comma-separated");
  CLI::App* values = app.add_subcommand(
      "values",
      "a run checkpoint's agent re-planned with and without --root-tries, beside the PID");
  std::string checkpoint;
  std::uint64_t values_env_seed = 777;
  int values_episodes = 40;
  int values_rollouts = 1000;
  std::string root_tries = "0,5";
  values->add_option("--checkpoint", checkpoint, "a run checkpoint (rtmba run --save)")->required();
  std::string model_from;
  values->add_option(
      "--model-from", model_from,
      "plan with this run checkpoint's model instead (the values stay --checkpoint's)");
  values->add_option("--env-seed", values_env_seed, "the environment's seed (its episodes)");
  values->add_option("--episodes", values_episodes, "episodes")->check(CLI::Range(1, 100000));
  values->add_option("--rollouts", values_rollouts, "rollouts per step")
      ->check(CLI::Range(1, 10000000));
  values->add_option("--root-tries", root_tries, "UCT's root_tries values, comma-separated");
  int show_episode = 0;
  int show_steps = 30;
  values
      ->add_option("--show-episode", show_episode,
                   "print the values and actions of this episode's first steps (from 1; 0: none)")
      ->check(CLI::Range(0, 100000));
  values->add_option("--show-steps", show_steps, "steps --show-episode prints")
      ->check(CLI::Range(1, 100000));
  CLI11_PARSE(app, argc, argv);

  popt.seed = seed;
  popt.explore = explore;
  if (*model) {
    return run_model(seed, sizes, test_size, explore);
  }
  if (*bound) {
    return run_bound(seed, bound_episodes, bound_steps);
  }
  if (*values) {
    return run_values(checkpoint, model_from, values_env_seed, values_episodes, values_rollouts,
                      root_tries, show_episode, show_steps);
  }
  if (*planning) {
    return run_planning(popt, rollouts, depths);
  }
  if (*learn) {
    popt.model = "forest";
    popt.experiences = 0;
    return run_learn(popt, curve_rollouts, curve_depth, window, known);
  }
  if (*curve) {
    popt.probe_every = 0;
    return run_curve(popt, curve_rollouts, curve_depth, window);
  }
  return run_grid(popt, widths, nstates, grid_rollouts, grid_depth);
}

}  // namespace

// Everything, the command line's set-up included, may throw; main() reports it and exits with 2.
int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "rtmba-car-study: " << e.what() << '\n';
  } catch (...) {
    std::cerr << "rtmba-car-study: unknown error\n";
  }
  return 2;
}
