// SPDX-License-Identifier: MIT
#pragma once

// The UCT settings and builder shared by the UCT tests.

#include <memory>

#include <rtmba/planner/uct.hpp>

namespace rtmba::test {

/// The discount of the UCT tests (the hand-computed values use it).
inline constexpr double kUctGamma = 0.9;

/// UCT's defaults with gamma kUctGamma and seed 11.
inline UCTConfig uct_config() {
  UCTConfig cfg;
  cfg.gamma = kUctGamma;
  cfg.seed = 11;
  return cfg;
}

/// A UCT over `M::space()` with `M::kActions` actions and `M::rewards()`, planning on `model`.
template <class M>
UCT<M> uct_for(M model, UCTConfig cfg = uct_config()) {
  UCT<M> uct(M::space(), M::kActions, M::rewards(), cfg);
  uct.set_model(std::make_shared<const M>(model));
  return uct;
}

}  // namespace rtmba::test
