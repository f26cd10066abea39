// SPDX-License-Identifier: MIT
// MujocoEnv (docs/mujoco.md): determinism by seed, the action-to-control maps, the description's
// refusals, checkpoints; and the tasks' control baselines in simulation.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/mujoco/baselines.hpp>
#include <rtmba/mujoco/mujoco_env.hpp>

namespace {

namespace fs = std::filesystem;
using rtmba::Action;
using rtmba::MujocoEnv;
using rtmba::MujocoError;
using rtmba::State;

const fs::path kData = RTMBA_MUJOCO_DATA_DIR;

MujocoEnv task(const std::string& description, std::uint64_t seed) {
  const fs::path d = kData / description;
  return MujocoEnv({rtmba::mujoco_model_of(d), d, seed});
}

// The pendulum's model with an inline description (the file name in errors: "test").
MujocoEnv pendulum_with(const nlohmann::json& description) {
  return MujocoEnv({kData / "pendulum.xml", {}, 1}, description, "test");
}

nlohmann::json pendulum_description() {
  std::ifstream in(kData / "pendulum.json");
  return nlohmann::json::parse(in);
}

std::vector<double> features(const State& s) {
  return {s.data(), s.data() + s.size()};
}

State state_of(std::initializer_list<double> values) {
  State s(static_cast<State::Index>(values.size()));
  std::copy(values.begin(), values.end(), s.data());
  return s;
}

void check_refused(const nlohmann::json& d, const std::string& message) {
  CAPTURE(d.dump());
  try {
    (void)pendulum_with(d);
    FAIL("accepted");
  } catch (const MujocoError& e) {
    CAPTURE(e.what());
    CHECK(std::string(e.what()).find(message) != std::string::npos);
  }
}

}  // namespace

TEST_CASE("mujoco env: the same seed gives the same episodes, another seed another start",
          "[mujoco]") {
  MujocoEnv a = task("pendulum.json", 3);
  MujocoEnv b = task("pendulum.json", 3);
  MujocoEnv c = task("pendulum.json", 4);
  CHECK(features(a.sensation()) == features(b.sensation()));
  CHECK(features(a.sensation()) != features(c.sensation()));
  for (int episode = 0; episode < 2; ++episode) {
    for (int t = 0; t < 50; ++t) {
      const Action act = (t / 7) % a.num_actions();
      CHECK(a.apply(act) == b.apply(act));
      REQUIRE(features(a.sensation()) == features(b.sensation()));
    }
    const std::vector<double> before = features(a.sensation());
    a.reset();
    b.reset();
    CHECK(features(a.sensation()) == features(b.sensation()));
    CHECK(features(a.sensation()) != before);
    CHECK(a.steps() == 0);
  }
  // The start: hanging (angle pi, wrapped to about +-pi) with noise of at most 0.1.
  const State s = c.sensation();
  CHECK(std::fabs(std::fabs(s[0]) - 3.14159265358979) <= 0.1 + 1e-12);
  CHECK(std::fabs(s[1]) <= 0.1);
}

