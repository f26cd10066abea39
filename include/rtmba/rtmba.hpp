// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief Umbrella header: includes every public header of rtmba.

#include <rtmba/concepts.hpp>
#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>
#include <rtmba/util/state_space.hpp>
#include <rtmba/version.hpp>
