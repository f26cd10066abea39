// SPDX-License-Identifier: MIT
#pragma once
// AnyEnvironment: any Environment behind one type, so that the agent families of the registry
// are compiled once and run in every environment, including ones added later.

#include <concepts>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/state_space.hpp>

namespace rtmba::cli {

/// An environment whose generator and episode state can be saved and loaded, so that a resumed
/// run goes on exactly (MountainCar, CarVelocity).
template <class E>
concept CheckpointableEnvironment = requires(const E& ce, E& e, BinaryWriter& w, BinaryReader& r) {
  { E::kCheckpointName } -> std::convertible_to<std::string_view>;
  ce.save(w);
  e.load(r);
};

/// A wrapper whose checkpoint section is named at run time by what it wraps (rtmba::Faulty):
/// `checkpoint_name()` is empty when it cannot be saved, and then save() and load() throw
/// std::logic_error.
template <class E>
concept NamesItsCheckpoint = requires(const E& ce, E& e, BinaryWriter& w, BinaryReader& r) {
  { ce.checkpoint_name() } -> std::convertible_to<std::string>;
  ce.save(w);
  e.load(r);
};

/// An Environment holding any Environment `E` (moved in). own_grid() is the planning grid of `E`
/// if it has one (a state_space() member), for describe_task().
///
/// @par Thread safety
/// Single-thread, as every Environment.
class AnyEnvironment {
 public:
  template <Environment E>
  explicit AnyEnvironment(E env) {
    if constexpr (requires {
                    { env.state_space() } -> std::convertible_to<StateSpace>;
                  }) {
      grid_.emplace(env.state_space());
    } else if constexpr (requires {
                           { env.own_grid() } -> std::convertible_to<std::optional<StateSpace>>;
                         }) {
      grid_ = env.own_grid();  // a wrapper of an AnyEnvironment (Faulty)
    }
    impl_ = std::make_unique<Impl<E>>(std::move(env));
  }

  [[nodiscard]] State sensation() const { return impl_->sensation(); }

  double apply(Action a) { return impl_->apply(a); }

  [[nodiscard]] bool terminal() const { return impl_->terminal(); }

  void reset() { impl_->reset(); }

  [[nodiscard]] int num_actions() const { return impl_->num_actions(); }

  [[nodiscard]] FeatureBounds bounds() const { return impl_->bounds(); }

  [[nodiscard]] RewardRange reward_range() const { return impl_->reward_range(); }

  [[nodiscard]] int max_steps() const { return impl_->max_steps(); }

  std::vector<Experience> seed_experiences() { return impl_->seed_experiences(); }

  /// The environment's action for a tick a real-time agent has not answered (rtmba::held_action).
  [[nodiscard]] Action held_action(Action last) const { return impl_->held_action(last); }

  /// The environment's action before a real-time agent's first answer (rtmba::idle_action).
  [[nodiscard]] Action idle_action() const { return impl_->idle_action(); }

  /// The readings its sensors have lost so far (rtmba::Faulty::dropped_readings); nothing for
  /// an environment without that fault.
  [[nodiscard]] std::optional<std::uint64_t> dropped_readings() const {
    return impl_->dropped_readings();
  }

  /// The planning grid of the environment inside, if it has its own.
  [[nodiscard]] const std::optional<StateSpace>& own_grid() const { return grid_; }

  /// The name of the environment's checkpoint section ("MountainCar"; a wrapper's, such as
  /// Faulty's "Faults+MountainCar", from its checkpoint_name()); empty if it has none (neither a
  /// CheckpointableEnvironment nor a wrapper of one): save() and load() then throw
  /// std::logic_error.
  [[nodiscard]] std::string checkpoint_name() const { return impl_->checkpoint_name(); }

  /// Writes the environment's generator and episode state (E::save).
  void save(BinaryWriter& w) const { impl_->save(w); }

  /// Reads what save() wrote (E::load: all or nothing). @throws CheckpointError.
  void load(BinaryReader& r) { impl_->load(r); }

 private:
  struct Base {
    Base() = default;
    Base(const Base&) = delete;
    Base& operator=(const Base&) = delete;
    Base(Base&&) = delete;
    Base& operator=(Base&&) = delete;
    virtual ~Base() = default;
    [[nodiscard]] virtual State sensation() const = 0;
    virtual double apply(Action a) = 0;
    [[nodiscard]] virtual bool terminal() const = 0;
    virtual void reset() = 0;
    [[nodiscard]] virtual int num_actions() const = 0;
    [[nodiscard]] virtual FeatureBounds bounds() const = 0;
    [[nodiscard]] virtual RewardRange reward_range() const = 0;
    [[nodiscard]] virtual int max_steps() const = 0;
    virtual std::vector<Experience> seed_experiences() = 0;
    [[nodiscard]] virtual Action held_action(Action last) const = 0;
    [[nodiscard]] virtual Action idle_action() const = 0;
    [[nodiscard]] virtual std::optional<std::uint64_t> dropped_readings() const = 0;
    [[nodiscard]] virtual std::string checkpoint_name() const = 0;
    virtual void save(BinaryWriter& w) const = 0;
    virtual void load(BinaryReader& r) = 0;
  };

  template <Environment E>
  struct Impl final : Base {
    explicit Impl(E e) : env(std::move(e)) {}

    [[nodiscard]] State sensation() const override { return env.sensation(); }

    double apply(Action a) override { return env.apply(a); }

    [[nodiscard]] bool terminal() const override { return env.terminal(); }

    void reset() override { env.reset(); }

    [[nodiscard]] int num_actions() const override { return env.num_actions(); }

    [[nodiscard]] FeatureBounds bounds() const override { return env.bounds(); }

    [[nodiscard]] RewardRange reward_range() const override { return env.reward_range(); }

    [[nodiscard]] int max_steps() const override { return env.max_steps(); }

    std::vector<Experience> seed_experiences() override { return env.seed_experiences(); }

    [[nodiscard]] Action held_action(Action last) const override {
      return rtmba::held_action(env, last);
    }

    [[nodiscard]] Action idle_action() const override { return rtmba::idle_action(env); }

    [[nodiscard]] std::optional<std::uint64_t> dropped_readings() const override {
      if constexpr (requires {
                      {
                        env.dropped_readings()
                        } -> std::convertible_to<std::optional<std::uint64_t>>;
                    }) {
        return env.dropped_readings();
      } else {
        return std::nullopt;
      }
    }

    [[nodiscard]] std::string checkpoint_name() const override {
      if constexpr (CheckpointableEnvironment<E>) {
        return std::string(E::kCheckpointName);
      } else if constexpr (NamesItsCheckpoint<E>) {
        return env.checkpoint_name();
      } else {
        return {};
      }
    }

    void save(BinaryWriter& w) const override {
      if constexpr (CheckpointableEnvironment<E> || NamesItsCheckpoint<E>) {
        env.save(w);
      } else {
        static_cast<void>(w);
        throw std::logic_error("AnyEnvironment::save: this environment cannot be checkpointed");
      }
    }

    void load(BinaryReader& r) override {
      if constexpr (CheckpointableEnvironment<E> || NamesItsCheckpoint<E>) {
        env.load(r);
      } else {
        static_cast<void>(r);
        throw std::logic_error("AnyEnvironment::load: this environment cannot be checkpointed");
      }
    }

    E env;
  };

  std::optional<StateSpace> grid_;
  std::unique_ptr<Base> impl_;
};

static_assert(Environment<AnyEnvironment>);

}  // namespace rtmba::cli
