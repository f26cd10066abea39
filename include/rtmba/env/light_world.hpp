// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief LightWorld: four rooms in a ring, each left through a door that a key and a lock open,
/// sensed through light sensors (docs/reference.md#light-world); deterministic or stochastic.

#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/reference_random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/validate.hpp>

namespace rtmba {

/// @brief Options of LightWorld.
struct LightWorldConfig {
  /// @brief A move goes sideways with probability 0.1 (either side with 0.05) and a pick-up or
  /// press does nothing with 0.1 (the reference's `--stochastic`, its runner's default). false:
  /// every action does what it says.
  bool stochastic = false;
  /// @brief The episode cap of the experiment protocol (the reference runner's 1000): the task
  /// never ends by itself.
  int max_steps = 1000;
  /// @brief Which generator the start states, the keys and the noise draw from.
  EnvRng rng = EnvRng::kRtmba;
  /// @brief Seed of the environment's own generator.
  std::uint64_t seed = 1;
};

/// @brief Light world (Konidaris & Barto, IJCAI 2007) exactly as the reference implementation
/// of Hester, Quinlan & Stone (ICRA 2012) simulates it with its runner's 4 rooms
/// (docs/reference.md#light-world).
///
/// State (17 features): [row, column, have key, door open, room, then 12 light sensors: key N,
/// E, W, S, lock N, E, W, S, door N, E, W, S]. A sensor reads 10 minus the distance along its
/// axis to the object if the object is on its side (or level with the agent), else 0; the key's
/// sensors are dark once the key is held, the door's until it is open. Actions: 0 N (row + 1),
/// 1 E (column + 1), 2 W, 3 S, 4 pick up (the key, when on it), 5 press (the lock, when on it
/// with the key: opens the door). Walking through the open door gives reward 10 and enters the
/// next room (0 -> 1 -> 2 -> 3 -> 0) without the key; every other step gives 0. Never terminal.
///
/// @par Thread safety
/// Single-thread.
///
/// @code
/// LightWorld env({.stochastic = true, .seed = 7});
/// double r = env.apply(LightWorld::kPickUp);
/// @endcode
class LightWorld {
 public:
  static constexpr int kNumActions = 6;        ///< four moves, pick up, press
  static constexpr Action kNorth = 0;          ///< row + 1
  static constexpr Action kEast = 1;           ///< column + 1
  static constexpr Action kWest = 2;           ///< column - 1
  static constexpr Action kSouth = 3;          ///< row - 1
  static constexpr Action kPickUp = 4;         ///< take the key when standing on it
  static constexpr Action kPress = 5;          ///< press the lock when standing on it with the key
  static constexpr int kRooms = 4;             ///< the reference runner's `LightWorld(rng, s, 4)`
  static constexpr int kNumFeatures = 17;      ///< see the class comment
  static constexpr int kMaxSense = 10;         ///< a sensor's reading on its object
  static constexpr double kDoorReward = 10.0;  ///< walking through an open door
  static constexpr double kSuccess = 0.9;      ///< probability an action is not disturbed
  static constexpr int kMaxCoordinate = 8;     ///< the reference's bound of row and column

  /// @brief One room: its size and where its key (row -1: none), lock and door are (the lock
  /// and the door in its walls).
  struct Room {
    int height;
    int width;
    int key_row;
    int key_column;
    int lock_row;
    int lock_column;
    int door_row;
    int door_column;
  };

  /// @brief The reference's rooms at a reset (the keys of rooms 0, 1 and 3 are redrawn when
  /// entered).
  static constexpr std::array<Room, kRooms> kInitialRooms{{
      {8, 7, 3, 1, 2, 6, 5, 6},
      {6, 5, 3, 2, 0, 3, 0, 1},
      {8, 5, -1, -1, 3, 4, 3, 0},
      {6, 7, 1, 1, 0, 4, 5, 2},
  }};

