// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief MujocoEnv: an Environment over any MuJoCo (MJCF) model, configured by a small JSON
/// description (docs/mujoco.md). Part of the optional component rtmba::mujoco, which needs
/// MuJoCo (Debian's libmujoco-dev) and nlohmann-json.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

#include <mujoco/mujoco.h>

namespace rtmba {

/// @brief A MuJoCo model or description rtmba cannot use; the message names the file, the
/// field and the value.
class MujocoError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// @brief How the discrete actions map to actuator controls (docs/mujoco.md#actions).
enum class MujocoActionMode {
  /// Each actuator has a few control levels; the actions are their product (mixed radix, the
  /// first actuator's level changing fastest). One actuator: its levels.
  kLevels,
  /// Action 0 holds the controls, 2i+1 raises actuator i's by its step and 2i+2 lowers it, each
  /// clamped to the actuator's control range (like the car's pedals). The controls start at 0
  /// (clamped into the range) each episode.
  kIncrements,
};

/// @brief What a feature of the state reads.
enum class MujocoSource { kQpos, kQvel, kSensor, kCtrl };

/// @brief One entry of the description's "state": a joint's position or velocity, a sensor's
/// readings (all of its dimensions) or an actuator's control, clipped into `lo`..`hi`.
struct MujocoFeature {
  MujocoSource source = MujocoSource::kQpos;
  std::string name;  ///< the joint, sensor or actuator
  int address = 0;   ///< its index in qpos, qvel, sensordata or ctrl
  int dim = 1;       ///< its features (a sensor's dimension; else 1)
  double lo = 0.0;   ///< bounds() of each of its features
  double hi = 0.0;
  bool wrap = false;  ///< a hinge angle wrapped to [-pi, pi) before the clip
};

/// @brief The kinds of reward term (docs/mujoco.md#reward).
enum class MujocoTerm {
  kAlive,     ///< 1 every step
  kCos,       ///< cos of a joint's angle (1 at angle 0)
  kHeight,    ///< a site's height (z)
  kDistance,  ///< the distance between two sites
  kControl,   ///< the sum of the squared controls
  kAbs,       ///< |a joint's position or velocity|
  kInside,    ///< 1 while a joint's (wrapped) position or velocity is inside `within`, else 0
};

/// @brief One reward term: weight x (its value clipped into lo..hi).
struct MujocoRewardTerm {
  MujocoTerm term = MujocoTerm::kAlive;
  double weight = 1.0;
  int index = 0;          ///< joint, site address; kAbs/kInside: the qpos or qvel address
  int index2 = 0;         ///< kDistance: the second site
  bool velocity = false;  ///< kAbs/kInside: qvel rather than qpos
  bool wrap = false;      ///< kAbs/kInside on a position: wrapped to [-pi, pi)
  double lo = 0.0;        ///< the value's range (computed or from the description)
  double hi = 0.0;
  double within_lo = 0.0;  ///< kInside
  double within_hi = 0.0;
};

/// @brief One termination condition: the episode ends once a joint's (wrapped) position or
/// velocity leaves lo..hi.
struct MujocoTermination {
  int address = 0;
  bool velocity = false;
  bool wrap = false;
  double lo = 0.0;
  double hi = 0.0;
  std::string name;
};

/// @brief The start of an episode: qpos0 of the model, with some joints set, plus uniform noise.
struct MujocoStart {
  std::vector<std::pair<int, double>> qpos;  ///< (qpos address, value)
  double qpos_noise = 0.0;                   ///< every qpos entry + U(-qpos_noise, qpos_noise)
  double qvel_noise = 0.0;                   ///< every qvel entry + U(-qvel_noise, qvel_noise)
  /// Per joint (qpos address, half-width): replaces qpos_noise there.
  std::vector<std::pair<int, double>> joint_noise;
};

/// @brief Options of MujocoEnv: the model file and its description (docs/mujoco.md).
struct MujocoEnvConfig {
  std::filesystem::path model;        ///< the MJCF file
  std::filesystem::path description;  ///< the JSON description
  std::uint64_t seed = 1;             ///< seed of the start-state noise
};

namespace detail {

inline double wrap_angle(double x) {
  constexpr double kPi = std::numbers::pi;
  const double y = std::fmod(x + kPi, 2.0 * kPi);
  return (y < 0.0 ? y + 2.0 * kPi : y) - kPi;
}

struct MjModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};

struct MjDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};

}  // namespace detail

/// @brief An Environment over a MuJoCo model: discrete actions mapped to actuator controls, the
/// state read from positions, velocities, sensors and controls, one control period of mj_step
/// per action, a seeded start with noise, and a reward of weighted terms, all chosen by a JSON
/// description (docs/mujoco.md), so that a user's own MJCF runs without C++.
///
/// @par Thread safety
/// Single-thread (each MujocoEnv owns its mjModel and mjData).
class MujocoEnv {
 public:
  /// @brief The largest number of discrete actions a description may declare.
  static constexpr int kMaxActions = 4096;
  /// @brief The largest episode cap a description may declare (its "max_steps").
  static constexpr int kMaxEpisodeSteps = 10'000'000;
  /// @brief The most bins per feature a description's default grid may have (its "bins").
  static constexpr int kMaxBins = 1000;
  /// @brief The name of save()'s section in a checkpoint.
  static constexpr std::string_view kCheckpointName = "MujocoEnv";