TEST_CASE("mujoco env: the tasks' sizes, bounds, rewards and control period", "[mujoco]") {
  MujocoEnv p = task("pendulum.json", 1);
  CHECK(p.num_actions() == 5);
  CHECK(p.substeps() == 4);  // 50 Hz over a 5-ms timestep
  CHECK(p.max_steps() == 500);
  CHECK(p.bounds().num_features() == 2);
  CHECK(p.reward_range().min == Approx(-0.04));  // 0.5 - 0.5 - 0.01 x 2^2
  CHECK(p.reward_range().max == Approx(1.0));
  CHECK(p.seed_experiences().empty());
  MujocoEnv r = task("reacher.json", 1);
  CHECK(r.num_actions() == 9);
  CHECK(r.bounds().num_features() == 6);
  CHECK(r.reward_range().min == Approx(-0.4));
  CHECK(r.reward_range().max == Approx(0.0));
  MujocoEnv cp = task("cartpole.json", 1);
  CHECK(cp.num_actions() == 3);
  CHECK(cp.reward_range().min == 0.0);
  CHECK(cp.reward_range().max == 1.0);
  // Pushing one way fails the balance; the failing step's reward is the terminal reward 0.
  double last = 1.0;
  int steps = 0;
  while (!cp.terminal() && steps < 1000) {
    last = cp.apply(2);
    ++steps;
  }
  CHECK(cp.terminal());
  CHECK(steps < 100);
  CHECK(last == 0.0);
  MujocoEnv ac = task("acrobot.json", 1);
  CHECK(ac.num_actions() == 3);
  CHECK(ac.bounds().num_features() == 4);
  CHECK(ac.reward_range().min == Approx(0.5 + 0.125 * 0.5));
  CHECK(ac.reward_range().max == Approx(0.5 + 0.125 * 4.5));
  const double r0 = ac.apply(1);
  CHECK(r0 >= ac.reward_range().min);
  CHECK(r0 < 0.6);  // hanging: the tip at 0.5 m
}

TEST_CASE("mujoco env: actions map to actuator controls", "[mujoco]") {
  MujocoEnv p = task("pendulum.json", 1);
  const double levels[] = {-2.0, -1.0, 0.0, 1.0, 2.0};
  for (Action a = 0; a < 5; ++a) {
    p.apply(a);
    CHECK(p.data().ctrl[0] == levels[a]);
  }
  CHECK_THROWS_AS(p.apply(5), std::out_of_range);
  CHECK_THROWS_AS(p.apply(-1), std::out_of_range);
  // The product of two actuators' levels, the first changing fastest.
  MujocoEnv r = task("reacher.json", 1);
  for (Action a = 0; a < 9; ++a) {
    r.apply(a);
    CHECK(r.data().ctrl[0] == static_cast<double>(a % 3) - 1.0);
    CHECK(r.data().ctrl[1] == static_cast<double>(a / 3) - 1.0);
  }
  // Increments: 0 holds, 1 raises, 2 lowers, clamped to the control range [-2, 2].
  nlohmann::json d = pendulum_description();
  d["actions"] = {{"mode", "increments"}, {"steps", {{"torque", 0.75}}}};
  d["state"].push_back({{"ctrl", "torque"}, {"range", {-2, 2}}});
  MujocoEnv inc = pendulum_with(d);
  CHECK(inc.num_actions() == 3);
  CHECK(inc.data().ctrl[0] == 0.0);
  const Action seq[] = {1, 1, 0, 1, 2, 2, 2, 2, 2, 2};
  const double want[] = {0.75, 1.5, 1.5, 2.0, 1.25, 0.5, -0.25, -1.0, -1.75, -2.0};
  for (int i = 0; i < 10; ++i) {
    inc.apply(seq[i]);
    CHECK(inc.data().ctrl[0] == Approx(want[i]));
    CHECK(inc.sensation()[2] == Approx(want[i]));
  }
  inc.reset();
  CHECK(inc.data().ctrl[0] == 0.0);
}