  /// @brief Builds the task and starts the first episode (draws a start and a key).
  /// @throws std::invalid_argument if max_steps is outside limits::kEpisodeSteps, or the seed
  /// is outside the reference generator's range with EnvRng::kReference.
  explicit LightWorld(LightWorldConfig cfg = {}) : cfg_(cfg), rng_(cfg.rng, cfg.seed) {
    detail::check_limit(cfg_.max_steps, limits::kEpisodeSteps, "max_steps", "LightWorld");
    reset();
  }

  /// @brief The current observation (17 features, see the class comment).
  [[nodiscard]] State sensation() const {
    const std::array<int, 12> sensors =
        sensors_of(row_, column_, have_key_, door_open_, rooms_[static_cast<std::size_t>(room_)]);
    State s(kNumFeatures);
    s[0] = row_;
    s[1] = column_;
    s[2] = have_key_ ? 1 : 0;
    s[3] = door_open_ ? 1 : 0;
    s[4] = room_;
    for (int i = 0; i < 12; ++i) {
      s[5 + i] = sensors[static_cast<std::size_t>(i)];
    }
    return s;
  }

  /// @brief Takes action `a` (stochastic: perhaps another, see LightWorldConfig) and returns 10
  /// if it walked through the open door, else 0.
  /// @throws std::out_of_range if a is outside [0, 6).
  double apply(Action a) {
    detail::check_action(a, kNumActions, "LightWorld::apply");
    const int act = cfg_.stochastic ? add_noise(a) : a;
    const Room& r = rooms_[static_cast<std::size_t>(room_)];
    const int top = r.height - 1;
    const int right = r.width - 1;
    double reward = 0.0;
    const auto at = [&](int row, int column) { return row_ == row && column_ == column; };
    // A move goes one cell inside the room, or onto the lock or the door in the wall ahead; else
    // through the open door if the agent stands in it and it is in that wall.
    if (act == kNorth) {
      if ((row_ < top - 1 || (r.lock_row == top && column_ == r.lock_column) ||
           (r.door_row == top && column_ == r.door_column)) &&
          column_ > 0 && column_ < right && row_ < top) {
        ++row_;
      } else if (door_open_ && at(r.door_row, r.door_column) && r.door_row == top) {
        enter_next_room();
        row_ = 0;
        reset_key();
        reward += kDoorReward;
      }
    }
    if (act == kEast) {
      if ((column_ < right - 1 || (r.lock_column == right && row_ == r.lock_row) ||
           (r.door_column == right && row_ == r.door_row)) &&
          row_ > 0 && row_ < top && column_ < right) {
        ++column_;
      } else if (door_open_ && at(r.door_row, r.door_column) && r.door_column == right) {
        enter_next_room();
        column_ = 0;
        if (room_ == 1) {
          row_ = 3;  // the reference's entry row into room 1; other rooms keep the row
        }
        reset_key();
        reward += kDoorReward;
      }
    }
    if (act == kSouth) {
      if ((row_ > 1 || (r.lock_row == 0 && column_ == r.lock_column) ||
           (r.door_row == 0 && column_ == r.door_column)) &&
          column_ > 0 && column_ < right && row_ > 0) {
        --row_;
      } else if (door_open_ && at(r.door_row, r.door_column) && r.door_row == 0) {
        enter_next_room();
        row_ = rooms_[static_cast<std::size_t>(room_)].height - 1;
        reset_key();
        reward += kDoorReward;
      }
    }
    if (act == kWest) {
      if ((column_ > 1 || (r.lock_column == 0 && row_ == r.lock_row) ||
           (r.door_column == 0 && row_ == r.door_row)) &&
          row_ > 0 && row_ < top && column_ > 0) {
        --column_;
      } else if (door_open_ && at(r.door_row, r.door_column) && r.door_column == 0) {
        enter_next_room();
        column_ = rooms_[static_cast<std::size_t>(room_)].width - 1;
        reset_key();
        reward += kDoorReward;
      }
    }
    if (act == kPickUp && at(r.key_row, r.key_column)) {
      have_key_ = true;
    }
    if (act == kPress && at(r.lock_row, r.lock_column) && have_key_) {
      door_open_ = true;
    }
    return reward;
  }

