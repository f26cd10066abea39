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
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>

#include <rtmba/agent/action_history.hpp>
#include <rtmba/agent/texplore.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/model/known_reward.hpp>
#include <rtmba/model/m5_forest.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/model/tabular_model.hpp>
#include <rtmba/planner/policy_iteration.hpp>
#include <rtmba/planner/prioritized_sweeping.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/planner/value_iteration.hpp>

#include "cli/bind_agent.hpp"
#include "cli/explore_names.hpp"
#include "cli/registry.hpp"
#include "cli/text.hpp"

namespace rtmba::cli {
namespace {

using Json = nlohmann::ordered_json;

// Where each option's value goes in TexploreOptions, the agent the forest and UCT are built
// from (the other options the builders read themselves).
using Into = void (*)(const RunConfig&, TexploreOptions&);
const std::array<std::pair<std::string_view, Into>, 21> kTexploreFields{{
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
    {"--out-of-bounds",
     [](const RunConfig& c, TexploreOptions& o) {
       o.uct.out_of_bounds =
           c.text("--out-of-bounds") == "clamp" ? OutOfBounds::kClamp : OutOfBounds::kSelfLoop;
     }},
    {"--initial-values",
     [](const RunConfig& c, TexploreOptions& o) {
       const std::string v = c.text("--initial-values");
       o.initial_values = v == "bound"    ? InitialValues::kReturnBound
                          : v == "lowest" ? InitialValues::kLowestReturn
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
    {"--combo",
     [](const RunConfig& c, TexploreOptions& o) {
       const std::string& m = c.text("--combo");
       o.forest.combo = m == "best"       ? ForestCombo::kBest
                        : m == "separate" ? ForestCombo::kSeparate
                                          : ForestCombo::kAverage;
     }},
    {"--epsilon", [](const RunConfig& c, TexploreOptions& o) { o.epsilon = c.real("--epsilon"); }},
    {"--v",
     [](const RunConfig& c, TexploreOptions& o) {
       // --b is the reference's other name for --v.
       o.variance_bonus = c.has("--b") ? c.real("--b") : c.real("--v");
     }},
    {"--n", [](const RunConfig& c, TexploreOptions& o) { o.novelty_bonus = c.real("--n"); }},
    {"--max-cells",
     [](const RunConfig& c, TexploreOptions& o) { o.uct.max_cells = c.integer("--max-cells"); }},
    {"--max-new-cells",
     [](const RunConfig& c, TexploreOptions& o) {
       o.uct.max_new_cells = c.int32("--max-new-cells");
     }},
    {"--root-min-rollouts",
     [](const RunConfig& c, TexploreOptions& o) {
       o.uct.root_min_rollouts = c.int32("--root-min-rollouts");
     }},
    {"--plan-ahead",
     [](const RunConfig& c, TexploreOptions& o) { o.plan_ahead = c.flag("--plan-ahead"); }},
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
  static constexpr std::array<std::string_view, 6> kOptions{
      "--nmodels",  "--max-experiences", "--instance-probability",
      "--reltrans", "--abstrans",        "--combo"};
  static constexpr std::array<std::string_view, 6> kSettings = kOptions;

  static RandomForest make(const RunConfig& cfg, const TaskDescription& task, std::uint64_t seed) {
    TexploreOptions o = texplore_options(cfg, seed);
    // Relative transitions (--reltrans) unless --abstrans: the reference's reltrans default.
    o.forest.relative = !cfg.flag("--abstrans");
    return make_texplore_model(task, o);
  }
};

// M5 model trees (the reference's m5tree): a linear model at each leaf; --nmodels trees per
// forest, bagged as the random forest's.
struct M5TreeChoice {
  static constexpr std::array<std::string_view, 1> kNames{"m5tree"};
  static constexpr std::string_view kType = "M5Forest";
  static constexpr std::array<std::string_view, 2> kOptions{"--nmodels", "--instance-probability"};
  static constexpr std::array<std::string_view, 2> kSettings = kOptions;

  static M5Forest make(const RunConfig& cfg, const TaskDescription& task, std::uint64_t seed) {
    M5ForestConfig mc;
    mc.num_trees = cfg.int32("--nmodels");
    mc.instance_probability = cfg.real("--instance-probability");
    mc.seed = derive_seed(seed, kModelSeedStream);
    return {task.num_features(), task.num_actions, task.bounds, task.rewards, mc};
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

using ModelChoices = std::tuple<ForestChoice, M5TreeChoice, TabularChoice>;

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
  static constexpr std::array<std::string_view, 13> kOptions{
      "--actrate",      "--lambda",        "--max-depth",      "--root-tries",
      "--uct-query",    "--out-of-bounds", "--initial-values", "--rollouts",
      "--ucb-constant", "--max-cells",     "--max-new-cells",  "--root-min-rollouts",
      "--plan-ahead"};
  // --rollouts is the budget's (budget()); the constant is derived unless given.
  static constexpr std::array<std::string_view, 7> kSettings{
      "--lambda",        "--max-depth",      "--root-tries", "--uct-query",
      "--out-of-bounds", "--initial-values", "--actrate"};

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

// UCT over states extended with the last --history actions (the reference's PO_ETUCT,
// rtmba/agent/action_history.hpp): the agent, the model and the grid are those of the extended
// state (build_history()).
struct DelayedUctChoice : UctChoice {
  static constexpr std::array<std::string_view, 2> kNames{"delayed-uct", "delayeduct"};
  static constexpr bool kHistory = true;
  static constexpr std::array<std::string_view, 15> kOptions{
      "--actrate",        "--lambda",
      "--max-depth",      "--root-tries",
      "--uct-query",      "--out-of-bounds",
      "--initial-values", "--rollouts",
      "--ucb-constant",   "--max-cells",
      "--max-new-cells",  "--history",
      "--history-key",    "--root-min-rollouts",
      "--plan-ahead"};
  static constexpr std::array<std::string_view, 9> kSettings{
      "--lambda",         "--max-depth", "--root-tries", "--uct-query",  "--out-of-bounds",
      "--initial-values", "--actrate",   "--history",    "--history-key"};
};

// Delayed UCT in background threads (the reference's PO_ParallelETUCT).
struct DelayedParallelUctChoice : DelayedUctChoice {
  static constexpr std::array<std::string_view, 2> kNames{"delayed-parallel-uct",
                                                          "delayedparalleluct"};
  static constexpr bool kThreaded = true;
};

using PlannerChoices = std::tuple<ValueIterationChoice,
                                  PolicyIterationChoice,
                                  PrioritizedSweepingChoice,
                                  UctChoice,
                                  ParallelUctChoice,
                                  DelayedUctChoice,
                                  DelayedParallelUctChoice>;

template <class PC>
inline constexpr bool kTakesHistory = requires {
  requires PC::kHistory;
};

// A function of the task's state called with an extended state: given its first `features`
// features.
template <class R, class... Rest>
std::function<R(const State&, Rest...)> on_task_state(std::function<R(const State&, Rest...)> f,
                                                      int features) {
  if (!f) {
    return f;
  }
  return [f = std::move(f), features](const State& x, Rest... rest) {
    State s(features);
    std::copy(x.begin(), x.begin() + features, s.begin());
    return f(s, rest...);
  };
}

// The task of the model's input with --history N: the state, then N one-hot actions.
TaskDescription history_input_task(const TaskDescription& task, int length) {
  TaskDescription t = task;
  t.bounds = ActionHistory::input_bounds(task.bounds, length, task.num_actions);
  t.grid = ActionHistory::input_grid(task.grid, length, task.num_actions);
  t.return_bound = on_task_state(task.return_bound, task.num_features());
  return t;
}

// The task of the extended state with --history N: the state, then the last N actions.
TaskDescription history_task(const TaskDescription& task, int length, HistoryKey key) {
  TaskDescription t = task;
  t.bounds = ActionHistory::extended_bounds(task.bounds, length, task.num_actions);
  t.grid = ActionHistory::extended_grid(task.grid, length, task.num_actions, key);
  t.return_bound = on_task_state(task.return_bound, task.num_features());
  return t;
}

// bind_agent() for delayed UCT: the agent built for the extended task, run behind an
// ActionHistoryAgent that extends the environment's states of `features` features.
template <Model M, PlannerFor<M> P>
Trial bind_history(const RunConfig& cfg,
                   const AgentRun& run,
                   BuiltEnv env,
                   const TaskDescription& task,
                   int features,
                   M model,
                   P planner,
                   Json settings,
                   const std::string& name) {
  const ActionHistory history(model.length(), task.num_actions);
  if (run.threaded) {
    const int threads = cfg.int32("--planner-threads");
    settings["agent"]["type"] = "ActionHistoryAgent<ThreadedRTMBA<" + name + ">>";
    settings["agent"]["planner_threads"] = threads;
    return bind_trial(
        std::move(env.env),
        [&] {
          return ActionHistoryAgent<ThreadedRTMBA<M, P>>(features, history, [&] {
            ThreadedConfig tc;
            tc.planner_threads = threads;
            tc.epsilon = run.epsilon;
            tc.plan_ahead = run.plan_ahead;
            return assemble_threaded(std::move(model), std::move(planner), task, run.seed, tc);
          });
        },
        run.trial, cfg.episodes, std::move(settings), env.clock);
  }
  settings["agent"]["type"] = "ActionHistoryAgent<SequentialAgent<" + name + ">>";
  if (!run.budget_settings.is_null()) {
    settings["agent"]["budget"] = run.budget_settings;
  }
  return bind_trial(
      std::move(env.env),
      [&] {
        return ActionHistoryAgent<SequentialAgent<M, P>>(features, history, [&] {
          return assemble_sequential(std::move(model), std::move(planner), task, run.seed,
                                     run.budget, run.epsilon);
        });
      },
      run.trial, cfg.episodes, std::move(settings), env.clock);
}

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

  // The canonical --explore: given, else unknown for the tabular model (R-Max's own optimism)
  // and greedy for the forest.
  [[nodiscard]] std::string effective_explore(const RunConfig& cfg) const {
    if (!cfg.text("--explore").empty()) {
      return cfg.text("--explore");
    }
    return effective_model(cfg) == "tabular" ? "unknown" : "greedy";
  }

  // Writes --explore and the options of its mode (the bonus weights, epsilon) into j.
  void write_explore(const RunConfig& cfg, Json& j) const {
    const std::string mode = effective_explore(cfg);
    j["explore"] = mode;
    if (mode == "variancenovelty") {
      j["v"] = cfg.has("--b") ? cfg.real("--b") : cfg.real("--v");
      j["n"] = cfg.real("--n");
    } else if (mode == "epsilongreedy") {
      write_options(cfg, std::array<std::string_view, 1>{"--epsilon"}, j);
    }
  }

  // Whether this configuration explores with the mode `explore`: the tabular model only as
  // R-Max does (unknown, its own optimistic values); the forests (forest, m5tree) every way, the
  // bonuses (unknown, variancenovelty) through an Exploration model.
  [[nodiscard]] bool explores_with(const RunConfig& cfg, ExploreMode explore) const {
    return effective_model(cfg) != "tabular" || explore == ExploreMode::kUnknown;
  }

  [[nodiscard]] bool threaded(const RunConfig& cfg) const {
    bool t = cfg.flag("--threaded");
    with_choice<PlannerChoices>(effective_planner(cfg),
                                [&](auto c) { t = t || decltype(c)::kThreaded; });
    return t;
  }

  // Whether the planning threads plan ahead of the action (--plan-ahead, where it applies).
  [[nodiscard]] bool plans_ahead(const RunConfig& cfg) const {
    return planner_takes(cfg, "--plan-ahead") && threaded(cfg) && cfg.flag("--plan-ahead");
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
    // --history N (delayed UCT): the model learns from the state and the last N actions one-hot.
    const int history = planner_takes(cfg, "--history") ? cfg.int32("--history") : 0;
    const HistoryKey history_key =
        planner_takes(cfg, "--history-key") && cfg.text("--history-key") == "none"
            ? HistoryKey::kNone
            : HistoryKey::kFull;
    if (history_key == HistoryKey::kNone && cfg.text("--uct-query") == "center") {
      throw UsageError(
          "--history-key none with --uct-query center: a cell's centre carries no action "
          "history when the table does not key on it; query the model at the actual state "
          "(--uct-query actual)");
    }
    const TaskDescription model_task = history > 0 ? history_input_task(task, history) : task;
    RewardFunction reward = known ? env.known_reward : RewardFunction{};
    if (history > 0) {
      reward = on_task_state(std::move(reward), task.num_features());
    }
    if (cfg.has("--b") && cfg.has("--v")) {
      throw UsageError("--b and --v: --b is another name for --v, give one of them");
    }
    const std::string explore = effective_explore(cfg);
    TexploreOptions options = texplore_options(cfg, seed);
    options.explore = explore_mode(explore);
    // The tabular model's R-Max values are its own: it is not wrapped.
    const bool wrap = effective_model(cfg) != "tabular" && needs_exploration_model(options);
    if (!explores_with(cfg, options.explore)) {
      throw UsageError("--explore " + explore +
                       ": --model tabular explores as R-Max does (--explore unknown, its own "
                       "optimistic values for state-actions visited fewer than --m times)");
    }
    std::optional<Trial> out;
    with_choice<ModelChoices>(effective_model(cfg), [&](auto mc) {
      using MC = decltype(mc);
      settings["agent"]["known_reward"] = known;
      write_options(cfg, MC::kSettings, settings["agent"]);
      write_explore(cfg, settings["agent"]);
      KnownReward inner(MC::make(cfg, model_task, seed), reward);
      const auto plan_with = [&](auto model, const std::string& model_type) {
        using M = decltype(model);
        with_choice<PlannerChoices>(effective_planner(cfg), [&](auto pc) {
          using PC = decltype(pc);
          settings["agent"]["planner"] = effective_planner(cfg);
          settings["agent"]["gamma"] = cfg.real("--gamma");
          // Delayed UCT plans on the grid of the extended state.
          const TaskDescription planning =
              kTakesHistory<PC> ? history_task(task, history, history_key) : task;
          settings["agent"]["state_space"] = describe(planning.grid);
          write_options(cfg, PC::kSettings, settings["agent"]);
          AgentRun run{threaded(cfg), Budget{}, nullptr, seed, trial};
          run.epsilon = agent_epsilon(options);
          run.plan_ahead = options.plan_ahead;
          if (!run.threaded) {
            run.budget = PC::budget(cfg, run.budget_settings);
          }
          if constexpr (kTakesHistory<PC>) {
            using HM = HistoryModel<M>;
            HM hm(std::move(model), task.num_features(), history, task.num_actions);
            auto planner = PC::template make<HM>(cfg, planning, seed);
            out = bind_history(cfg, run, std::move(env), planning, task.num_features(),
                               std::move(hm), std::move(planner), std::move(settings),
                               "History<" + model_type + ">, " + std::string(PC::kType));
          } else {
            auto planner = PC::template make<M>(cfg, task, seed);
            out = bind_agent(cfg, run, std::move(env), task, std::move(model), std::move(planner),
                             std::move(settings), model_type + ", " + std::string(PC::kType));
          }
        });
      };
      if constexpr (!std::is_same_v<MC, TabularChoice>) {
        if (wrap) {
          plan_with(make_exploration_model(std::move(inner), model_task, options),
                    "Exploration<" + std::string(MC::kType) + ">");
          return;
        }
      }
      plan_with(std::move(inner), std::string(MC::kType));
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
    f.explores = [self](const RunConfig& cfg, const std::string& explore) {
      return self.explores_with(cfg, explore_mode(explore));
    };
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
    f.options.push_back({"--explore", {}, {}});
    for (const char* o : {"--v", "--b", "--n"}) {
      f.options.push_back({o,
                           [self](const RunConfig& cfg) {
                             return self.effective_explore(cfg) == "variancenovelty";
                           },
                           "--explore variancenovelty"});
    }
    f.options.push_back(
        {"--epsilon",
         [self](const RunConfig& cfg) { return self.effective_explore(cfg) == "epsilongreedy"; },
         "--explore epsilongreedy (and the model-free agents)"});
    // Each choice's options apply where that choice is made.
    for (const std::string& o : all_options<PlannerChoices>()) {
      if (o == "--actrate") {  // also the rate of a threaded agent
        f.options.push_back({o,
                             [self](const RunConfig& cfg) {
                               return self.planner_takes(cfg, "--actrate") || self.threaded(cfg);
                             },
                             "UCT planners and threaded agents"});
      } else if (o == "--plan-ahead") {  // the planning threads plan ahead of the action
        f.options.push_back({o,
                             [self](const RunConfig& cfg) {
                               return self.planner_takes(cfg, "--plan-ahead") && self.threaded(cfg);
                             },
                             "the threaded UCT planners (--planner parallel-uct or "
                             "delayed-parallel-uct)"});
      } else if (o == "--rollouts") {  // a threaded agent plans for its tick
        f.options.push_back({o,
                             [self](const RunConfig& cfg) {
                               return self.planner_takes(cfg, "--rollouts") && !self.threaded(cfg);
                             },
                             "the sequential UCT planner (--planner uct; a threaded agent plans "
                             "for 1/actrate s)"});
      } else if (o == "--root-tries") {  // a plan ahead of the action takes it at the root
        f.options.push_back(
            {o,
             [self](const RunConfig& cfg) {
               return self.planner_takes(cfg, "--root-tries") && !self.plans_ahead(cfg);
             },
             "the UCT planners (--planner " + join_or(choices_taking<PlannerChoices>(o)) +
                 ") without --plan-ahead (its rollouts start with the action taken)"});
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
      self.write_explore(cfg, j);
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
      OptionSpec{
          .name = "--model",
          .kind = OptionKind::kText,
          .group = group,
          .help = join(choice_names<ModelChoices>(), "|") +
                  " (default: tabular for rmax, else the random forest; m5tree: M5 model trees, a "
                  "linear model at each leaf)",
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
                         "realtime-uct), delayed-uct and delayed-parallel-uct (uct and "
                         "parallel-uct over the state and the last --history actions; aliases "
                         "delayeduct, delayedparalleluct); default: parallel-uct for texplore, vi "
                         "for modelbased and rmax",
                 .choices = choice_names<PlannerChoices>()},
      OptionSpec{.name = "--explore",
                 .kind = OptionKind::kText,
                 .group = group,
                 .help = "how the agent explores: greedy (act on the planner's values; the "
                         "default, except for --model tabular), epsilongreedy (a random action "
                         "with probability --epsilon), unknown (R-Max: a state-action the model "
                         "does not know is a terminal step worth the largest reward / (1 - "
                         "gamma); the default and the only mode of --model tabular; the forest "
                         "knows every state-action once it has data), variancenovelty "
                         "(TEXPLORE-VANIR: each simulated reward gains --v (1 - the trees' "
                         "agreement) + --n times the distance to the nearest state where the "
                         "action was taken; with --v 0 --n 0 it is greedy)",
                 .choices = explore_names()},
      OptionSpec{.name = "--v",
                 .kind = OptionKind::kReal,
                 .group = group,
                 .help = "--explore variancenovelty: the weight v of the bonus v (1 - agreement) "
                         "for state-actions where the forest's trees disagree (agreement: 1 - "
                         "their mean KL divergence / ln 100, as the model's confidence)",
                 .default_real = 0.0,
                 .limit = limits::kExplorationBonus},
      OptionSpec{.name = "--b",
                 .kind = OptionKind::kReal,
                 .group = group,
                 .help = "another name for --v (the reference's)",
                 .optional = true,
                 .limit = limits::kExplorationBonus},
      OptionSpec{.name = "--n",
                 .kind = OptionKind::kReal,
                 .group = group,
                 .help = "--explore variancenovelty: the weight n of the bonus n d for novel "
                         "state-actions (d: the L1 distance, each feature divided by its range, "
                         "to the nearest state where the action was taken; at most the number "
                         "of features)",
                 .default_real = 0.0,
                 .limit = limits::kExplorationBonus},
      OptionSpec{.name = "--combo",
                 .kind = OptionKind::kText,
                 .group = group,
                 .help = "forest: how each forest combines its trees: average (their averaged "
                         "distribution), best (the tree that gave the observed outcome more "
                         "than half its probability most often), separate (one extra tree that "
                         "learns every experience, the others only measure the agreement)",
                 .default_text = "average",
                 .choices = {"average", "best", "separate"}},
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
      OptionSpec{.name = "--max-new-cells",
                 .kind = OptionKind::kInt,
                 .group = group,
                 .help = "UCT: the most cells the rollouts from one state add to the value "
                         "table, 0: every cell they pass (as the reference); with B, the first "
                         "B rollouts of each step add one cell each and every rollout ends at "
                         "the first cell it may not add, taking that cell's initial value, so "
                         "the table grows by at most B cells per step however many rollouts "
                         "run (docs/models.md#planning-memory)",
                 .default_integer = 0,
                 .limit = limits::kNewCellsPerRoot},
      OptionSpec{.name = "--root-min-rollouts",
                 .kind = OptionKind::kInt,
                 .group = group,
                 .help = "UCT: with N, the agent acts at its state on that state's own values: "
                         "an action's mean rollout return from the very state once N rollouts "
                         "from it began with the action, else the grid cell's value (which every "
                         "state of the cell shares, so on a coarse grid the states just short of "
                         "a goal and just past it act alike); 0: the cell's values, as the "
                         "reference. The threaded agent answers before any rollout from a new "
                         "state, so there it applies only where a state repeats; it serves the "
                         "sequential agent (docs/models.md#many-features)",
                 .default_integer = 0,
                 .limit = limits::kRootMinRollouts},
      OptionSpec{.name = "--plan-ahead",
                 .kind = OptionKind::kFlag,
                 .group = group,
                 .help = "threaded UCT: the planning threads plan from where the action just "
                         "taken leads (rollouts start with it at the state and write from the "
                         "model's next state on), so the values the next step reads are those "
                         "of the states the model expects there rather than of the state "
                         "before; without it they plan from the state, as the paper "
                         "(docs/models.md#many-features)"},
      OptionSpec{.name = "--lambda",
                 .kind = OptionKind::kReal,
                 .group = group,
                 .help = "eligibility-trace lambda: UCT's, and Sarsa's trace decay per step",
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
      OptionSpec{.name = "--out-of-bounds",
                 .kind = OptionKind::kText,
                 .group = group,
                 .help = "what UCT's rollouts do with a predicted state outside the task's "
                         "bounds: selfloop (beyond them by more than a bin, the rollout stays "
                         "where it was, as the reference; a model that has not yet seen the edge "
                         "of the state space, such as Mountain Car's left wall, predicts states "
                         "beyond it, and the self-loop's reward per step to the depth limit "
                         "keeps the agent away from the edge) or clamp (each feature clamped to "
                         "its bounds: the rollout stops at the edge and goes on from there)",
                 .default_text = "selfloop",
                 .choices = {"selfloop", "clamp"},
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
                         "starts below one near it; --preset car-lag: bound) or lowest (at "
                         "the lowest discounted return, the smallest reward / (1 - gamma), plus "
                         "the same draw: pessimistic, for tasks of many features)",
                 .default_text = "optimistic",
                 .choices = {"optimistic", "bound", "lowest"},
                 .study = true},
      OptionSpec{.name = "--history",
                 .kind = OptionKind::kInt,
                 .group = group,
                 .help =
                     "delayed UCT: the last N actions become part of the planner's state "
                     "and the model's input (for actuator lag or observation delay); each "
                     "multiplies the planning grid by (actions + 1) unless --history-key none; 0: "
                     "plain UCT",
                 .default_integer = 0,
                 .limit = limits::kHistory},
      OptionSpec{.name = "--history-key",
                 .kind = OptionKind::kText,
                 .group = group,
                 .help = "delayed UCT: what of the --history the planner's value table keys "
                         "on: full (the state's cell and every remembered action, as the "
                         "reference; the grid times (actions + 1) per action) or none (the "
                         "state's cell alone, values averaged over the histories; the model "
                         "still sees them: for a coarse grid, docs/reference.md#delayed-uct)",
                 .default_text = "full",
                 .choices = {"full", "none"}},
      OptionSpec{.name = "--nmodels",
                 .kind = OptionKind::kInt,
                 .group = group,
                 .help = "forest, m5tree: trees per forest",
                 .default_integer = kDefaultNumTrees,
                 .limit = limits::kForestTrees},
      OptionSpec{
          .name = "--instance-probability",
          .kind = OptionKind::kReal,
          .group = group,
          .help = "forest, m5tree: the probability that each tree learns an experience (bagging; "
                  "one tree does if none drew it)",
          .default_real = kDefaultInstanceProbability,
          .limit = limits::kProbability},
      OptionSpec{.name = "--reltrans",
                 .kind = OptionKind::kFlag,
                 .group = group,
                 .help = "forest: each feature's tree learns the change of the feature, next - "
                         "s (relative transitions, the default, as TEXPLORE's)",
                 .excludes = "--abstrans"},
      OptionSpec{.name = "--abstrans",
                 .kind = OptionKind::kFlag,
                 .group = group,
                 .help = "forest: each feature's tree learns the feature's next value (absolute "
                         "transitions)"},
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
