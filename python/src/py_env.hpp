// SPDX-License-Identifier: MIT
#pragma once
// The environments rtmba.run() drives: a Python object with the Gymnasium API (PyEnvironment)
// and a built-in environment of the registry (BuiltinRunEnv), both as rtmba Environments that
// end the episode in progress when told to stop (RunControl): on `truncated` and on Ctrl-C.
//
// Both run on the thread that called rtmba.run() (the runner calls its environment on the
// world's thread only); PyEnvironment takes the GIL for each call into Python, so the rest of
// the run (the agent, its threads, the clock's sleeps) goes without it.

#include <chrono>
#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <stop_token>
#include <string>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/types.hpp>

#include "cli/any_environment.hpp"
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

namespace rtmba::python {

namespace py = pybind11;

/// A 1-D float64 State from a NumPy array or a sequence; throws std::invalid_argument naming
/// `what` if it is not one-dimensional. Needs the GIL.
inline State to_state(const py::handle& obj, const char* what) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  if (!a) {
    PyErr_Clear();
    throw std::invalid_argument(std::string(what) +
                                " is not a sequence of numbers, expected a 1-D array of floats");
  }
  if (a.ndim() != 1) {
    throw std::invalid_argument(std::string(what) + " has " + std::to_string(a.ndim()) +
                                " dimensions, expected a 1-D array of floats");
  }
  State s(a.shape(0));
  const double* p = a.data();
  for (State::Index i = 0; i < s.size(); ++i) {
    s[i] = p[i];
  }
  return s;
}

/// A State as a NumPy array (a copy). Needs the GIL.
inline py::array_t<double> to_array(const State& s) {
  py::array_t<double> a(s.size());
  double* p = a.mutable_data();
  for (State::Index i = 0; i < s.size(); ++i) {
    p[i] = s[i];
  }
  return a;
}

/// What ends the episode in progress of rtmba.run() early: `truncated` from a Python
/// environment, or a signal (Ctrl-C) whose Python handler raised. Each episode runs with a
/// fresh stop source (next_episode()).
///
/// @par Thread safety
/// Single-thread (the world's, which calls the environment).
class RunControl {
 public:
  /// A new stop source for the next episode; clears `truncated`.
  std::stop_token next_episode() {
    source_ = std::stop_source();
    truncated_ = false;
    return source_.get_token();
  }

  /// The environment reported `truncated`: the episode ends after this step, not terminal.
  void truncate() {
    truncated_ = true;
    source_.request_stop();
  }

  /// Runs the Python signal handlers (at most every kSignalCheckPeriod unless `always`); if one
  /// raised (KeyboardInterrupt), keeps the error and stops. Takes the GIL.
  void check_signals(bool always) {
    const auto now = std::chrono::steady_clock::now();
    if (!always && now - last_check_ < kSignalCheckPeriod) {
      return;
    }
    last_check_ = now;
    const py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) {
      interrupt_.emplace();  // fetches the Python error (KeyboardInterrupt)
      source_.request_stop();
    }
  }

  [[nodiscard]] bool truncated() const { return truncated_; }

  [[nodiscard]] bool interrupted() const { return interrupt_.has_value(); }

  /// Raises (as a C++ exception pybind11 turns back into the Python one) what a signal handler
  /// raised. Precondition: interrupted().
  [[noreturn]] void rethrow_interrupt() {
    py::error_already_set e = std::move(*interrupt_);
    interrupt_.reset();
    throw e;
  }

  /// How often a built-in environment's run looks for signals (each step of a Python one does).
  static constexpr std::chrono::milliseconds kSignalCheckPeriod{2};

 private:
  std::stop_source source_;
  bool truncated_ = false;
  std::optional<py::error_already_set> interrupt_;
  std::chrono::steady_clock::time_point last_check_{};
};

/// What rtmba needs to know of a Python environment, read once (with the GIL) from its spaces.
struct PyEnvSpec {
  FeatureBounds bounds;
  RewardRange rewards;
  int num_actions = 0;
};