  /// @brief false: the task never ends (episodes end at max_steps()).
  [[nodiscard]] bool terminal() const { return false; }

  /// @brief Starts a new episode: the rooms as at the start, room 0 at a random inside cell
  /// (row, then column), without the key, the door shut, and room 0's key at a random inside
  /// cell (row, then column).
  void reset() {
    rooms_ = kInitialRooms;
    room_ = 0;
    row_ = rng_.uniform_discrete(1, rooms_[0].height - 2);
    column_ = rng_.uniform_discrete(1, rooms_[0].width - 2);
    have_key_ = false;
    door_open_ = false;
    reset_key();
  }

  /// @brief 6.
  [[nodiscard]] int num_actions() const { return kNumActions; }

  /// @brief All 0 .. [8, 8, 1, 1, 3, then 10 for every sensor] (the reference's).
  [[nodiscard]] FeatureBounds bounds() const {
    FeatureBounds b{State(kNumFeatures), State::Constant(kNumFeatures, kMaxSense)};
    b.max[0] = kMaxCoordinate;
    b.max[1] = kMaxCoordinate;
    b.max[2] = 1;
    b.max[3] = 1;
    b.max[4] = kRooms - 1;
    return b;
  }

  /// @brief [0, 10] (the reference's).
  [[nodiscard]] RewardRange reward_range() const { return RewardRange{0.0, kDoorReward}; }

  /// @brief The episode cap (config().max_steps).
  [[nodiscard]] int max_steps() const { return cfg_.max_steps; }

  /// @brief None (the reference gives its agents none on this task).
  std::vector<Experience> seed_experiences() { return {}; }

  /// @brief Puts the agent at `s` (tests, debugging): row, column, key, door and room from the
  /// first five features; the room's key where the key sensors place it (as the reference's
  /// setKey()), if the key is not held and the room has one.
  /// @throws std::invalid_argument if s is not 17 integers, the cell is outside the room, the
  /// key sensors place the key outside the room's inside, or a sensor disagrees with the state
  /// the others describe.
  void set_state(const State& s) {
    constexpr std::string_view where = "LightWorld::set_state";
    detail::check_state(s, kNumFeatures, where);
    for (int i = 0; i < kNumFeatures; ++i) {
      if (s[i] != std::floor(s[i])) {
        throw std::invalid_argument(std::string(where) + ": feature " + std::to_string(i) + " is " +
                                    std::to_string(s[i]) + ", expected an integer");
      }
    }
    const auto room = static_cast<int>(checked(s[4], 0, kRooms - 1, "room", where));
    Room r = rooms_[static_cast<std::size_t>(room)];
    const auto row = static_cast<int>(checked(s[0], 0, r.height - 1, "row", where));
    const auto column = static_cast<int>(checked(s[1], 0, r.width - 1, "column", where));
    const bool have_key = checked(s[2], 0, 1, "have key", where) != 0.0;
    const bool door_open = checked(s[3], 0, 1, "door open", where) != 0.0;
    if (!have_key && r.key_row >= 0) {
      const auto key_n = static_cast<int>(s[5]);
      const auto key_e = static_cast<int>(s[6]);
      const auto key_w = static_cast<int>(s[7]);
      const auto key_s = static_cast<int>(s[8]);
      r.key_row = row + (key_n > 0 ? kMaxSense - key_n : -kMaxSense + key_s);
      r.key_column = column + (key_e > 0 ? kMaxSense - key_e : -kMaxSense + key_w);
      checked(r.key_row, 1, r.height - 2, "the key's row", where);
      checked(r.key_column, 1, r.width - 2, "the key's column", where);
    }
    const std::array<int, 12> sensors = sensors_of(row, column, have_key, door_open, r);
    for (int i = 0; i < 12; ++i) {
      if (s[5 + i] != sensors[static_cast<std::size_t>(i)]) {
        throw std::invalid_argument(
            std::string(where) + ": sensor " + std::to_string(5 + i) + " is " +
            std::to_string(static_cast<int>(s[5 + i])) + ", expected " +
            std::to_string(sensors[static_cast<std::size_t>(i)]) + " in that state");
      }
    }
    rooms_[static_cast<std::size_t>(room)] = r;
    room_ = room;
    row_ = row;
    column_ = column;
    have_key_ = have_key;
    door_open_ = door_open;
  }

