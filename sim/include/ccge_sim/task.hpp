// The Gymnasium-like interface every task follows:
//   Observation reset(std::uint64_t seed);
//   StepResult step(const Action& normalised_action);   // action components in [-1, 1]
// with compile-time kObservationSize and kActionSize. Truncated episodes bootstrap in the
// learner, terminated ones do not, so the two flags are kept apart.
#pragma once

#include <array>
#include <cstdint>

namespace ccge::sim {

struct StepInfo {
  int targets_reached = 0;     // waypoint tasks: targets reached so far this episode
  bool crashed = false;        // collision with the ground (or anything)
  bool out_of_dome = false;    // left the flight dome
  bool diverged = false;       // non-finite simulator state: episode ended, state reset
  int clipped_actions = 0;     // action components outside [-1, 1] this step (clipped)
  int non_finite_actions = 0;  // NaN/inf action components this step (replaced by 0)
};

template <int ObservationSize>
struct StepResult {
  std::array<float, ObservationSize> observation{};
  float reward = 0.0f;
  bool terminated = false;
  bool truncated = false;
  StepInfo info;
};

}  // namespace ccge::sim