/// The spec of a Gymnasium-style environment: action_space.n, observation_space.low/high (finite,
/// 1-D, low < high), and the reward range: `reward_range` if given (a (min, max) pair), else the
/// environment's reward_range attribute. Throws std::invalid_argument naming what is missing or
/// out of range. Needs the GIL.
inline PyEnvSpec describe_py_env(const py::handle& env, const py::object& reward_range) {
  PyEnvSpec spec;
  if (!py::hasattr(env, "action_space") || !py::hasattr(env.attr("action_space"), "n")) {
    throw std::invalid_argument(
        "environment has no action_space.n, expected a discrete action space (Gymnasium API)");
  }
  const auto n = env.attr("action_space").attr("n").cast<long long>();
  if (n < 1 || n > (1LL << 20)) {
    throw std::invalid_argument("environment: action_space.n is " + std::to_string(n) +
                                ", expected at least 1 and at most 1048576");
  }
  spec.num_actions = static_cast<int>(n);
  if (!py::hasattr(env, "observation_space") ||
      !py::hasattr(env.attr("observation_space"), "low") ||
      !py::hasattr(env.attr("observation_space"), "high")) {
    throw std::invalid_argument(
        "environment has no observation_space.low/high, expected a Box observation space "
        "(Gymnasium API)");
  }
  const State lo = to_state(env.attr("observation_space").attr("low"), "observation_space.low");
  const State hi = to_state(env.attr("observation_space").attr("high"), "observation_space.high");
  if (lo.size() != hi.size() || lo.size() == 0) {
    throw std::invalid_argument("environment: observation_space.low has " +
                                std::to_string(lo.size()) + " features and .high " +
                                std::to_string(hi.size()) + ", expected the same number, >= 1");
  }
  for (State::Index i = 0; i < lo.size(); ++i) {
    if (!std::isfinite(lo[i]) || !std::isfinite(hi[i]) || !(lo[i] < hi[i])) {
      throw std::invalid_argument("environment: observation_space feature " + std::to_string(i) +
                                  " has bounds [" + std::to_string(lo[i]) + ", " +
                                  std::to_string(hi[i]) + "], expected finite low < high");
    }
  }
  spec.bounds = FeatureBounds{lo, hi};
  py::object rr = reward_range;
  if (rr.is_none() && py::hasattr(env, "reward_range")) {
    rr = env.attr("reward_range");
  }
  if (rr.is_none()) {
    throw std::invalid_argument(
        "environment has no reward_range, expected make_agent(..., reward_range=(min, max))");
  }
  const State r = to_state(rr, "reward_range");
  if (r.size() != 2 || !std::isfinite(r[0]) || !std::isfinite(r[1]) || !(r[0] <= r[1])) {
    throw std::invalid_argument(
        "reward_range is " + std::string(py::str(rr)) +
        ", expected a finite (min, max) pair with min <= max (make_agent(..., reward_range=...))");
  }
  spec.rewards = RewardRange{r[0], r[1]};
  return spec;
}

/// A Python object with the Gymnasium API as an rtmba Environment. reset() calls
/// `env.reset()` (the first one after start() with `seed=`), apply() calls `env.step(action)`:
/// `terminated` ends the episode as terminal; `truncated` (when not terminated) stops it through
/// the RunControl, so the agent learns no terminal transition. Every step also runs the Python
/// signal handlers. It has no step cap of its own (max_steps() is the cap rtmba.run() was given).
/// An optional `seed_experiences()` gives the transitions the agent learns before episode 0.
///
/// @par Thread safety
/// Single-thread; takes the GIL for each call into Python.
class PyEnvironment {
 public:
  PyEnvironment(py::object env, PyEnvSpec spec, RunControl& control, int max_steps)
      : env_(std::move(env)), spec_(std::move(spec)), control_(&control), max_steps_(max_steps) {}

  PyEnvironment(const PyEnvironment&) = delete;
  PyEnvironment& operator=(const PyEnvironment&) = delete;
  PyEnvironment(PyEnvironment&& o) noexcept = default;
  PyEnvironment& operator=(PyEnvironment&&) = delete;

  ~PyEnvironment() {
    if (env_) {
      const py::gil_scoped_acquire gil;
      env_ = py::object();
    }
  }

  /// The first reset of a run, with `seed` (None: no seed). Needs the GIL.
  void start(const py::object& seed) { observe(env_.attr("reset")(py::arg("seed") = seed)); }

  [[nodiscard]] State sensation() const { return obs_; }

  double apply(Action a) {
    double reward = 0.0;
    {
      const py::gil_scoped_acquire gil;
      const py::object out = env_.attr("step")(a);
      const auto t = py::reinterpret_borrow<py::tuple>(out);
      if (!py::isinstance<py::tuple>(out) || t.size() != 5) {
        throw std::invalid_argument(
            "environment: step() returned " + std::string(py::repr(out)) +
            ", expected (observation, reward, terminated, truncated, info)");
      }
      obs_ = checked(t[0], "step()'s observation");
      reward = t[1].cast<double>();
      terminated_ = t[2].cast<bool>();
      if (t[3].cast<bool>() && !terminated_) {
        control_->truncate();
      }
    }
    control_->check_signals(true);
    return reward;
  }