  /// @brief The planning grid: one bin per value of the row, column, key, door and room, and
  /// 3 bins for each of the key's N and E sensors (0, 1 to 9, 10: the key south of, north of or
  /// level with the agent; west, east or level), one bin for each other sensor: 9 x 9 x 2 x 2 x
  /// 4 x 3 x 3 = 11,664 cells. One bin per value of every feature would be 4e15 cells.
  [[nodiscard]] StateSpace state_space() const {
    std::vector<Axis> axes;
    const auto exact = [&](int hi) { axes.push_back(Axis{-0.5, hi + 0.5, hi + 1}); };
    exact(kMaxCoordinate);
    exact(kMaxCoordinate);
    exact(1);
    exact(1);
    exact(kRooms - 1);
    // Bins of width 9 from -8.5: [-8.5, 0.5) holds 0, [0.5, 9.5) 1 to 9, [9.5, 18.5] 10.
    for (int i = 0; i < 2; ++i) {
      axes.push_back(Axis{0.5 - (kMaxSense - 1), 0.5 + 2 * (kMaxSense - 1), 3});
    }
    for (int i = 7; i < kNumFeatures; ++i) {
      axes.push_back(Axis{-0.5, kMaxSense + 0.5, 1});
    }
    return StateSpace(std::move(axes));
  }

  /// @brief The configuration.
  [[nodiscard]] const LightWorldConfig& config() const { return cfg_; }

  /// @brief The name of save()'s section in a checkpoint.
  static constexpr std::string_view kCheckpointName = "LightWorld";

  /// @brief Writes the configuration (compared by load()), the generator, the state and every
  /// room's key, so that a loaded copy goes on exactly as this one would (docs/checkpoints.md).
  void save(BinaryWriter& w) const {
    w.boolean(cfg_.stochastic);
    w.i64(cfg_.max_steps);
    w.u64(cfg_.seed);
    rng_.save(w);
    w.i64(room_);
    w.i64(row_);
    w.i64(column_);
    w.boolean(have_key_);
    w.boolean(door_open_);
    for (const Room& r : rooms_) {
      w.i64(r.key_row);
      w.i64(r.key_column);
    }
  }

  /// @brief Reads what save() wrote; all or nothing (a throwing load leaves the task as it was).
  /// @throws CheckpointError if a setting or the generator's kind differs from this task's
  /// (naming both values) or a value is out of range (a cell outside its room, a key outside its
  /// room's inside, a key in room 2).
  void load(BinaryReader& r) {
    const auto same = [&](const char* what, auto in_file, auto own) {
      if (in_file != own) {
        r.fail(std::string("LightWorld ") + what + " is " + std::to_string(in_file) +
               " in the checkpoint but " + std::to_string(own) +
               " in the environment it is loaded into");
      }
    };
    same("stochastic", static_cast<int>(r.boolean("LightWorld stochastic")),
         static_cast<int>(cfg_.stochastic));
    same("max_steps", r.i64("LightWorld max_steps"), static_cast<std::int64_t>(cfg_.max_steps));
    same("seed", r.u64("LightWorld seed"), cfg_.seed);
    EnvRandom rng = rng_;
    rng.load(r, "LightWorld generator");
    const auto room = static_cast<int>(r.i64_in("LightWorld room", 0, kRooms - 1));
    const Room& here = kInitialRooms[static_cast<std::size_t>(room)];
    const auto row = static_cast<int>(r.i64_in("LightWorld row", 0, here.height - 1));
    const auto column = static_cast<int>(r.i64_in("LightWorld column", 0, here.width - 1));
    const bool have_key = r.boolean("LightWorld have key");
    const bool door_open = r.boolean("LightWorld door open");
    std::array<Room, kRooms> rooms = kInitialRooms;
    for (Room& k : rooms) {
      const bool none = k.key_row < 0;
      k.key_row =
          static_cast<int>(r.i64_in("LightWorld key row", none ? -1 : 1, none ? -1 : k.height - 2));
      k.key_column = static_cast<int>(
          r.i64_in("LightWorld key column", none ? -1 : 1, none ? -1 : k.width - 2));
    }
    rng_ = rng;
    rooms_ = rooms;
    room_ = room;
    row_ = row;
    column_ = column;
    have_key_ = have_key;
    door_open_ = door_open;
  }

