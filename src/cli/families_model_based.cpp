// SPDX-License-Identifier: MIT
// The model-based agent families texplore, modelbased and rmax (the reference's agents of those
// names): a model (the TEXPLORE random forest or the R-Max tabular model) and a planner (value
// iteration, policy iteration, prioritized sweeping or UCT), sequential or threaded (RTMBA),
// assembled by rtmba/agent/texplore.hpp.
//
// Each model and each planner is one "choice" struct below, listed in ModelChoices or
// PlannerChoices: its names, the options it takes, its config fields and how to build it. To
// add a planner: one struct and its name in PlannerChoices (plus its tests).
#include <algorithm>
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>

#include <rtmba/agent/texplore.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/model/known_reward.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/model/tabular_model.hpp>
#include <rtmba/planner/policy_iteration.hpp>
#include <rtmba/planner/prioritized_sweeping.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/planner/value_iteration.hpp>

#include "cli/bind_agent.hpp"
#include "cli/registry.hpp"
#include "cli/text.hpp"

namespace rtmba::cli {
namespace {

using Json = nlohmann::ordered_json;

// Where each option's value goes in TexploreOptions, the agent the forest and UCT are built
// from (the other options the builders read themselves).
using Into = void (*)(const RunConfig&, TexploreOptions&);
const std::array<std::pair<std::string_view, Into>, 13> kTexploreFields{{
    {"--gamma", [](const RunConfig& c, TexploreOptions& o) { o.uct.gamma = c.real("--gamma"); }},
    {"--lambda", [](const RunConfig& c, TexploreOptions& o) { o.uct.lambda = c.real("--lambda"); }},
    {"--max-depth",
     [](const RunConfig& c, TexploreOptions& o) { o.uct.max_depth = c.int32("--max-depth"); }},
    {"--root-tries",
     [](const RunConfig& c, TexploreOptions& o) { o.uct.root_tries = c.int32("--root-tries"); }},
    {"--uct-query",
     [](const RunConfig& c, TexploreOptions& o) {
       o.uct.query =
           c.text("--uct-query") == "center" ? QueryPoint::kCellCenter : QueryPoint::kActual;
     }},
    {"--initial-values",
     [](const RunConfig& c, TexploreOptions& o) {
       o.initial_values = c.text("--initial-values") == "bound" ? InitialValues::kReturnBound
                                                                : InitialValues::kOptimistic;
     }},
    {"--actrate", [](const RunConfig& c,
                     TexploreOptions& o) { o.seconds_per_step = 1.0 / c.real("--actrate"); }},
    {"--planner-threads",
     [](const RunConfig& c, TexploreOptions& o) {
       o.planner_threads = c.int32("--planner-threads");
     }},
    {"--ucb-constant",
     [](const RunConfig& c, TexploreOptions& o) {
       if (c.has("--ucb-constant")) {
         o.uct.ucb_constant = c.real("--ucb-constant");
       }
     }},
    {"--nmodels",
     [](const RunConfig& c, TexploreOptions& o) { o.forest.num_trees = c.int32("--nmodels"); }},
    {"--instance-probability",
     [](const RunConfig& c, TexploreOptions& o) {
       o.forest.instance_probability = c.real("--instance-probability");
     }},
    {"--max-experiences",
     [](const RunConfig& c, TexploreOptions& o) {
       o.forest.max_experiences = static_cast<std::size_t>(c.integer("--max-experiences"));
     }},
    {"--max-cells",
     [](const RunConfig& c, TexploreOptions& o) { o.uct.max_cells = c.integer("--max-cells"); }},
}};

TexploreOptions texplore_options(const RunConfig& cfg, std::uint64_t seed) {
  TexploreOptions o;
  for (const auto& [option, into] : kTexploreFields) {
    into(cfg, o);
  }
  o.seed = seed;
  return o;
}

// Each choice lists the options it takes (kOptions: on the config line, in this order) and
// those the agent's settings record (kSettings); both are written from the options'
// declarations (write_options).

// ---- models -----------------------------------------------------------------------------------

struct ForestChoice {
  static constexpr std::array<std::string_view, 1> kNames{"forest"};
  static constexpr std::string_view kType = "RandomForest";
  static constexpr std::array<std::string_view, 3> kOptions{"--nmodels", "--max-experiences",
                                                            "--instance-probability"};
  static constexpr std::array<std::string_view, 3> kSettings = kOptions;

