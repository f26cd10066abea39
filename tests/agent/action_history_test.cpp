// SPDX-License-Identifier: MIT
// Planning with delays (rtmba/agent/action_history.hpp): the extended state, the history's
// shifts and resets, the model's one-hot input, checkpoints, and a lagged task on which the
// history makes UCT's state Markov.
#include <cmath>
#include <cstdlib>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/action_history.hpp>
#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/model/tabular_model.hpp>
#include <rtmba/planner/uct.hpp>

#include "support/support.hpp"

using namespace rtmba;
using rtmba::test::st;

namespace {

// A model that keeps what it learned and samples a fixed next state of the inner size.
struct RecordingModel {
  int features = 0;
  std::shared_ptr<std::vector<Experience>> learned = std::make_shared<std::vector<Experience>>();
  std::shared_ptr<std::vector<State>> queried = std::make_shared<std::vector<State>>();

  bool update(std::span<const Experience> batch) {
    learned->insert(learned->end(), batch.begin(), batch.end());
    return true;
  }

  Prediction predict(const State& s, Action /*a*/) const {
    queried->push_back(s);
    Prediction p;
    State next(features);
    next[0] = 42.0;
    p.outcomes.push_back(Transition{next, 1.0});
    return p;
  }

  Outcome sample(const State& s, Action a, Rng& /*rng*/) const {
    queried->push_back(s);
    State next(features);
    for (int i = 0; i < features; ++i) {
      next[i] = 7.0;  // the history part must be dropped
    }
    next[0] = s[0] + a;
    return {next, -1.0, false};
  }

  Stats stats() const { return {}; }

  int num_features() const { return features; }

  static constexpr std::string_view kCheckpointType = "Recording";
};

// An agent that answers the actions of `script` in turn and logs the states it is given.
struct ScriptAgent {
  struct Config {
    int num_features = 0;
    int num_actions = 0;
  };

  ScriptAgent(Config c, std::vector<Action> s) : cfg(c), script(std::move(s)) {}

  Config cfg;
  std::vector<Action> script;
  std::size_t next = 0;
  std::vector<State> seen;
  std::vector<Experience> seeds;

  void seed(std::span<const Experience> s) { seeds.assign(s.begin(), s.end()); }

  Action first_action(const State& s) { return answer(s); }

  Action next_action(double /*r*/, const State& s) { return answer(s); }

  void last_action(double /*r*/) {}

  Stats stats() const { return {}; }

  const Config& config() const { return cfg; }

  Action answer(const State& s) {
    seen.push_back(s);
    return script[next++ % script.size()];
  }
};

// x in 0..6, target 3; the actuator lags one step: the action chosen at t moves x at t + 1
// (x_{t+1} = x_t + p_t - 1 with p_0 = stay and p_{t+1} = a_t), reward -|x_{t+1} - 3|. Episode e
// starts at x = e mod 7 and lasts 12 steps. With the pending action known (the last action),
// the best return from x0 is -(0, 1, 3, 6) for |x0 - 3| = (0, 1, 2, 3): -20 for seven episodes.
// From x alone it is not Markov: at x = 2 a start (pending stay) wants right and an arrival
// from 1 (pending right) wants stay.
struct LaggedLine {
  int x = 0;
  Action pending = 1;

  double step(Action a) {
    x = std::clamp(x + pending - 1, 0, 6);
    pending = a;
    return -std::abs(x - 3);
  }
};

constexpr int kSteps = 12;

StateSpace line_grid() {
  return StateSpace({Axis{-0.5, 6.5, 7}});
}

// The tabular model's grid of the one-hot input: x, then 2 bins per one-hot value.
StateSpace input_grid(int length) {
  std::vector<Axis> axes{Axis{-0.5, 6.5, 7}};
  for (int i = 0; i < length * 3; ++i) {
    axes.push_back(Axis{-0.5, 1.5, 2});
  }
  return StateSpace(std::move(axes));
}

using LineModel = HistoryModel<TabularModel>;
using LineAgent = ActionHistoryAgent<SequentialAgent<LineModel, UCT<LineModel>>>;

LineAgent line_agent(int length, std::uint64_t seed) {
  const RewardRange rewards{-3.0, 0.0};
  TabularModelConfig tc;
  tc.known_threshold = 1;
  tc.gamma = 0.9;
  LineModel model(TabularModel(input_grid(length), 3, rewards, tc), 1, length, 3);
  UCTConfig uc;
  uc.gamma = 0.9;
  uc.max_depth = 12;
  uc.seed = seed;
  UCT<LineModel> planner(ActionHistory::extended_grid(line_grid(), length, 3), 3, rewards, uc);
  return LineAgent(1, ActionHistory(length, 3), [&] {
    return SequentialAgent<LineModel, UCT<LineModel>>(
        std::move(model), std::move(planner),
        SequentialAgentConfig{1 + length, 3, Budget::iterations_only(100), seed});
  });
}

// The return of episode `e`.
double line_episode(LineAgent& agent, int e) {
  LaggedLine w{e % 7, 1};
  double total = 0.0;
  Action a = agent.first_action(st(w.x));
  for (int t = 0; t < kSteps; ++t) {
    const double r = w.step(a);
    total += r;
    if (t + 1 < kSteps) {
      a = agent.next_action(r, st(w.x));
    }
  }
  agent.last_action(0.0);
  return total;
}

}  // namespace

