// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Umbrella header: includes every public header of rtmba.

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/agent/pid_controller.hpp>
#include <rtmba/agent/sequential_agent.hpp>
#include <rtmba/agent/texplore.hpp>
#include <rtmba/agent/threaded_rtmba.hpp>
#include <rtmba/concepts.hpp>
#include <rtmba/defaults.hpp>
#include <rtmba/env/car_velocity.hpp>
#include <rtmba/env/cart_pole.hpp>
#include <rtmba/env/energy_rooms.hpp>
#include <rtmba/env/four_rooms.hpp>
#include <rtmba/env/fuel_world.hpp>
#include <rtmba/env/gridworld.hpp>
#include <rtmba/env/light_world.hpp>
#include <rtmba/env/mountain_car.hpp>
#include <rtmba/env/stocks.hpp>
#include <rtmba/env/taxi.hpp>
#include <rtmba/env/two_rooms.hpp>
#include <rtmba/experiment/clock.hpp>
#include <rtmba/experiment/results.hpp>
#include <rtmba/experiment/runner.hpp>
#include <rtmba/model/experience_memory.hpp>
#include <rtmba/model/no_model.hpp>
#include <rtmba/model/random_forest.hpp>
#include <rtmba/model/regression_tree.hpp>
#include <rtmba/model/tabular_model.hpp>
#include <rtmba/planner/dyna.hpp>
#include <rtmba/planner/q_learning.hpp>
#include <rtmba/planner/uct.hpp>
#include <rtmba/planner/value_iteration.hpp>
#include <rtmba/planner/value_table.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/binary_io.hpp>
#include <rtmba/util/limits.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/snapshot_slot.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/util/stats.hpp>
#include <rtmba/util/striped_locks.hpp>
#include <rtmba/util/thread_priority.hpp>
#include <rtmba/util/validate.hpp>
#include <rtmba/version.hpp>
