// SPDX-License-Identifier: MIT
// Every environment of the built-in registry under every family that accepts it (TEXPLORE both
// sequential and threaded) for a few steps, through the command's own code (make_trial and the
// runner under the environment's default clock): iterating the registry, so that a domain added
// to it is covered without touching this file. A normal (fast) test, so the ASan and TSan runs
// cover every domain's episode under every agent.
#include <algorithm>
#include <stop_token>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cli/app.hpp"
#include "cli/registry.hpp"
#include "cli/trial.hpp"

namespace {

using rtmba::cli::EnvEntry;
using rtmba::cli::FamilyEntry;
using rtmba::cli::Registry;

constexpr int kSteps = 6;

// The configurations a family runs in: TEXPLORE twice (sequential UCT at a rollout budget, and
// threaded), Dyna with few backups, value iteration (rmax, modelbased) on a grid of 2 bins per
// feature (on the car's own grid one step of it takes seconds; light world has 17 features),
// the others at their defaults.
std::vector<std::vector<std::string>> configurations(const std::string& family) {
  if (family == "texplore") {
    return {{"--planner", "uct", "--rollouts", "20"}, {}};
  }
  if (family == "dyna") {
    return {{"--k", "10"}};
  }
  if (family == "rmax" || family == "modelbased") {
    return {{"--nstates", "2"}};
  }
  return {{}};
}

bool accepts(const FamilyEntry& f, const EnvEntry& e) {
  return f.requires_trait.empty() ||
         std::find(e.traits.begin(), e.traits.end(), f.requires_trait) != e.traits.end();
}

rtmba::cli::Trial build(const Registry& r, std::vector<std::string> args) {
  const rtmba::cli::RunConfig cfg = rtmba::cli::parse_run_config(r, args);
  return rtmba::cli::make_trial(r, cfg, 0);
}

}  // namespace

TEST_CASE("cli every domain: each environment runs a few steps under every family", "[cli]") {
  const Registry r = rtmba::cli::builtin_registry();
  REQUIRE(!r.envs.empty());
  int runs = 0;
  for (const EnvEntry& env : r.envs) {
    for (const FamilyEntry& family : r.families) {
      if (!accepts(family, env) || family.name == "savedpolicy") {
        continue;  // savedpolicy needs a checkpoint to act from: cli_saved_policy_test.cpp
      }
      for (const std::vector<std::string>& extra : configurations(family.name)) {
        std::vector<std::string> args{"--agent",    family.name, "--env",  env.name,
                                      "--episodes", "3",         "--seed", "7"};
#ifdef RTMBA_MUJOCO_DATA_DIR
        if (env.name == "mujoco") {  // a user's own model: here the project's pendulum
          args.insert(args.end(), {"--mjdesc", RTMBA_MUJOCO_DATA_DIR "/pendulum.json"});
        }
#endif
        args.insert(args.end(), extra.begin(), extra.end());
        std::string shown;
        for (const std::string& a : args) {
          shown += a + " ";
        }
        CAPTURE(shown);
        rtmba::cli::Trial trial = build(r, args);
        if (trial.clock.kind != rtmba::cli::ClockChoice::Kind::kLockstep) {
          // A paced world (the car's real time, a threaded agent's ticks): ten times faster.
          args.insert(args.end(), {"--speedup", "10"});
          trial = build(r, args);
        }
        const rtmba::FeatureBounds bounds = trial.env->bounds();
        const rtmba::RewardRange rewards = trial.env->reward_range();
        const int actions = trial.env->num_actions();
        std::stop_source stop;
        std::vector<rtmba::StepRecord> steps;
        rtmba::cli::TrialHooks hooks;
        hooks.stop = stop.get_token();
        hooks.on_step = [&](const rtmba::StepRecord& s) {
          steps.push_back(s);
          if (static_cast<int>(steps.size()) == kSteps) {
            stop.request_stop();
          }
        };
        const std::vector<rtmba::EpisodeRecord> episodes = trial.run(hooks);
        // The run stopped after kSteps steps (unless 3 episodes ended first), each step an
        // action of the environment's, a reward in its range, a next state within its bounds,
        // numbered on from the step before; the episodes add up to the steps.
        REQUIRE(!steps.empty());
        REQUIRE(!episodes.empty());
        CHECK(static_cast<int>(steps.size()) <= kSteps);
        int total = 0;
        for (std::size_t i = 0; i < episodes.size(); ++i) {
          const auto& e = episodes[i];
          CHECK(e.episode == static_cast<int>(i));
          double ret = 0.0;
          int n = 0;
          for (const rtmba::StepRecord& s : steps) {
            if (s.episode == e.episode) {
              ret += s.reward;
              ++n;
            }
          }
          CHECK(e.steps == n);
          CHECK(e.episode_return == Approx(ret).margin(1e-9));
          total += e.steps;
        }
        CHECK(total == static_cast<int>(steps.size()));
        if (static_cast<int>(steps.size()) == kSteps) {
          CHECK((episodes.back().stopped || episodes.back().terminal));
        }
        for (std::size_t i = 0; i < steps.size(); ++i) {
          const rtmba::StepRecord& s = steps[i];
          CHECK(s.action >= 0);
          CHECK(s.action < actions);
          CHECK(s.reward >= rewards.min);
          CHECK(s.reward <= rewards.max);
          REQUIRE(s.next_state.size() == bounds.min.size());
          for (rtmba::State::Index k = 0; k < s.next_state.size(); ++k) {
            CHECK(s.next_state[k] >= bounds.min[k]);
            CHECK(s.next_state[k] <= bounds.max[k]);
          }
          if (i > 0 && steps[i - 1].episode == s.episode) {
            CHECK(s.step == steps[i - 1].step + 1);
            CHECK(!steps[i - 1].terminal);
          } else {
            CHECK(s.step == 0);
          }
        }
        ++runs;
      }
    }
  }
  // Every environment ran under at least the five learning families (six configurations).
  CHECK(runs >= 6 * static_cast<int>(r.envs.size()));
}