  static RandomForest make(const RunConfig& cfg, const TaskDescription& task, std::uint64_t seed) {
    return make_texplore_model(task, texplore_options(cfg, seed));
  }
};

struct TabularChoice {
  static constexpr std::array<std::string_view, 1> kNames{"tabular"};
  static constexpr std::string_view kType = "TabularModel";
  static constexpr std::array<std::string_view, 2> kOptions{"--m", "--max-experiences"};
  static constexpr std::array<std::string_view, 2> kSettings = kOptions;

  static TabularModel make(const RunConfig& cfg,
                           const TaskDescription& task,
                           std::uint64_t /*seed*/) {
    TabularModelConfig tc;
    tc.known_threshold = cfg.int32("--m");
    tc.gamma = cfg.real("--gamma");
    tc.max_experiences = static_cast<std::size_t>(cfg.integer("--max-experiences"));
    return {task.grid, task.num_actions, task.rewards, tc};
  }
};

using ModelChoices = std::tuple<ForestChoice, TabularChoice>;

// ---- planners ---------------------------------------------------------------------------------

// A planner that runs to its own convergence every step (value iteration, policy iteration,
// prioritized sweeping): it takes --gamma and a seed, no options of its own and no budget.
template <template <class> class Planner, class Config>
struct ExactPlannerChoice {
  static constexpr bool kThreaded = false;  // threaded only with --threaded
  static constexpr std::array<std::string_view, 0> kOptions{};
  static constexpr std::array<std::string_view, 0> kSettings{};

  template <Model M>
  static Planner<M> make(const RunConfig& cfg, const TaskDescription& task, std::uint64_t seed) {
    Config c;
    c.gamma = cfg.real("--gamma");
    c.seed = derive_seed(seed, kPlannerSeedStream);
    return Planner<M>(task.grid, task.num_actions, c);
  }

  // Runs to convergence (a stable policy, an empty queue): the planner's own budget.
  static Budget budget(const RunConfig& /*cfg*/, Json& /*description*/) { return Budget{}; }
};

struct ValueIterationChoice : ExactPlannerChoice<ValueIteration, ValueIterationConfig> {
  static constexpr std::array<std::string_view, 2> kNames{"vi", "valueiteration"};
  static constexpr std::string_view kType = "ValueIteration";
};

// Policy iteration to a stable policy every step (the reference's "pi").
struct PolicyIterationChoice : ExactPlannerChoice<PolicyIteration, PolicyIterationConfig> {
  static constexpr std::array<std::string_view, 3> kNames{"pi", "policyiteration",
                                                          "policy-iteration"};
  static constexpr std::string_view kType = "PolicyIteration";
};

// Prioritized sweeping until its queue is empty every step (the reference's "sweeping").
struct PrioritizedSweepingChoice
    : ExactPlannerChoice<PrioritizedSweeping, PrioritizedSweepingConfig> {
  static constexpr std::array<std::string_view, 3> kNames{"sweeping", "prioritizedsweeping",
                                                          "prioritized-sweeping"};
  static constexpr std::string_view kType = "PrioritizedSweeping";
};

struct UctChoice {
  static constexpr std::array<std::string_view, 1> kNames{"uct"};
  static constexpr std::string_view kType = "UCT";
  static constexpr bool kThreaded = false;
  static constexpr std::array<std::string_view, 9> kOptions{
      "--actrate",        "--lambda",   "--max-depth",    "--root-tries", "--uct-query",
      "--initial-values", "--rollouts", "--ucb-constant", "--max-cells"};
  // --rollouts is the budget's (budget()); the constant is derived unless given.
  static constexpr std::array<std::string_view, 6> kSettings{
      "--lambda", "--max-depth", "--root-tries", "--uct-query", "--initial-values", "--actrate"};