 private:
  // The reference's noise: a move goes to either side with 0.05 each (0.1 in all, two draws),
  // a pick-up or a press does nothing (-1) with 0.1.
  int add_noise(Action a) {
    switch (a) {
      case kNorth:
      case kSouth:
        return rng_.bernoulli(kSuccess) ? a : (rng_.bernoulli(0.5) ? kEast : kWest);
      case kEast:
      case kWest:
        return rng_.bernoulli(kSuccess) ? a : (rng_.bernoulli(0.5) ? kNorth : kSouth);
      default:
        return rng_.bernoulli(kSuccess) ? a : -1;
    }
  }

  void enter_next_room() {
    room_ = (room_ + 1) % kRooms;
    have_key_ = rooms_[static_cast<std::size_t>(room_)].key_row < 0;  // room 2 has no key
    door_open_ = false;
  }

  // A new key position (row, then column) for the current room, unless its key is held or it
  // has none.
  void reset_key() {
    Room& r = rooms_[static_cast<std::size_t>(room_)];
    if (!have_key_ && r.key_row > -1) {
      r.key_row = rng_.uniform_discrete(1, r.height - 2);
      r.key_column = rng_.uniform_discrete(1, r.width - 2);
    }
  }

  // The 12 sensors [key N E W S, lock N E W S, door N E W S] of a state.
  static std::array<int, 12> sensors_of(
      int row, int column, bool have_key, bool door_open, const Room& r) {
    std::array<int, 12> s{};
    const auto sense = [&](int at, int object_row, int object_column) {
      if (object_row >= row) {
        s[static_cast<std::size_t>(at)] = kMaxSense - (object_row - row);  // N
      }
      if (object_column >= column) {
        s[static_cast<std::size_t>(at) + 1] = kMaxSense - (object_column - column);  // E
      }
      if (object_column <= column) {
        s[static_cast<std::size_t>(at) + 2] = kMaxSense - (column - object_column);  // W
      }
      if (object_row <= row) {
        s[static_cast<std::size_t>(at) + 3] = kMaxSense - (row - object_row);  // S
      }
    };
    if (!have_key) {
      sense(0, r.key_row, r.key_column);
    }
    sense(4, r.lock_row, r.lock_column);
    if (door_open) {
      sense(8, r.door_row, r.door_column);
    }
    return s;
  }

  static double checked(double x, int lo, int hi, std::string_view what, std::string_view where) {
    detail::check_range(x, lo, hi, what, where);
    return x;
  }

  LightWorldConfig cfg_;
  EnvRandom rng_;
  std::array<Room, kRooms> rooms_ = kInitialRooms;
  int room_ = 0;
  int row_ = 0;
  int column_ = 0;
  bool have_key_ = false;
  bool door_open_ = false;
};

static_assert(Environment<LightWorld>, "LightWorld must satisfy rtmba::Environment");

}  // namespace rtmba