TEST_CASE("action history: the extended state shifts and resets", "[agent][history]") {
  ActionHistory h(2, 3);
  CHECK(h.extend(st(0.5, -0.25)) == st(0.5, -0.25, -1.0, -1.0));
  h.push(2);
  CHECK(h.extend(st(0.5, -0.25)) == st(0.5, -0.25, -1.0, 2.0));
  h.push(0);
  CHECK(h.extend(st(0.5, -0.25)) == st(0.5, -0.25, 2.0, 0.0));
  h.push(1);  // the oldest, 2, drops out
  CHECK(h.extend(st(0.5, -0.25)) == st(0.5, -0.25, 0.0, 1.0));
  h.reset();
  CHECK(h.extend(st(0.5)) == st(0.5, -1.0, -1.0));
  CHECK_THROWS_TYPE_WITH(h.push(3), std::out_of_range,
                         Catch::Contains("action 3 is outside [0, 3)"));
  CHECK_THROWS_TYPE_WITH(ActionHistory(11, 3), std::invalid_argument,
                         Catch::Contains("history length is 11") && Catch::Contains("[0, 10]"));
  ActionHistory none(0, 3);
  none.push(1);
  CHECK(none.extend(st(0.5)) == st(0.5));

  // The model's input: each slot as three one-hot values, an empty slot all 0.
  CHECK(ActionHistory::one_hot_input(st(0.5, -1.0, 2.0), 1, 2, 3) ==
        st(0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0));
  CHECK(ActionHistory::one_hot_input(st(0.5, 0.0, 1.0), 1, 2, 3) ==
        st(0.5, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0));
  // The next extended state after action 1: the task's part of `next`, the history shifted.
  CHECK(ActionHistory::shifted(st(9.0, 7.0, 7.0), st(0.5, 0.0, 2.0), 1, 2, 1) == st(9.0, 2.0, 1.0));

  // The grid: one axis of |A| + 1 bins per slot, centred on -1, 0, 1, 2.
  const StateSpace g = ActionHistory::extended_grid(StateSpace({Axis{0.0, 1.0, 10}}), 2, 3);
  REQUIRE(g.num_features() == 3);
  CHECK(g.size() == 10 * 4 * 4);
  CHECK(g.center(g.index(st(0.55, -1.0, 2.0))) == st(0.55, -1.0, 2.0));
  CHECK(g.index(st(0.55, 0.0, 1.0)) != g.index(st(0.55, 1.0, 0.0)));
  // Keyed on the state's cell alone: one bin per slot, every history in the same cell.
  const StateSpace n =
      ActionHistory::extended_grid(StateSpace({Axis{0.0, 1.0, 10}}), 2, 3, HistoryKey::kNone);
  REQUIRE(n.num_features() == 3);
  CHECK(n.size() == 10);
  CHECK(n.index(st(0.55, -1.0, 2.0)) == n.index(st(0.55, 1.0, 0.0)));
  CHECK(n.index(st(0.55, 0.0, 0.0)) != n.index(st(0.45, 0.0, 0.0)));
  const FeatureBounds b = ActionHistory::extended_bounds({st(0.0), st(1.0)}, 2, 3);
  CHECK(b.min == st(0.0, -1.0, -1.0));
  CHECK(b.max == st(1.0, 2.0, 2.0));
}

TEST_CASE("action history: the model learns from the one-hot input", "[agent][history]") {
  RecordingModel inner{1 + 2 * 3};
  HistoryModel<RecordingModel> m(inner, 1, 2, 3);
  CHECK(m.num_features() == 3);
  CHECK(HistoryModel<RecordingModel>::kCheckpointType == "History<Recording>");
  const Experience e{st(0.5, 2.0, 0.0), 1, -1.0, st(0.75, 0.0, 1.0), false};
  m.update(std::span<const Experience>(&e, 1));
  REQUIRE(inner.learned->size() == 1);
  const Experience& x = inner.learned->front();
  CHECK(x.state == st(0.5, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0));
  CHECK(x.action == 1);
  // The history part of the next state is the input's: nothing for the model to learn there.
  CHECK(x.next == st(0.75, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0));
  CHECK(x.reward == -1.0);

  // A sample from (0.5 | 2, 0) with action 1: the inner model's next state, history (0, 1).
  Rng rng = make_rng(1, 0);
  const Outcome o = m.sample(st(0.5, 2.0, 0.0), 1, rng);
  CHECK(o.next == st(1.5, 0.0, 1.0));
  CHECK(inner.queried->back() == st(0.5, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0));
  const Prediction p = m.predict(st(0.5, -1.0, 2.0), 0);
  REQUIRE(p.outcomes.size() == 1);
  CHECK(p.outcomes[0].next == st(42.0, 2.0, 0.0));

  const Experience bad{st(0.5, 2.0), 1, -1.0, st(0.75, 0.0), false};
  CHECK_THROWS_TYPE_WITH(m.update(std::span<const Experience>(&bad, 1)), std::invalid_argument,
                         Catch::Contains("state has 2 features, expected 3"));
  CHECK_THROWS_TYPE_WITH(HistoryModel<RecordingModel>(RecordingModel{4}, 1, 2, 3),
                         std::invalid_argument, Catch::Contains("has 4 features, expected 7"));
}