TEST_CASE("mujoco env: a bad model or description is refused naming the field and value",
          "[mujoco]") {
  CHECK_THROWS_WITH(MujocoEnv({kData / "no-such.xml", kData / "pendulum.json", 1}),
                    Catch::Contains("no-such.xml does not exist"));
  const fs::path bad_xml = fs::temp_directory_path() / "rtmba_mujoco_bad.xml";
  {
    std::ofstream(bad_xml) << "<mujoco><worldbody><body><joint type='nosuch'/></body>"
                              "</worldbody></mujoco>";
  }
  CHECK_THROWS_WITH(MujocoEnv({bad_xml, kData / "pendulum.json", 1}),
                    Catch::Contains("MuJoCo cannot load"));
  fs::remove(bad_xml);
  const fs::path bad_json = fs::temp_directory_path() / "rtmba_mujoco_bad.json";
  { std::ofstream(bad_json) << "{\"control_hz\": 50,"; }
  CHECK_THROWS_WITH(MujocoEnv({kData / "pendulum.xml", bad_json, 1}),
                    Catch::Contains("is not JSON"));
  fs::remove(bad_json);

  nlohmann::json d = pendulum_description();
  d["control_hz"] = 30;  // 33.3 ms is not a whole number of 5-ms steps
  check_refused(d, "control_hz: is 30.0");
  d = pendulum_description();
  d["state"][0]["qpos"] = "elbow";
  check_refused(d, "no joint named 'elbow'");
  d = pendulum_description();
  d["state"][1].erase("range");
  check_refused(d, "state[1]: missing \"range\"");
  d = pendulum_description();
  d["actions"]["levels"]["torque"] = {-3, 0, 3};
  check_refused(d, "level -3.000000 is outside the actuator's control range [-2.000000, 2.000000]");
  d = pendulum_description();
  d["actions"]["levels"] = {{"shoulder", {-1, 1}}};
  check_refused(d, "no actuator named 'shoulder'");
  d = pendulum_description();
  d["reward"] = {{{"term", "speed"}}};
  check_refused(d, "reward[0].term: is 'speed', expected alive, cos");
  d = pendulum_description();
  d["reward"] = {{{"term", "height"}, {"site", "tip"}}};
  check_refused(d, "a \"height\" term needs \"range\"");
  d = pendulum_description();
  d["max_steps"] = 0;
  check_refused(d, "max_steps: is 0, expected a whole number in [1, 10000000]");
  d = pendulum_description();
  d["start"]["qpos_noise"] = -1;
  check_refused(d, "start.qpos_noise: is -1.000000, expected a value >= 0");
  d = pendulum_description();
  d["stat"] = d["state"];
  check_refused(d, "unknown key 'stat'");
  d = pendulum_description();
  d["state"][1]["wrap"] = true;
  check_refused(d, "wrap: applies only to the position of a hinge joint");
}

TEST_CASE("mujoco env: a loaded checkpoint goes on exactly as the saved one", "[mujoco]") {
  MujocoEnv a = task("cartpole_swingup.json", 5);
  for (int t = 0; t < 30; ++t) {
    a.apply((t / 3) % a.num_actions());
  }
  rtmba::BinaryWriter w;
  a.save(w);
  MujocoEnv b = task("cartpole_swingup.json", 5);
  b.apply(0);
  rtmba::BinaryReader r(w.data(), "test");
  b.load(r);
  CHECK(b.steps() == a.steps());
  for (int t = 0; t < 30; ++t) {
    const Action act = (t / 5) % a.num_actions();
    CHECK(a.apply(act) == b.apply(act));
    REQUIRE(features(a.sensation()) == features(b.sensation()));
  }
  a.reset();
  b.reset();
  CHECK(features(a.sensation()) == features(b.sensation()));  // the generator too
  // Another model's checkpoint is refused.
  MujocoEnv p = task("pendulum.json", 5);
  rtmba::BinaryReader r2(w.data(), "test");
  CHECK_THROWS_AS(p.load(r2), rtmba::CheckpointError);
}

namespace {

// Runs `agent` for one episode of `env`; returns the states after each step.
template <class A>
std::vector<State> episode(MujocoEnv& env, A& agent) {
  std::vector<State> states;
  State s = env.sensation();
  Action a = agent.first_action(s);
  while (!env.terminal() && env.steps() < env.max_steps()) {
    const double r = env.apply(a);
    s = env.sensation();
    states.push_back(s);
    a = agent.next_action(r, s);
  }
  return states;
}

}  // namespace

TEST_CASE("mujoco baselines: the pendulum swings up within 4 s and stays up", "[mujoco]") {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    CAPTURE(seed);
    MujocoEnv env = task("pendulum.json", seed);
    rtmba::PendulumSwingUp agent;
    const std::vector<State> states = episode(env, agent);
    REQUIRE(states.size() == 500);
    for (std::size_t t = 200; t < states.size(); ++t) {  // from 4 s on
      REQUIRE(std::cos(states[t][0]) > 0.99);
    }
  }
}