  template <Model M>
  static UCT<M> make(const RunConfig& cfg, const TaskDescription& task, std::uint64_t seed) {
    return make_texplore_planner<M>(task, texplore_options(cfg, seed));
  }

  // 1/actrate s of rollouts per step, or --rollouts N (reproducible bit for bit).
  static Budget budget(const RunConfig& cfg, Json& description) {
    if (const auto n = cfg.maybe_integer("--rollouts")) {
      description = {{"rollouts", *n}};
      return Budget::iterations_only(*n);
    }
    const double seconds = 1.0 / cfg.real("--actrate");
    description = {{"seconds", seconds}};
    return Budget::seconds(seconds);
  }
};

// RTMBA: UCT in background threads (the reference's parallel / real-time UCT).
struct ParallelUctChoice : UctChoice {
  static constexpr std::array<std::string_view, 4> kNames{"parallel-uct", "paralleluct",
                                                          "realtimeuct", "realtime-uct"};
  static constexpr bool kThreaded = true;
};

using PlannerChoices = std::tuple<ValueIterationChoice,
                                  PolicyIterationChoice,
                                  PrioritizedSweepingChoice,
                                  UctChoice,
                                  ParallelUctChoice>;

// ---- lookups over the choices -----------------------------------------------------------------

template <class Choices>
std::vector<std::string> choice_names() {
  std::vector<std::string> names;
  std::apply(
      [&](auto... c) {
        ((names.insert(names.end(), decltype(c)::kNames.begin(), decltype(c)::kNames.end())), ...);
      },
      Choices{});
  return names;
}

// Calls f(choice) for the choice named `name` (any of its names); false if none is.
template <class Choices, class F>
bool with_choice(const std::string& name, F&& f) {
  bool found = false;
  const auto visit = [&](auto c) {
    for (std::string_view n : decltype(c)::kNames) {
      if (!found && n == name) {
        found = true;
        f(c);
      }
    }
  };
  std::apply([&](auto... c) { (visit(c), ...); }, Choices{});
  return found;
}

template <class Choices>
std::vector<std::string> choices_taking(std::string_view option) {
  std::vector<std::string> names;
  const auto visit = [&](auto c) {
    for (std::string_view o : decltype(c)::kOptions) {
      if (o == option) {
        names.emplace_back(decltype(c)::kNames[0]);
      }
    }
  };
  std::apply([&](auto... c) { (visit(c), ...); }, Choices{});
  return names;
}

// Every option some choice takes, each once, in the choices' order.
template <class Choices>
std::vector<std::string> all_options() {
  std::vector<std::string> names;
  const auto visit = [&](auto c) {
    for (std::string_view o : decltype(c)::kOptions) {
      if (std::find(names.begin(), names.end(), o) == names.end()) {
        names.emplace_back(o);
      }
    }
  };
  std::apply([&](auto... c) { (visit(c), ...); }, Choices{});
  return names;
}

// A model-based family: its name and its default model and planner.
struct ModelBased {
  std::string name;
  std::string default_model;    // --model unless given
  std::string default_planner;  // --planner unless given

  [[nodiscard]] std::string effective_model(const RunConfig& cfg) const {
    return cfg.text("--model").empty() ? default_model : cfg.text("--model");
  }

  // The canonical name (the first of the choice's names).
  [[nodiscard]] std::string effective_planner(const RunConfig& cfg) const {
    std::string out = cfg.text("--planner").empty() ? default_planner : cfg.text("--planner");
    with_choice<PlannerChoices>(out, [&](auto c) { out = decltype(c)::kNames[0]; });
    return out;
  }

  [[nodiscard]] bool threaded(const RunConfig& cfg) const {
    bool t = cfg.flag("--threaded");
    with_choice<PlannerChoices>(effective_planner(cfg),
                                [&](auto c) { t = t || decltype(c)::kThreaded; });
    return t;
  }