  /// @brief Loads the model and the description and starts the first episode.
  /// @throws MujocoError for a model MuJoCo refuses or a description rtmba cannot use, naming
  /// the file, the field and the value.
  explicit MujocoEnv(MujocoEnvConfig cfg) : cfg_(std::move(cfg)), rng_(make_rng(cfg_.seed)) {
    load_model();
    parse(read_json(cfg_.description));
    reset();
  }

  /// @brief Loads a description given as JSON (`where` names it in errors).
  MujocoEnv(MujocoEnvConfig cfg, const nlohmann::json& description, std::string where)
      : cfg_(std::move(cfg)), rng_(make_rng(cfg_.seed)), where_(std::move(where)) {
    load_model();
    parse(description);
    reset();
  }

  /// @brief The features the description lists, each clipped into its range.
  [[nodiscard]] State sensation() const {
    State s(features_);
    int k = 0;
    for (const MujocoFeature& f : state_) {
      for (int i = 0; i < f.dim; ++i) {
        double x = raw_feature(f, i);
        if (f.wrap) {
          x = detail::wrap_angle(x);
        }
        s[k++] = std::clamp(x, f.lo, f.hi);
      }
    }
    return s;
  }

  /// @brief Sets the controls of action `a`, steps the physics one control period and returns
  /// the reward of the new state (the description's terminal_reward, if it has one, on the step
  /// that ends the episode).
  /// @throws std::out_of_range if a is outside [0, num_actions()); std::runtime_error if the
  /// simulation diverges (MuJoCo's bad-acceleration warning).
  double apply(Action a) {
    detail::check_action(a, num_actions_, "MujocoEnv::apply");
    set_controls(a);
    const int bad_before = data_->warning[mjWARN_BADQACC].number;
    for (int i = 0; i < substeps_; ++i) {
      mj_step(model_.get(), data_.get());
    }
    mj_forward(model_.get(), data_.get());  // sensors and sites of the new state
    if (data_->warning[mjWARN_BADQACC].number != bad_before) {
      throw std::runtime_error("MujocoEnv: the simulation of " + cfg_.model.string() +
                               " diverged (bad accelerations) at time " +
                               std::to_string(data_->time) + " s");
    }
    ++steps_;
    return reward();
  }

  /// @brief true once a termination condition of the description holds.
  [[nodiscard]] bool terminal() const {
    for (const MujocoTermination& t : terminate_) {
      double x = t.velocity ? data_->qvel[t.address] : data_->qpos[t.address];
      if (t.wrap) {
        x = detail::wrap_angle(x);
      }
      if (!(x >= t.lo && x <= t.hi)) {
        return true;
      }
    }
    return false;
  }

  /// @brief Starts a new episode: the model's qpos0 with the description's start positions,
  /// plus the start noise, drawn from the environment's own generator (qpos, then qvel, in
  /// address order).
  void reset() {
    mj_resetData(model_.get(), data_.get());
    for (const auto& [adr, v] : start_.qpos) {
      data_->qpos[adr] = v;
    }
    for (int i = 0; i < model_->nq; ++i) {
      double half = start_.qpos_noise;
      for (const auto& [adr, h] : start_.joint_noise) {
        if (adr == i) {
          half = h;
        }
      }
      if (half > 0.0) {
        data_->qpos[i] += uniform(rng_, -half, half);
      }
    }
    if (start_.qvel_noise > 0.0) {
      for (int i = 0; i < model_->nv; ++i) {
        data_->qvel[i] += uniform(rng_, -start_.qvel_noise, start_.qvel_noise);
      }
    }
    for (int i = 0; i < model_->nu; ++i) {
      data_->ctrl[i] = mode_ == MujocoActionMode::kIncrements
                           ? std::clamp(0.0, ctrl_lo_[static_cast<std::size_t>(i)],
                                        ctrl_hi_[static_cast<std::size_t>(i)])
                           : 0.0;
    }
    mj_forward(model_.get(), data_.get());
    steps_ = 0;
  }

  /// @brief The number of discrete actions.
  [[nodiscard]] int num_actions() const { return num_actions_; }

  /// @brief The ranges of the description's features.
  [[nodiscard]] FeatureBounds bounds() const {
    FeatureBounds b{State(features_), State(features_)};
    int k = 0;
    for (const MujocoFeature& f : state_) {
      for (int i = 0; i < f.dim; ++i, ++k) {
        b.min[k] = f.lo;
        b.max[k] = f.hi;
      }
    }
    return b;
  }

  /// @brief The sum of the terms' weighted ranges.
  [[nodiscard]] RewardRange reward_range() const { return reward_range_; }

  /// @brief The description's max_steps.
  [[nodiscard]] int max_steps() const { return max_steps_; }

  /// @brief None: a MuJoCo task starts its agent with no seed transitions.
  std::vector<Experience> seed_experiences() { return {}; }

  /// @brief A grid of `bins` bins per feature over bounds() (default: the description's
  /// "bins", else 10).
  [[nodiscard]] StateSpace state_space(int bins = 0) const {
    return StateSpace::uniform(bounds(), bins > 0 ? bins : bins_);
  }