TEST_CASE("mujoco baselines: the cart-pole balances 20 s and swings up within 4 s", "[mujoco]") {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    CAPTURE(seed);
    MujocoEnv bal = task("cartpole.json", seed);
    rtmba::CartPoleSwingUpConfig c;
    c.levels = {-10.0, 0.0, 10.0};
    rtmba::CartPoleSwingUp balancer(c);
    CHECK(episode(bal, balancer).size() == 1000);
    CHECK_FALSE(bal.terminal());
    MujocoEnv up = task("cartpole_swingup.json", seed);
    rtmba::CartPoleSwingUp swinger;
    const std::vector<State> states = episode(up, swinger);
    REQUIRE(states.size() == 500);
    for (std::size_t t = 200; t < states.size(); ++t) {
      REQUIRE(std::cos(states[t][2]) > 0.99);
      REQUIRE(std::fabs(states[t][0]) < 2.0);
    }
  }
}

TEST_CASE("mujoco baselines: the acrobot's energy and balance law by hand", "[mujoco]") {
  const rtmba::AcrobotSwingUp agent;
  constexpr double kPi = 3.14159265358979;
  // At rest: the potential g ((m1 lc1 + m2 l1) cos q1 + m2 lc2 cos(q1 + q2)) = g (1.5 cos q1 +
  // 0.5 cos(q1 + q2)) on the task's links.
  CHECK(agent.upright_energy() == Approx(2.0 * 9.81));
  CHECK(agent.energy(state_of({kPi, 0.0, 0.0, 0.0})) == Approx(-2.0 * 9.81));
  CHECK(agent.energy(state_of({0.0, kPi, 0.0, 0.0})) == Approx(9.81));
  // Straight arm turning at 1 rad/s about the shoulder: 1/2 d11 with d11 = m1 lc1^2 + m2 (l1 +
  // lc2)^2 + I1 + I2 = 0.25 + 2.25 + 0.1666.
  CHECK(agent.energy(state_of({kPi / 2, 0.0, 1.0, 0.0})) == Approx(0.5 * 2.6666));
  // The elbow alone at 2 rad/s: 1/2 d22 w2^2, d22 = m2 lc2^2 + I2.
  CHECK(agent.energy(state_of({kPi / 2, 0.0, 0.0, 2.0})) == Approx(0.5 * 0.3333 * 4.0));
  // Near the top the LQR's torque is k . s; far from it the pump (against the shoulder's
  // velocity) at 4 N m.
  const State near = state_of({0.01, -0.01, 0.0, 0.0});
  CHECK(agent.balancing(near));
  CHECK(agent.torque(near) == Approx(0.01 * (224.04185945416248 - 55.307356807819275)));
  CHECK(agent.torque(state_of({kPi, 0.0, 1.0, 0.0})) == -4.0);
  CHECK(agent.torque(state_of({kPi, 0.0, -1.0, 0.0})) == 4.0);
  // With the upright's energy outside the LQR's reach: the PD straightens the elbow.
  const State coast = state_of({0.0, 0.5, 4.0, 0.0});
  REQUIRE(agent.energy(coast) > agent.upright_energy());
  REQUIRE_FALSE(agent.balancing(coast));
  CHECK(agent.torque(coast) == Approx(-10.0 * 0.5));
  rtmba::AcrobotSwingUpConfig bad;
  bad.inertia_lower = 0.0;
  CHECK_THROWS_WITH(rtmba::AcrobotSwingUp(bad), Catch::Contains("got 0"));
}