  [[nodiscard]] bool model_takes(const RunConfig& cfg, std::string_view option) const {
    const auto names = choices_taking<ModelChoices>(option);
    return std::find(names.begin(), names.end(), effective_model(cfg)) != names.end();
  }

  [[nodiscard]] bool planner_takes(const RunConfig& cfg, std::string_view option) const {
    const auto names = choices_taking<PlannerChoices>(option);
    return std::find(names.begin(), names.end(), effective_planner(cfg)) != names.end();
  }

  [[nodiscard]] Trial build(
      const RunConfig& cfg, BuiltEnv env, std::uint64_t seed, int trial, Json settings) const {
    TaskDescription task = planning_task(cfg, env.env);
    settings["agent"] = {{"family", name}, {"model", effective_model(cfg)}};
    // --known-reward: the planners see the task's reward function instead of the learned one.
    const bool known = cfg.flag("--known-reward");
    if (known && !env.known_reward) {
      throw UsageError("--known-reward: --env " + cfg.env +
                       " gives no reward function (the car tasks do)");
    }
    if (planner_takes(cfg, "--initial-values") && cfg.text("--initial-values") == "bound") {
      if (!env.return_bound) {
        throw UsageError("--initial-values bound: --env " + cfg.env +
                         " gives no bound on its returns (the car tasks do)");
      }
      task.return_bound = env.return_bound;
    }
    std::optional<Trial> out;
    with_choice<ModelChoices>(effective_model(cfg), [&](auto mc) {
      using MC = decltype(mc);
      settings["agent"]["known_reward"] = known;
      write_options(cfg, MC::kSettings, settings["agent"]);
      KnownReward model(MC::make(cfg, task, seed), known ? env.known_reward : RewardFunction{});
      using M = decltype(model);
      with_choice<PlannerChoices>(effective_planner(cfg), [&](auto pc) {
        using PC = decltype(pc);
        settings["agent"]["planner"] = effective_planner(cfg);
        settings["agent"]["gamma"] = cfg.real("--gamma");
        settings["agent"]["state_space"] = describe(task.grid);
        write_options(cfg, PC::kSettings, settings["agent"]);
        auto planner = PC::template make<M>(cfg, task, seed);
        AgentRun run{threaded(cfg), Budget{}, nullptr, seed, trial};
        if (!run.threaded) {
          run.budget = PC::budget(cfg, run.budget_settings);
        }
        out =
            bind_agent(cfg, run, std::move(env), task, std::move(model), std::move(planner),
                       std::move(settings), std::string(MC::kType) + ", " + std::string(PC::kType));
      });
    });
    if (!out) {
      throw UsageError("--agent " + name + ": no model " + effective_model(cfg) + " with planner " +
                       effective_planner(cfg));
    }
    return std::move(*out);
  }