  /// @brief The controls of action `a` (one per actuator): its levels, or for increments the
  /// controls it would set from the current ones.
  [[nodiscard]] std::vector<double> controls_of(Action a) const {
    detail::check_action(a, num_actions_, "MujocoEnv::controls_of");
    std::vector<double> u(static_cast<std::size_t>(model_->nu));
    if (mode_ == MujocoActionMode::kLevels) {
      int rest = a;
      for (int i = 0; i < model_->nu; ++i) {
        const auto& lv = levels_[static_cast<std::size_t>(i)];
        const int n = static_cast<int>(lv.size());
        u[static_cast<std::size_t>(i)] = lv[static_cast<std::size_t>(rest % n)];
        rest /= n;
      }
      return u;
    }
    for (int i = 0; i < model_->nu; ++i) {
      u[static_cast<std::size_t>(i)] = data_->ctrl[i];
    }
    if (a > 0) {
      const auto i = static_cast<std::size_t>((a - 1) / 2);
      const double step = (a % 2 == 1 ? 1.0 : -1.0) * steps_per_actuator_[i];
      u[i] = std::clamp(u[i] + step, ctrl_lo_[i], ctrl_hi_[i]);
    }
    return u;
  }

  /// @brief The control rate in Hz (the description's control_hz).
  [[nodiscard]] double control_hz() const { return control_hz_; }

  /// @brief mj_step calls per action (the control period over the model's timestep).
  [[nodiscard]] int substeps() const { return substeps_; }

  /// @brief Steps taken in this episode.
  [[nodiscard]] int steps() const { return steps_; }

  /// @brief The model and the simulation state (read-only; tests, baselines, debugging).
  [[nodiscard]] const mjModel& model() const { return *model_; }

  [[nodiscard]] const mjData& data() const { return *data_; }

  /// @brief The configuration.
  [[nodiscard]] const MujocoEnvConfig& config() const { return cfg_; }