TEST_CASE("mujoco baselines: the acrobot swings up in every episode and balances in some",
          "[mujoco]") {
  int balanced = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    CAPTURE(seed);
    MujocoEnv env = task("acrobot.json", seed);
    rtmba::AcrobotSwingUp agent;
    const std::vector<State> states = episode(env, agent);
    REQUIRE(states.size() == 1000);
    // The pump brings the energy to the upright's within 10 s, and the tip above 4 m (the
    // shoulder at 2.5 m, the top at 4.5 m) within the episode.
    bool energised = false;
    double highest = 0.0;
    for (std::size_t t = 0; t < states.size(); ++t) {
      energised = energised || (t < 500 && agent.energy(states[t]) >= agent.upright_energy());
      highest =
          std::max(highest, 2.5 + std::cos(states[t][0]) + std::cos(states[t][0] + states[t][1]));
    }
    CHECK(energised);
    CHECK(highest > 4.0);
    // Held: both links within 0.1 rad of upright for the last 5 s.
    bool held = true;
    for (std::size_t t = 750; t < states.size(); ++t) {
      held =
          held && std::cos(states[t][0]) > 0.995 && std::cos(states[t][0] + states[t][1]) > 0.995;
    }
    balanced += held ? 1 : 0;
  }
  // The LQR's capture region under a 4 N m motor is small: it catches the arm in some episodes.
  CAPTURE(balanced);
  CHECK(balanced >= 2);
}

TEST_CASE("mujoco baselines: the PD reacher reaches the target within 2 s", "[mujoco]") {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    CAPTURE(seed);
    MujocoEnv env = task("reacher.json", seed);
    rtmba::ReacherPd agent;
    episode(env, agent);
    // The fingertip's distance to the target (the reward is its negative).
    const mjtNum* tip =
        env.data().site_xpos + 3 * mj_name2id(&env.model(), mjOBJ_SITE, "fingertip");
    const mjtNum* goal = env.data().site_xpos + 3 * mj_name2id(&env.model(), mjOBJ_SITE, "target");
    CHECK(std::hypot(tip[0] - goal[0], tip[1] - goal[1]) < 0.01);
  }
  // Levels for other than two actuators are refused.
  rtmba::ReacherPdConfig bad;
  bad.levels = {{-1.0, 1.0}};
  CHECK_THROWS_WITH(rtmba::ReacherPd(bad), Catch::Contains("1 actuators' levels, expected 2"));
}

TEST_CASE("mujoco env: a user's model reads its sensors as features", "[mujoco]") {
  // The pendulum with two sensors: the hinge's angle and the tip's position (3 readings).
  const fs::path xml = fs::temp_directory_path() / "rtmba_mujoco_sensors.xml";
  {
    std::ifstream in(kData / "pendulum.xml");
    std::string model((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    model.replace(model.find("</mujoco>"), 9,
                  "<sensor><jointpos name='angle' joint='hinge'/>"
                  "<framepos name='tip_pos' objtype='site' objname='tip'/></sensor></mujoco>");
    std::ofstream(xml) << model;
  }
  nlohmann::json d = pendulum_description();
  d["state"] = {{{"sensor", "angle"}, {"range", {-10, 10}}},
                {{"sensor", "tip_pos"}, {"range", {-2, 2}}}};
  MujocoEnv env({xml, {}, 1}, d, "test");
  fs::remove(xml);
  CHECK(env.bounds().num_features() == 4);
  for (int t = 0; t < 20; ++t) {
    env.apply(4);
    const State s = env.sensation();
    CHECK(s[0] == env.data().qpos[0]);  // the angle, unwrapped, of the state after the step
    // The tip 0.5 m from the pivot at (0, 0, 1), at the hinge's angle.
    CHECK(s[1] == Approx(0.5 * std::sin(s[0])).margin(1e-9));
    CHECK(s[3] == Approx(1.0 + 0.5 * std::cos(s[0])).margin(1e-9));
  }
  d["state"][0]["sensor"] = "nosuch";
  CHECK_THROWS_WITH(MujocoEnv({kData / "pendulum.xml", {}, 1}, d, "test"),
                    Catch::Contains("no sensor named 'nosuch'"));
}