TEST_CASE("action history: the agent extends states, shifts each step and resets each episode",
          "[agent][history]") {
  ActionHistoryAgent<ScriptAgent> agent(1, ActionHistory(2, 3), [] {
    return ScriptAgent({3, 3}, {2, 0, 1});
  });
  const Experience seed{st(0.5), 1, 0.0, st(0.6), false};
  agent.seed(std::span<const Experience>(&seed, 1));
  REQUIRE(agent.inner().seeds.size() == 1);
  CHECK(agent.inner().seeds[0].state == st(0.5, -1.0, -1.0));
  CHECK(agent.inner().seeds[0].next == st(0.6, -1.0, -1.0));

  CHECK(agent.first_action(st(0.1)) == 2);
  CHECK(agent.next_action(0.0, st(0.2)) == 0);
  CHECK(agent.next_action(0.0, st(0.3)) == 1);
  CHECK(agent.next_action(0.0, st(0.4)) == 2);
  agent.last_action(0.0);
  CHECK(agent.first_action(st(0.5)) == 0);  // a new episode: the history is empty again
  const std::vector<State>& seen = agent.inner().seen;
  REQUIRE(seen.size() == 5);
  CHECK(seen[0] == st(0.1, -1.0, -1.0));
  CHECK(seen[1] == st(0.2, -1.0, 2.0));
  CHECK(seen[2] == st(0.3, 2.0, 0.0));
  CHECK(seen[3] == st(0.4, 0.0, 1.0));
  CHECK(seen[4] == st(0.5, -1.0, -1.0));
  CHECK(agent.history().slots() == std::vector<double>{-1.0, 0.0});

  CHECK_THROWS_TYPE_WITH(agent.next_action(0.0, st(0.1, 0.2)), std::invalid_argument,
                         Catch::Contains("state has 2 features, expected 1"));
  CHECK(agent.history().slots() == std::vector<double>{-1.0, 0.0});
  CHECK_THROWS_TYPE_WITH((ActionHistoryAgent<ScriptAgent>(1, ActionHistory(2, 3),
                                                          [] {
                                                            return ScriptAgent({2, 3}, {0});
                                                          })),
                         std::invalid_argument,
                         Catch::Contains("states of 2 features, expected 3"));
}

TEST_CASE("action history: a checkpoint mid-episode resumes exactly", "[agent][history]") {
  LineAgent a = line_agent(1, 5);
  for (int e = 0; e < 3; ++e) {
    line_episode(a, e);
  }
  LaggedLine w{1, 1};
  Action act = a.first_action(st(w.x));
  double r = w.step(act);
  act = a.next_action(r, st(w.x));
  r = w.step(act);
  const std::vector<std::uint8_t> bytes = checkpoint_bytes(a);
  LineAgent b = line_agent(1, 5);
  load_checkpoint_bytes(b, bytes);
  CHECK(b.history().slots() == a.history().slots());
  CHECK(b.history().slots() == std::vector<double>{static_cast<double>(act)});
  for (int t = 0; t < 6; ++t) {
    const Action x = a.next_action(r, st(w.x));
    CHECK(b.next_action(r, st(w.x)) == x);
    r = w.step(x);
  }
  CHECK(b.history().slots() == a.history().slots());

  // A checkpoint of a history of another length is refused, naming both lengths.
  LineAgent c = line_agent(2, 5);
  CHECK_THROWS_WITH(load_checkpoint_bytes(c, bytes),
                    Catch::Contains("state size is 2 in the checkpoint but 3"));
}

TEST_CASE("action history: on a lagged actuator the history makes UCT's state Markov",
          "[agent][history]") {
  // 42 episodes, six of each start; the last 14 are scored (optimum: -40).
  const auto score = [](int length) {
    LineAgent agent = line_agent(length, 11);
    double late = 0.0;
    for (int e = 0; e < 42; ++e) {
      const double ret = line_episode(agent, e);
      if (e >= 28) {
        late += ret;
      }
    }
    return late;
  };
  const double delayed = score(1);
  const double plain = score(0);
  INFO("delayed-UCT " << delayed << ", plain UCT " << plain);
  CHECK(delayed == -40.0);
  CHECK(plain < delayed - 4.0);
}