  [[nodiscard]] FamilyEntry entry(std::string help) const {
    const ModelBased self = *this;
    FamilyEntry f;
    f.name = name;
    f.help = std::move(help);
    const auto threaded_fn = [self](const RunConfig& cfg) { return self.threaded(cfg); };
    f.options = learning_options(threaded_fn);
    // Value iteration, UCT (with its derived exploration constant) and R-Max's tabular model
    // all need a discount below 1.
    for (EntryOption& o : f.options) {
      if (o.name == "--gamma") {
        o.limit = limits::kDiscountBelowOne;
      }
    }
    f.options.push_back({"--model", {}, {}});
    f.options.push_back({"--known-reward", {}, {}});
    f.options.push_back({"--planner", {}, {}});
    // Each choice's options apply where that choice is made.
    for (const std::string& o : all_options<PlannerChoices>()) {
      if (o == "--actrate") {  // also the rate of a threaded agent
        f.options.push_back({o,
                             [self](const RunConfig& cfg) {
                               return self.planner_takes(cfg, "--actrate") || self.threaded(cfg);
                             },
                             "UCT planners and threaded agents"});
      } else if (o == "--rollouts") {  // a threaded agent plans for its tick
        f.options.push_back({o,
                             [self](const RunConfig& cfg) {
                               return self.planner_takes(cfg, "--rollouts") && !self.threaded(cfg);
                             },
                             "the sequential UCT planner (--planner uct; a threaded agent plans "
                             "for 1/actrate s)"});
      } else {
        f.options.push_back(
            {o, [self, o](const RunConfig& cfg) { return self.planner_takes(cfg, o); },
             "the UCT planners (--planner " + join_or(choices_taking<PlannerChoices>(o)) + ")"});
      }
    }
    for (const std::string& o : all_options<ModelChoices>()) {
      f.options.push_back({o, [self, o](const RunConfig& cfg) { return self.model_takes(cfg, o); },
                           "--model " + join_or(choices_taking<ModelChoices>(o))});
    }
    f.threaded = threaded_fn;
    f.config_fields = [self](const RunConfig& cfg, Json& j) {
      j["model"] = self.effective_model(cfg);
      j["planner"] = self.effective_planner(cfg);
      write_options(cfg, std::array<std::string_view, 3>{"--gamma", "--nstates", "--known-reward"},
                    j);
      with_choice<PlannerChoices>(self.effective_planner(cfg),
                                  [&](auto c) { write_options(cfg, decltype(c)::kOptions, j); });
      with_choice<ModelChoices>(self.effective_model(cfg),
                                [&](auto c) { write_options(cfg, decltype(c)::kOptions, j); });
    };
    f.build = [self](const RunConfig& cfg, BuiltEnv env, std::uint64_t seed, int trial,
                     Json settings) {
      return self.build(cfg, std::move(env), seed, trial, std::move(settings));
    };
    return f;
  }
};

std::vector<OptionSpec> model_based_specs() {
  const std::string group = "Model-based";
  return {
      OptionSpec{.name = "--model",
                 .kind = OptionKind::kText,
                 .group = group,
                 .help = join(choice_names<ModelChoices>(), "|") +
                         " (default: tabular for rmax, else the random forest)",
                 .choices = choice_names<ModelChoices>()},
      OptionSpec{.name = "--planner",
                 .kind = OptionKind::kText,
                 .group = group,
                 .help = "vi (value iteration to convergence every step), pi (policy iteration "
                         "to a stable policy every step; aliases policyiteration, "
                         "policy-iteration), sweeping (prioritized sweeping until its queue is "
                         "empty every step; aliases prioritizedsweeping, prioritized-sweeping), "
                         "uct (sequential: model "
                         "update, then 1/actrate s or --rollouts of UCT), parallel-uct (RTMBA: UCT "
                         "in background threads; aliases paralleluct, realtimeuct, "
                         "realtime-uct); default: parallel-uct for texplore, vi for modelbased "
                         "and rmax",
                 .choices = choice_names<PlannerChoices>()},
      OptionSpec{.name = "--rollouts",
                 .kind = OptionKind::kInt64,
                 .group = group,
                 .help = "sequential UCT: this many rollouts per step instead of 1/actrate s (an "
                         "iteration budget: the run is reproducible bit for bit from --seed)",
                 .optional = true,
                 .limit = limits::kRolloutsPerStep},
      OptionSpec{.name = "--max-cells",
                 .kind = OptionKind::kInt64,
                 .group = group,
                 .help = "the most cells UCT's value table holds, 0: every cell written (memory "
                         "grows with the cells visited, not the grid); beyond, the least recently "
                         "written 1/16 are evicted and start again from their initial values "
                         "(docs/models.md#planning-memory); the episode lines count "
                         "planner.table_cells and planner.table_evicted",
                 .default_integer = 0,
                 .limit = limits::kMaxCells},
      OptionSpec{.name = "--lambda",
                 .kind = OptionKind::kReal,
                 .group = group,
                 .help = "UCT eligibility-trace lambda",
                 .default_real = kDefaultUctLambda,
                 .limit = limits::kProbability},
      OptionSpec{.name = "--max-depth",
                 .kind = OptionKind::kInt,
                 .group = group,
                 .help = "UCT's rollout depth: a rollout simulates max-depth + 1 steps, then "
                         "takes the best value of the cell it reached (200: the car's 10-s "
                         "episode at 20 Hz; --preset car-lag: 20)",
                 .default_integer = UCTConfig{}.max_depth,
                 .limit = limits::kRolloutDepth,
                 .study = true},
      OptionSpec{.name = "--root-tries",
                 .kind = OptionKind::kInt,
                 .group = group,
                 .help = "UCT: each plan from a new state starts with this many rollouts per "
                         "action that take the actions in turn at the root (then UCB1), so every "
                         "action's value at the current state is re-estimated at every step (a "
                         "small --ucb-constant otherwise stops trying an action whose value fell "
                         "behind, which then keeps an old model's value); 0: UCB1 from the first "
                         "rollout, as the reference (--preset car-lag: 5)",
                 .default_integer = UCTConfig{}.root_tries,
                 .limit = limits::kRootTries,
                 .study = true},
      OptionSpec{.name = "--uct-query",
                 .kind = OptionKind::kText,
                 .group = group,
                 .help = "where UCT's rollouts query the model: actual (at the real-valued "
                         "rollout state; the default) or center (at the centre of its grid cell, "
                         "the change added to the real-valued state, as the reference; wrong by "
                         "up to half a cell, which on a coarse --nstates grid stops learning)",
                 .default_text = "actual",
                 .choices = {"actual", "center"},
                 .study = true},
      OptionSpec{.name = "--initial-values",
                 .kind = OptionKind::kText,
                 .group = group,
                 .help = "where UCT's value table starts a cell not yet visited: optimistic (at "
                         "0 to 0.01, as the reference: above every return when the rewards are "
                         "negative, so every unvisited cell looks as good as the goal) or bound "
                         "(at the task's upper bound on the return from the cell's centre, plus "
                         "the same draw: the car's return if the velocity error closed as fast as "
                         "the pedals allow; still optimistic, but a cell far from the target "
                         "starts below one near it; --preset car-lag: bound)",
                 .default_text = "optimistic",
                 .choices = {"optimistic", "bound"},
                 .study = true},
      OptionSpec{.name = "--nmodels",
                 .kind = OptionKind::kInt,
                 .group = group,
                 .help = "forest: trees per forest",
                 .default_integer = kDefaultNumTrees,
                 .limit = limits::kForestTrees},
      OptionSpec{.name = "--instance-probability",
                 .kind = OptionKind::kReal,
                 .group = group,
                 .help = "forest: the probability that each tree learns an experience (bagging; "
                         "one tree does if none drew it)",
                 .default_real = kDefaultInstanceProbability,
                 .limit = limits::kProbability},
      OptionSpec{.name = "--m",
                 .kind = OptionKind::kInt,
                 .group = group,
                 .help = "tabular (R-Max): visits before a state-action is known",
                 .default_integer = kDefaultKnownThreshold,
                 .limit = limits::kKnownThreshold},
      OptionSpec{.name = "--known-reward",
                 .kind = OptionKind::kFlag,
                 .group = group,
                 .help = "plan with the task's own reward function (the car's -10 |v - v*|) "
                         "instead of the learned reward (--preset car and car-lag set it; paper: "
                         "learned, as in the paper)"},
      OptionSpec{.name = "--ucb-constant",
                 .kind = OptionKind::kReal,
                 .group = group,
                 .help = "UCT's exploration constant c in Q + c sqrt(ln N / n) (default: the "
                         "reference's 2 max(reward span, 1) / (1 - gamma); --preset car-lag: 10)",
                 .optional = true,
                 .limit = limits::kUcbConstant},
  };
}

}  // namespace

void add_model_based_families(Registry& registry) {
  registry.add_family(
      ModelBased{"texplore", "forest", "parallel-uct"}.entry(
          "TEXPLORE: random forest + UCT, run by RTMBA (threaded) unless --planner says"),
      model_based_specs());
  registry.add_family(
      ModelBased{"rmax", "tabular", "vi"}.entry("R-Max: the tabular model + value iteration"));
  registry.add_family(
      ModelBased{"modelbased", "forest", "vi"}.entry("the random forest + value iteration"));
}

}  // namespace rtmba::cli