  /// @brief Writes the model's size, the generator and the simulation state (time, qpos, qvel,
  /// act, ctrl, the warm start of the solver) and the step count, so that a loaded copy goes on
  /// exactly as this one would (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.i64(model_->nq);
    w.i64(model_->nv);
    w.i64(model_->na);
    w.i64(model_->nu);
    w.i64(num_actions_);
    w.u64(cfg_.seed);
    write_rng(w, rng_);
    w.f64(data_->time);
    w.i64(steps_);
    const auto put = [&](const mjtNum* p, int n) {
      w.f64s(std::span<const double>(p, static_cast<std::size_t>(n)));
    };
    put(data_->qpos, model_->nq);
    put(data_->qvel, model_->nv);
    put(data_->act, model_->na);
    put(data_->ctrl, model_->nu);
    put(data_->qacc_warmstart, model_->nv);
  }

  /// @brief Reads what save() wrote; all or nothing.
  /// @throws CheckpointError if the model's sizes, the action count or the seed differ, or a
  /// value is not finite or the step count negative.
  void load(BinaryReader& r) {
    r.same_i64("MujocoEnv nq", model_->nq);
    r.same_i64("MujocoEnv nv", model_->nv);
    r.same_i64("MujocoEnv na", model_->na);
    r.same_i64("MujocoEnv nu", model_->nu);
    r.same_i64("MujocoEnv actions", num_actions_);
    r.same_u64("MujocoEnv seed", cfg_.seed);
    Rng rng = read_rng(r, "MujocoEnv generator");
    const double time = r.finite("MujocoEnv time");
    const std::int64_t steps = r.i64("MujocoEnv steps");
    if (steps < 0 || steps > std::numeric_limits<int>::max()) {
      r.fail("MujocoEnv steps is " + std::to_string(steps) + ", expected 0 to " +
             std::to_string(std::numeric_limits<int>::max()));
    }
    std::vector<double> qpos, qvel, act, ctrl, warm;
    const auto get = [&](const char* what, int n, std::vector<double>& out) {
      r.f64s(what, static_cast<std::size_t>(n), out);
      for (const double x : out) {
        if (!std::isfinite(x)) {
          r.fail(std::string("MujocoEnv ") + what + " holds " + std::to_string(x) +
                 ", expected finite numbers");
        }
      }
    };
    get("qpos", model_->nq, qpos);
    get("qvel", model_->nv, qvel);
    get("act", model_->na, act);
    get("ctrl", model_->nu, ctrl);
    get("qacc_warmstart", model_->nv, warm);
    rng_ = rng;
    data_->time = time;
    steps_ = static_cast<int>(steps);
    std::copy(qpos.begin(), qpos.end(), data_->qpos);
    std::copy(qvel.begin(), qvel.end(), data_->qvel);
    std::copy(act.begin(), act.end(), data_->act);
    std::copy(ctrl.begin(), ctrl.end(), data_->ctrl);
    mj_forward(model_.get(), data_.get());
    std::copy(warm.begin(), warm.end(), data_->qacc_warmstart);
  }

 private:
  static nlohmann::json read_json(const std::filesystem::path& file) {
    std::ifstream in(file);
    if (!in) {
      throw MujocoError("MujocoEnv: cannot read the description " + file.string());
    }
    try {
      return nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
      throw MujocoError("MujocoEnv: the description " + file.string() +
                        " is not JSON: " + e.what());
    }
  }

  void load_model() {
    if (where_.empty()) {
      where_ = cfg_.description.string();
    }
    std::error_code ec;
    if (!std::filesystem::is_regular_file(cfg_.model, ec)) {
      throw MujocoError("MujocoEnv: the model file " + cfg_.model.string() + " does not exist");
    }
    char error[1000] = "";
    mjModel* m = mj_loadXML(cfg_.model.c_str(), nullptr, error, sizeof(error));
    if (m == nullptr) {
      throw MujocoError("MujocoEnv: MuJoCo cannot load " + cfg_.model.string() + ": " + error);
    }
    model_.reset(m);
    data_.reset(mj_makeData(m));
    if (!data_) {
      throw MujocoError("MujocoEnv: MuJoCo cannot allocate the data of " + cfg_.model.string());
    }
  }

  [[noreturn]] void fail(const std::string& field, const std::string& message) const {
    throw MujocoError("MujocoEnv: " + where_ + ": " + field + ": " + message);
  }

  static std::string dump(const nlohmann::json& j) { return j.dump(); }

  [[nodiscard]] double number(const nlohmann::json& j, const std::string& field) const {
    if (!j.is_number()) {
      fail(field, "is " + dump(j) + ", expected a number");
    }
    const double x = j.get<double>();
    if (!std::isfinite(x)) {
      fail(field, "is " + dump(j) + ", expected a finite number");
    }
    return x;
  }

  [[nodiscard]] std::string text(const nlohmann::json& j, const std::string& field) const {
    if (!j.is_string()) {
      fail(field, "is " + dump(j) + ", expected a name");
    }
    return j.get<std::string>();
  }

  [[nodiscard]] std::pair<double, double> range(const nlohmann::json& j,
                                                const std::string& field) const {
    if (!j.is_array() || j.size() != 2) {
      fail(field, "is " + dump(j) + ", expected [low, high]");
    }
    const double lo = number(j[0], field + "[0]");
    const double hi = number(j[1], field + "[1]");
    if (!(lo < hi)) {
      fail(field, "is " + dump(j) + ", expected low < high");
    }
    return {lo, hi};
  }

  [[nodiscard]] int id_of(int type,
                          const std::string& name,
                          const char* kind,
                          const std::string& field) const {
    const int id = mj_name2id(model_.get(), type, name.c_str());
    if (id < 0) {
      fail(field, std::string("no ") + kind + " named '" + name + "' in " + cfg_.model.string());
    }
    return id;
  }

  // A hinge or slide joint (one qpos, one qvel).
  [[nodiscard]] int scalar_joint(const std::string& name, const std::string& field) const {
    const int j = id_of(mjOBJ_JOINT, name, "joint", field);
    const int type = model_->jnt_type[j];
    if (type != mjJNT_HINGE && type != mjJNT_SLIDE) {
      fail(field, "joint '" + name + "' is a free or ball joint, expected a hinge or a slide");
    }
    return j;
  }

  static void only(const nlohmann::json& j,
                   std::initializer_list<std::string_view> keys,
                   const MujocoEnv& self,
                   const std::string& field) {
    if (!j.is_object()) {
      self.fail(field, "is " + dump(j) + ", expected an object");
    }
    for (const auto& [k, v] : j.items()) {
      if (std::find(keys.begin(), keys.end(), k) == keys.end()) {
        std::string list;
        for (const auto key : keys) {
          if (!list.empty()) {
            list += ", ";
          }
          list += key;
        }
        std::string message = "unknown key '" + k + "', expected one of ";
        message += list;
        self.fail(field, message);
      }
    }
  }

  // The (address, velocity, wrap, name) of {"qpos": joint} or {"qvel": joint}.
  struct JointRef {
    int address;
    bool velocity;
    bool wrap;
    std::string name;
  };

  [[nodiscard]] JointRef joint_ref(const nlohmann::json& j, const std::string& field) const {
    const bool pos = j.contains("qpos");
    const bool vel = j.contains("qvel");
    if (pos == vel) {
      fail(field, R"(needs exactly one of "qpos" and "qvel" (a joint's name))");
    }
    const std::string name = text(j[pos ? "qpos" : "qvel"], field + (pos ? ".qpos" : ".qvel"));
    const int jid = scalar_joint(name, field);
    bool wrap = false;
    if (j.contains("wrap")) {
      if (!j["wrap"].is_boolean()) {
        fail(field + ".wrap", "is " + dump(j["wrap"]) + ", expected true or false");
      }
      wrap = j["wrap"].get<bool>();
      if (wrap && (vel || model_->jnt_type[jid] != mjJNT_HINGE)) {
        fail(field + ".wrap", "applies only to the position of a hinge joint");
      }
    }
    return {pos ? model_->jnt_qposadr[jid] : model_->jnt_dofadr[jid], vel, wrap, name};
  }

  void parse(const nlohmann::json& d) {
    only(d,
         {"model", "control_hz", "max_steps", "bins", "actions", "state", "start", "reward",
          "terminate", "terminal_reward", "comment"},
         *this, "description");
    if (model_->nu < 1) {
      fail("model", cfg_.model.string() + " has no actuators, expected at least one");
    }
    // control period
    if (!d.contains("control_hz")) {
      fail("control_hz", "missing (the control rate in Hz)");
    }
    control_hz_ = number(d["control_hz"], "control_hz");
    const double dt = model_->opt.timestep;
    const double ratio = 1.0 / (control_hz_ * dt);
    substeps_ = static_cast<int>(std::lround(ratio));
    if (!(control_hz_ > 0.0) || substeps_ < 1 || std::fabs(ratio - substeps_) > 1e-6 * ratio) {
      fail("control_hz", "is " + std::to_string(control_hz_) +
                             ", expected a rate whose period is a whole number (at least 1) of "
                             "the model's timestep " +
                             std::to_string(dt) + " s");
    }
    max_steps_ = 1000;
    if (d.contains("max_steps")) {
      const double m = number(d["max_steps"], "max_steps");
      if (m < 1 || m > kMaxEpisodeSteps || m != std::floor(m)) {
        fail("max_steps", "is " + dump(d["max_steps"]) + ", expected a whole number in [1, " +
                              std::to_string(kMaxEpisodeSteps) + "]");
      }
      max_steps_ = static_cast<int>(m);
    }
    bins_ = 10;
    if (d.contains("bins")) {
      const double b = number(d["bins"], "bins");
      if (b < 1 || b > kMaxBins || b != std::floor(b)) {
        fail("bins", "is " + dump(d["bins"]) + ", expected a whole number in [1, " +
                         std::to_string(kMaxBins) + "]");
      }
      bins_ = static_cast<int>(b);
    }
    parse_actions(d.contains("actions") ? d["actions"] : nlohmann::json());
    parse_state(d.contains("state") ? d["state"] : nlohmann::json());
    if (d.contains("start")) {
      parse_start(d["start"]);
    }
    if (d.contains("terminal_reward")) {
      terminal_reward_ = number(d["terminal_reward"], "terminal_reward");
    }
    parse_reward(d.contains("reward") ? d["reward"] : nlohmann::json());
    if (d.contains("terminate")) {
      const auto& t = d["terminate"];
      if (!t.is_array()) {
        fail("terminate", "is " + dump(t) + ", expected a list of conditions");
      }
      for (std::size_t i = 0; i < t.size(); ++i) {
        const std::string field = "terminate[" + std::to_string(i) + "]";
        only(t[i], {"qpos", "qvel", "wrap", "outside"}, *this, field);
        const JointRef ref = joint_ref(t[i], field);
        if (!t[i].contains("outside")) {
          fail(field, "missing \"outside\": [low, high]");
        }
        const auto [lo, hi] = range(t[i]["outside"], field + ".outside");
        terminate_.push_back({ref.address, ref.velocity, ref.wrap, lo, hi, ref.name});
      }
    }
  }

  void parse_actions(const nlohmann::json& a) {
    if (a.is_null()) {
      fail("actions", R"(missing ("levels" or "increments" per actuator))");
    }
    only(a, {"mode", "levels", "steps"}, *this, "actions");
    const std::string mode = a.contains("mode") ? text(a["mode"], "actions.mode") : "levels";
    const int nu = model_->nu;
    ctrl_lo_.assign(static_cast<std::size_t>(nu), -1e300);
    ctrl_hi_.assign(static_cast<std::size_t>(nu), 1e300);
    for (int i = 0; i < nu; ++i) {
      if (model_->actuator_ctrllimited[i] != 0) {
        ctrl_lo_[static_cast<std::size_t>(i)] =
            model_->actuator_ctrlrange[static_cast<std::ptrdiff_t>(2) * i];
        ctrl_hi_[static_cast<std::size_t>(i)] =
            model_->actuator_ctrlrange[static_cast<std::ptrdiff_t>(2) * i + 1];
      }
    }
    const auto per_actuator = [&](const char* key) {
      if (!a.contains(key) || !a[key].is_object()) {
        fail(std::string("actions.") + key, "missing: an object {actuator name: ...}");
      }
      std::vector<const nlohmann::json*> out(static_cast<std::size_t>(nu), nullptr);
      for (const auto& [name, v] : a[key].items()) {
        const int id = id_of(mjOBJ_ACTUATOR, name, "actuator", std::string("actions.") + key);
        out[static_cast<std::size_t>(id)] = &v;
      }
      for (int i = 0; i < nu; ++i) {
        if (out[static_cast<std::size_t>(i)] == nullptr) {
          const char* n = mj_id2name(model_.get(), mjOBJ_ACTUATOR, i);
          fail(std::string("actions.") + key, std::string("no entry for actuator '") +
                                                  (n != nullptr ? n : "?") +
                                                  "' (every actuator of the model needs one)");
        }
      }
      return out;
    };
    if (mode == "levels") {
      mode_ = MujocoActionMode::kLevels;
      const auto entries = per_actuator("levels");
      std::int64_t product = 1;
      for (int i = 0; i < nu; ++i) {
        const nlohmann::json& lv = *entries[static_cast<std::size_t>(i)];
        const std::string field = "actions.levels." + actuator_name(i);
        if (!lv.is_array() || lv.empty()) {
          fail(field, "is " + dump(lv) + ", expected a list of control values");
        }
        std::vector<double> v;
        for (std::size_t k = 0; k < lv.size(); ++k) {
          const double x = number(lv[k], field + "[" + std::to_string(k) + "]");
          if (x < ctrl_lo_[static_cast<std::size_t>(i)] ||
              x > ctrl_hi_[static_cast<std::size_t>(i)]) {
            fail(field, "level " + std::to_string(x) +
                            " is outside the actuator's control range [" +
                            std::to_string(ctrl_lo_[static_cast<std::size_t>(i)]) + ", " +
                            std::to_string(ctrl_hi_[static_cast<std::size_t>(i)]) + "]");
          }
          v.push_back(x);
        }
        product *= static_cast<std::int64_t>(v.size());
        if (product > kMaxActions) {
          fail("actions.levels", "the product of the levels is more than " +
                                     std::to_string(kMaxActions) + " actions");
        }
        levels_.push_back(std::move(v));
      }
      num_actions_ = static_cast<int>(product);
      if (num_actions_ < 2) {
        fail("actions.levels", "gives 1 action, expected at least 2");
      }
    } else if (mode == "increments") {
      mode_ = MujocoActionMode::kIncrements;
      const auto entries = per_actuator("steps");
      for (int i = 0; i < nu; ++i) {
        const std::string field = "actions.steps." + actuator_name(i);
        if (model_->actuator_ctrllimited[i] == 0) {
          fail(field, "increments need a control range (ctrllimited) on every actuator");
        }
        const double s = number(*entries[static_cast<std::size_t>(i)], field);
        if (!(s > 0.0)) {
          fail(field, "is " + std::to_string(s) + ", expected a step > 0");
        }
        steps_per_actuator_.push_back(s);
      }
      if (1 + 2 * nu > kMaxActions) {
        fail("actions.steps", "too many actuators for increments");
      }
      num_actions_ = 1 + 2 * nu;
    } else {
      fail("actions.mode", "is '" + mode + R"(', expected "levels" or "increments")");
    }
    // The largest control magnitude of each actuator, for the control-cost term's range.
    for (int i = 0; i < nu; ++i) {
      double m = 0.0;
      if (mode_ == MujocoActionMode::kLevels) {
        for (const double x : levels_[static_cast<std::size_t>(i)]) {
          m = std::max(m, std::fabs(x));
        }
      } else {
        m = std::max(std::fabs(ctrl_lo_[static_cast<std::size_t>(i)]),
                     std::fabs(ctrl_hi_[static_cast<std::size_t>(i)]));
      }
      max_control_cost_ += m * m;
    }
  }

  [[nodiscard]] std::string actuator_name(int i) const {
    const char* n = mj_id2name(model_.get(), mjOBJ_ACTUATOR, i);
    return n != nullptr ? n : std::to_string(i);
  }

  void parse_state(const nlohmann::json& s) {
    if (!s.is_array() || s.empty()) {
      fail("state", "is " + dump(s) + ", expected a non-empty list of features");
    }
    for (std::size_t i = 0; i < s.size(); ++i) {
      const std::string field = "state[" + std::to_string(i) + "]";
      only(s[i], {"qpos", "qvel", "sensor", "ctrl", "range", "wrap"}, *this, field);
      MujocoFeature f;
      const int kinds =
          static_cast<int>(s[i].contains("qpos")) + static_cast<int>(s[i].contains("qvel")) +
          static_cast<int>(s[i].contains("sensor")) + static_cast<int>(s[i].contains("ctrl"));
      if (kinds != 1) {
        fail(field,
             "needs exactly one of \"qpos\", \"qvel\" (a joint), \"sensor\", \"ctrl\" "
             "(an actuator)");
      }
      if (s[i].contains("sensor")) {
        f.source = MujocoSource::kSensor;
        f.name = text(s[i]["sensor"], field + ".sensor");
        const int id = id_of(mjOBJ_SENSOR, f.name, "sensor", field);
        f.address = model_->sensor_adr[id];
        f.dim = model_->sensor_dim[id];
        if (s[i].contains("wrap")) {
          fail(field + ".wrap", "applies only to the position of a hinge joint");
        }
      } else if (s[i].contains("ctrl")) {
        f.source = MujocoSource::kCtrl;
        f.name = text(s[i]["ctrl"], field + ".ctrl");
        f.address = id_of(mjOBJ_ACTUATOR, f.name, "actuator", field);
        if (s[i].contains("wrap")) {
          fail(field + ".wrap", "applies only to the position of a hinge joint");
        }
      } else {
        const JointRef ref = joint_ref(s[i], field);
        f.source = ref.velocity ? MujocoSource::kQvel : MujocoSource::kQpos;
        f.name = ref.name;
        f.address = ref.address;
        f.wrap = ref.wrap;
      }
      if (!s[i].contains("range")) {
        fail(field, "missing \"range\": [low, high] (the feature's bounds)");
      }
      std::tie(f.lo, f.hi) = range(s[i]["range"], field + ".range");
      features_ += f.dim;
      state_.push_back(std::move(f));
    }
    if (features_ > static_cast<int>(kMaxFeatures)) {
      fail("state", std::to_string(features_) + " features, more than the limit of " +
                        std::to_string(kMaxFeatures));
    }
  }

  void parse_start(const nlohmann::json& s) {
    only(s, {"qpos", "qpos_noise", "qvel_noise", "noise"}, *this, "start");
    const auto half_width = [&](const nlohmann::json& j, const std::string& field) {
      const double h = number(j, field);
      if (h < 0.0) {
        fail(field, "is " + std::to_string(h) + ", expected a value >= 0");
      }
      return h;
    };
    if (s.contains("qpos")) {
      if (!s["qpos"].is_object()) {
        fail("start.qpos", "is " + dump(s["qpos"]) + ", expected {joint name: position}");
      }
      for (const auto& [name, v] : s["qpos"].items()) {
        const int j = scalar_joint(name, "start.qpos");
        start_.qpos.emplace_back(model_->jnt_qposadr[j], number(v, "start.qpos." + name));
      }
    }
    if (s.contains("noise")) {
      if (!s["noise"].is_object()) {
        fail("start.noise", "is " + dump(s["noise"]) + ", expected {joint name: half-width}");
      }
      for (const auto& [name, v] : s["noise"].items()) {
        const int j = scalar_joint(name, "start.noise");
        start_.joint_noise.emplace_back(model_->jnt_qposadr[j],
                                        half_width(v, "start.noise." + name));
      }
    }
    if (s.contains("qpos_noise")) {
      start_.qpos_noise = half_width(s["qpos_noise"], "start.qpos_noise");
    }
    if (s.contains("qvel_noise")) {
      start_.qvel_noise = half_width(s["qvel_noise"], "start.qvel_noise");
    }
  }

  void parse_reward(const nlohmann::json& r) {
    if (!r.is_array() || r.empty()) {
      fail("reward", "is " + dump(r) + ", expected a non-empty list of terms");
    }
    reward_range_ = RewardRange{0.0, 0.0};
    for (std::size_t i = 0; i < r.size(); ++i) {
      const std::string field = "reward[" + std::to_string(i) + "]";
      const nlohmann::json& t = r[i];
      if (!t.is_object() || !t.contains("term")) {
        fail(field, "is " + dump(t) + R"(, expected {"term": ..., "weight": ...})");
      }
      MujocoRewardTerm term;
      const std::string kind = text(t["term"], field + ".term");
      if (t.contains("weight")) {
        term.weight = number(t["weight"], field + ".weight");
      }
      const auto need_range = [&] {
        if (!t.contains("range")) {
          fail(field, R"(a ")" + kind + R"(" term needs "range": [low, high] of its value)");
        }
        std::tie(term.lo, term.hi) = range(t["range"], field + ".range");
      };
      if (kind == "alive") {
        only(t, {"term", "weight"}, *this, field);
        term.term = MujocoTerm::kAlive;
        term.lo = term.hi = 1.0;
      } else if (kind == "cos") {
        only(t, {"term", "weight", "joint"}, *this, field);
        term.term = MujocoTerm::kCos;
        if (!t.contains("joint")) {
          fail(field, R"(a "cos" term needs "joint": a hinge joint's name)");
        }
        const std::string name = text(t["joint"], field + ".joint");
        const int j = scalar_joint(name, field);
        if (model_->jnt_type[j] != mjJNT_HINGE) {
          fail(field, "joint '" + name + "' is a slide, expected a hinge");
        }
        term.index = model_->jnt_qposadr[j];
        term.lo = -1.0;
        term.hi = 1.0;
      } else if (kind == "height") {
        only(t, {"term", "weight", "site", "range"}, *this, field);
        term.term = MujocoTerm::kHeight;
        if (!t.contains("site")) {
          fail(field, R"(a "height" term needs "site")");
        }
        term.index = id_of(mjOBJ_SITE, text(t["site"], field + ".site"), "site", field);
        need_range();
      } else if (kind == "distance") {
        only(t, {"term", "weight", "site", "to", "range"}, *this, field);
        term.term = MujocoTerm::kDistance;
        if (!t.contains("site") || !t.contains("to")) {
          fail(field, R"(a "distance" term needs "site" and "to" (two sites))");
        }
        term.index = id_of(mjOBJ_SITE, text(t["site"], field + ".site"), "site", field);
        term.index2 = id_of(mjOBJ_SITE, text(t["to"], field + ".to"), "site", field);
        need_range();
      } else if (kind == "control") {
        only(t, {"term", "weight"}, *this, field);
        term.term = MujocoTerm::kControl;
        term.lo = 0.0;
        term.hi = max_control_cost_;
      } else if (kind == "abs" || kind == "inside") {
        only(t, {"term", "weight", "qpos", "qvel", "wrap", "range", "within"}, *this, field);
        const JointRef ref = joint_ref(t, field);
        term.index = ref.address;
        term.velocity = ref.velocity;
        term.wrap = ref.wrap;
        if (kind == "abs") {
          term.term = MujocoTerm::kAbs;
          need_range();
        } else {
          term.term = MujocoTerm::kInside;
          if (!t.contains("within")) {
            fail(field, R"(an "inside" term needs "within": [low, high])");
          }
          std::tie(term.within_lo, term.within_hi) = range(t["within"], field + ".within");
          term.lo = 0.0;
          term.hi = 1.0;
        }
      } else {
        fail(field + ".term", "is '" + kind +
                                  "', expected alive, cos, height, distance, control, abs or "
                                  "inside");
      }
      const double a = term.weight * term.lo;
      const double b = term.weight * term.hi;
      reward_range_.min += std::min(a, b);
      reward_range_.max += std::max(a, b);
      terms_.push_back(term);
    }
    if (terminal_reward_) {
      reward_range_.min = std::min(reward_range_.min, *terminal_reward_);
      reward_range_.max = std::max(reward_range_.max, *terminal_reward_);
    }
    if (!(reward_range_.max > reward_range_.min)) {
      fail("reward", "the terms' range is the single value " + std::to_string(reward_range_.min) +
                         ", expected a range of rewards (add a term that varies)");
    }
  }

  [[nodiscard]] double raw_feature(const MujocoFeature& f, int i) const {
    switch (f.source) {
      case MujocoSource::kQpos:
        return data_->qpos[f.address];
      case MujocoSource::kQvel:
        return data_->qvel[f.address];
      case MujocoSource::kSensor:
        return data_->sensordata[f.address + i];
      case MujocoSource::kCtrl:
        return data_->ctrl[f.address];
    }
    return 0.0;
  }

  void set_controls(Action a) {
    const std::vector<double> u = controls_of(a);
    for (int i = 0; i < model_->nu; ++i) {
      data_->ctrl[i] = u[static_cast<std::size_t>(i)];
    }
  }

  [[nodiscard]] double term_value(const MujocoRewardTerm& t) const {
    switch (t.term) {
      case MujocoTerm::kAlive:
        return 1.0;
      case MujocoTerm::kCos:
        return std::cos(data_->qpos[t.index]);
      case MujocoTerm::kHeight:
        return data_->site_xpos[static_cast<std::ptrdiff_t>(3) * t.index + 2];
      case MujocoTerm::kDistance: {
        const mjtNum* p = data_->site_xpos + static_cast<std::ptrdiff_t>(3) * t.index;
        const mjtNum* q = data_->site_xpos + static_cast<std::ptrdiff_t>(3) * t.index2;
        return std::sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                         (p[2] - q[2]) * (p[2] - q[2]));
      }
      case MujocoTerm::kControl: {
        double c = 0.0;
        for (int i = 0; i < model_->nu; ++i) {
          c += data_->ctrl[i] * data_->ctrl[i];
        }
        return c;
      }
      case MujocoTerm::kAbs:
      case MujocoTerm::kInside: {
        double x = t.velocity ? data_->qvel[t.index] : data_->qpos[t.index];
        if (t.wrap) {
          x = detail::wrap_angle(x);
        }
        if (t.term == MujocoTerm::kAbs) {
          return std::fabs(x);
        }
        return x >= t.within_lo && x <= t.within_hi ? 1.0 : 0.0;
      }
    }
    return 0.0;
  }

  [[nodiscard]] double reward() const {
    if (terminal_reward_ && terminal()) {
      return *terminal_reward_;
    }
    double r = 0.0;
    for (const MujocoRewardTerm& t : terms_) {
      r += t.weight * std::clamp(term_value(t), t.lo, t.hi);
    }
    return std::clamp(r, reward_range_.min, reward_range_.max);
  }

  MujocoEnvConfig cfg_;
  Rng rng_;
  std::string where_;
  std::unique_ptr<mjModel, detail::MjModelDeleter> model_;
  std::unique_ptr<mjData, detail::MjDataDeleter> data_;
  MujocoActionMode mode_ = MujocoActionMode::kLevels;
  std::vector<std::vector<double>> levels_;
  std::vector<double> steps_per_actuator_;
  std::vector<double> ctrl_lo_;
  std::vector<double> ctrl_hi_;
  double max_control_cost_ = 0.0;
  int num_actions_ = 0;
  std::vector<MujocoFeature> state_;
  int features_ = 0;
  MujocoStart start_;
  std::vector<MujocoRewardTerm> terms_;
  RewardRange reward_range_{};
  std::optional<double> terminal_reward_;  // the reward of the step that ends the episode
  std::vector<MujocoTermination> terminate_;
  double control_hz_ = 0.0;
  int substeps_ = 1;
  int max_steps_ = 1000;
  int bins_ = 10;
  int steps_ = 0;
};

static_assert(Environment<MujocoEnv>, "MujocoEnv must satisfy rtmba::Environment");

/// @brief The model file a description names ("model", relative to the description's
/// directory), or `override_model` if it is not empty.
/// @throws MujocoError if neither gives a model, or the description cannot be read.
inline std::filesystem::path mujoco_model_of(const std::filesystem::path& description,
                                             const std::filesystem::path& override_model = {}) {
  if (!override_model.empty()) {
    return override_model;
  }
  std::ifstream in(description);
  if (!in) {
    throw MujocoError("MujocoEnv: cannot read the description " + description.string());
  }
  nlohmann::json d;
  try {
    d = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw MujocoError("MujocoEnv: the description " + description.string() +
                      " is not JSON: " + e.what());
  }
  if (!d.is_object() || !d.contains("model") || !d["model"].is_string()) {
    throw MujocoError("MujocoEnv: " + description.string() +
                      ": model: missing (the MJCF file, relative to the description; or give "
                      "the model file separately)");
  }
  return description.parent_path() / d["model"].get<std::string>();
}

}  // namespace rtmba
