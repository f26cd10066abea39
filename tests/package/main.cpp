// SPDX-License-Identifier: MIT
// A consumer of an installed rtmba: find_package(rtmba CONFIG REQUIRED) and one use of it.
#include <iostream>
#include <rtmba/rtmba.hpp>

int main() {
  rtmba::FeatureBounds bounds{rtmba::State(2), rtmba::State(2)};
  bounds.min << -1.2, -0.07;
  bounds.max << 0.6, 0.07;
  const auto space = rtmba::StateSpace::uniform(bounds, 100);
  std::cout << "rtmba " << rtmba::kVersion << ": " << space.size() << " cells\n";
  return space.size() == 10000 ? 0 : 1;
}
