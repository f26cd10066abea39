// SPDX-License-Identifier: MIT
// The presets of `rtmba run --preset`: paper (the reference's agent), car and car-lag (the best
// settings measured on the car, without and with the brake lag), many-features (the best measured
// on tasks of 6 to 14 features). Their UCT values come from the
// library's TexploreOptions::paper(), car() and car_lag(), so the two cannot drift; the parts
// that are not TexploreOptions fields (the known reward, the brake's position) are listed here.
#include <algorithm>
#include <string>
#include <vector>

#include <rtmba/agent/texplore.hpp>

#include "cli/explore_names.hpp"
#include "cli/registry.hpp"
#include "cli/text.hpp"

namespace rtmba::cli {
namespace {

// The options a preset sets on UCT, as the command line writes them.
std::vector<PresetValue> uct_values(const TexploreOptions& o) {
  return {{"--ucb-constant", o.uct.ucb_constant ? format_number(*o.uct.ucb_constant) : ""},
          {"--max-depth", format_number(o.uct.max_depth)},
          {"--initial-values", o.initial_values == InitialValues::kReturnBound    ? "bound"
                               : o.initial_values == InitialValues::kLowestReturn ? "lowest"
                                                                                  : "optimistic"},
          {"--root-tries", format_number(o.uct.root_tries)},
          {"--max-new-cells", format_number(o.uct.max_new_cells)},
          {"--root-min-rollouts", format_number(o.uct.root_min_rollouts)},
          {"--plan-ahead", o.plan_ahead ? "true" : "false"}};
}

}  // namespace

std::vector<PresetValue> texplore_preset_values(bool known_reward,
                                                bool brake_position,
                                                const TexploreOptions& o) {
  std::vector<PresetValue> v = {{"--known-reward", known_reward ? "true" : "false"},
                                {"--brake-position", brake_position ? "true" : "false"}};
  const std::vector<PresetValue> uct = uct_values(o);
  v.insert(v.end(), uct.begin(), uct.end());
  if (o.explore != TexploreOptions{}.explore) {
    const std::string mode = explore_name(o.explore);
    const auto explores = [mode](const Registry& registry, const RunConfig& cfg) {
      const FamilyEntry* family = registry.family(cfg.agent);
      return family != nullptr && family->explores && family->explores(cfg, mode);
    };
    v.push_back({"--explore", mode, explores});
    if (o.explore == ExploreMode::kVarianceNovelty) {
      v.push_back({"--v", format_number(o.variance_bonus), explores});
      v.push_back({"--n", format_number(o.novelty_bonus), explores});
    } else if (o.explore == ExploreMode::kEpsilonGreedy) {
      v.push_back({"--epsilon", format_number(o.epsilon), explores});
    }
  }
  return v;
}

namespace {

// The car presets were measured with TEXPLORE (RTMBA) on the car; other agents keep the paper's.
bool texplore_on_car(const Registry& registry, const RunConfig& cfg, bool lag) {
  const EnvEntry* env = registry.env(cfg.env);
  return cfg.agent == "texplore" && env != nullptr &&
         std::find(env->traits.begin(), env->traits.end(), "car-velocity") != env->traits.end() &&
         cfg.flag("--lag") == lag;
}

}  // namespace

void add_builtin_presets(Registry& registry) {
  registry.add_preset(
      {"paper",
       "the reference's agent as the paper evaluates it (the learned reward, UCB constant "
       "2 max(reward span, 1) / (1 - gamma), rollouts of 201 steps, optimistic initial values); "
       "the default except for texplore on the car",
       texplore_preset_values(false, false, TexploreOptions::paper()),
       {}});
  registry.add_preset(
      {"car",
       "the best setting measured for texplore on the car without the brake lag: plan with the "
       "task's own reward (--known-reward); the default for texplore on a car task without --lag",
       texplore_preset_values(true, false, TexploreOptions::car()),
       [](const Registry& r, const RunConfig& cfg) { return texplore_on_car(r, cfg, false); }});
  registry.add_preset(
      {"car-lag",
       "the best setting measured for texplore on the car with the brake lag: --known-reward "
       "--ucb-constant 10 --max-depth 20 --brake-position --initial-values bound --root-tries 5; "
       "the default for texplore on a car task with --lag",
       texplore_preset_values(true, true, TexploreOptions::car_lag()),
       [](const Registry& r, const RunConfig& cfg) { return texplore_on_car(r, cfg, true); }});
  registry.add_preset(
      {"many-features",
       "the best setting measured for texplore on planar arms of 6, 10 and 14 state features: "
       "--initial-values lowest --max-new-cells 100 --explore variancenovelty --n 0.05 "
       "(docs/models.md#many-features); never the default",
       texplore_preset_values(false, false, TexploreOptions::many_features()),
       {}});
}

}  // namespace rtmba::cli