  [[nodiscard]] bool terminal() const { return terminated_; }

  void reset() {
    const py::gil_scoped_acquire gil;
    observe(env_.attr("reset")());
  }

  [[nodiscard]] int num_actions() const { return spec_.num_actions; }

  [[nodiscard]] FeatureBounds bounds() const { return spec_.bounds; }

  [[nodiscard]] RewardRange reward_range() const { return spec_.rewards; }

  [[nodiscard]] int max_steps() const { return max_steps_; }

  /// The environment's `seed_experiences()` if it has one (an iterable of (state, action,
  /// reward, next_state, terminal), e.g. one goal transition, as Mountain Car seeds its agent),
  /// else none.
  std::vector<Experience> seed_experiences() {
    const py::gil_scoped_acquire gil;
    std::vector<Experience> out;
    if (!py::hasattr(env_, "seed_experiences")) {
      return out;
    }
    for (const py::handle item : env_.attr("seed_experiences")()) {
      if (!py::isinstance<py::tuple>(item) || py::len(item) != 5) {
        throw std::invalid_argument("environment: seed_experiences() gave " +
                                    std::string(py::repr(item)) +
                                    ", expected (state, action, reward, next_state, terminal)");
      }
      const auto t = py::reinterpret_borrow<py::tuple>(item);
      Experience e;
      e.state = checked(t[0], "a seed experience's state");
      e.action = t[1].cast<Action>();
      e.reward = t[2].cast<double>();
      e.next = checked(t[3], "a seed experience's next state");
      e.terminal = t[4].cast<bool>();
      out.push_back(std::move(e));
    }
    return out;
  }

 private:
  // The observation of reset()'s (obs, info). Needs the GIL.
  void observe(const py::object& out) {
    if (!py::isinstance<py::tuple>(out) || py::len(out) != 2) {
      throw std::invalid_argument("environment: reset() returned " + std::string(py::repr(out)) +
                                  ", expected (observation, info)");
    }
    obs_ = checked(py::reinterpret_borrow<py::tuple>(out)[0], "reset()'s observation");
    terminated_ = false;
  }

  [[nodiscard]] State checked(const py::handle& obs, const char* what) const {
    State s = to_state(obs, what);
    if (s.size() != spec_.bounds.min.size()) {
      throw std::invalid_argument(std::string("environment: ") + what + " has " +
                                  std::to_string(s.size()) + " features, expected " +
                                  std::to_string(spec_.bounds.min.size()) + " (observation_space)");
    }
    return s;
  }

  py::object env_;  // touched only with the GIL held
  PyEnvSpec spec_;
  RunControl* control_;
  int max_steps_;
  State obs_;
  bool terminated_ = false;
};

/// A built-in environment (held elsewhere) driven by rtmba.run(): forwards every call, and looks
/// for signals (Ctrl-C) every RunControl::kSignalCheckPeriod.
///
/// @par Thread safety
/// Single-thread.
class BuiltinRunEnv {
 public:
  BuiltinRunEnv(cli::AnyEnvironment& env, RunControl& control, int max_steps)
      : env_(&env), control_(&control), max_steps_(max_steps) {}

  [[nodiscard]] State sensation() const { return env_->sensation(); }

  double apply(Action a) {
    const double r = env_->apply(a);
    control_->check_signals(false);
    return r;
  }

  [[nodiscard]] bool terminal() const { return env_->terminal(); }

  void reset() { env_->reset(); }

  [[nodiscard]] int num_actions() const { return env_->num_actions(); }

  [[nodiscard]] FeatureBounds bounds() const { return env_->bounds(); }

  [[nodiscard]] RewardRange reward_range() const { return env_->reward_range(); }

  [[nodiscard]] int max_steps() const { return max_steps_; }

  std::vector<Experience> seed_experiences() { return env_->seed_experiences(); }

  [[nodiscard]] Action held_action(Action last) const { return env_->held_action(last); }

  [[nodiscard]] Action idle_action() const { return env_->idle_action(); }

  /// The readings its sensors have lost (make_env's drop_rate; docs/faults.md).
  [[nodiscard]] std::optional<std::uint64_t> dropped_readings() const {
    return env_->dropped_readings();
  }

 private:
  cli::AnyEnvironment* env_;
  RunControl* control_;
  int max_steps_;
};

static_assert(Environment<PyEnvironment>);
static_assert(Environment<BuiltinRunEnv>);

}  // namespace rtmba::python
