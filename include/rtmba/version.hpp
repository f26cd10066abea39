// SPDX-License-Identifier: MIT
#pragma once

#define RTMBA_VERSION_MAJOR 0
#define RTMBA_VERSION_MINOR 1
#define RTMBA_VERSION_PATCH 0

namespace rtmba {

/// @brief The library version as "MAJOR.MINOR.PATCH".
inline constexpr const char* kVersion = "0.1.0";

}  // namespace rtmba
