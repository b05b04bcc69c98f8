// Layout of the QuadX observation vector shared by the tasks (sim/) and the oracles (core/):
// the attitude part of PyFlyt's QuadX with Euler angles (20 values), then the next
// `ObservedTargets` targets as body-frame deltas R^T (target - position), zero-padded when
// fewer targets remain. QuadX-Hover observes one "target": the hover point (0, 0, 1).
#pragma once

namespace ccge::control::quadx_obs {

inline constexpr int kAngularVelocity = 0;  // body frame p, q, r (rad/s)
inline constexpr int kEuler = 3;            // roll, pitch, yaw (rad)
inline constexpr int kLinearVelocity = 6;   // body frame (m/s)
inline constexpr int kPosition = 9;         // world frame (m)
inline constexpr int kPreviousAction = 12;  // the last normalised action (4)
inline constexpr int kThrottles = 16;       // motor throttle states in [0, 1] (4)
inline constexpr int kAttitudeSize = 20;
inline constexpr int kTargets = 20;  // first target delta (body frame, m), 3 per target

constexpr int size(int observed_targets) { return kAttitudeSize + 3 * observed_targets; }

}  // namespace ccge::control::quadx_obs
