// Compile-time sizes of `ccge train` that are not a choice per run.
//
// The (hidden, batch) pairs the learner is built for are a CMake setting (CCGE_TRAIN_SIZES in
// platform/host/CMakeLists.txt): each pair is a separate instantiation of the learner for
// every task, so the list decides compile time and binary size. The tool lists what it
// supports in `ccge train --help` and refuses other pairs by name.
#pragma once

namespace ccge::host::train {

// The replay store's capacity (transitions). The paper's tables use 300k; its appendix on
// Ant-v4 finds 500k reduces CCGE's late-run degradation. On QuadX-Waypoints 500k keeps the
// oracle-guided flights of a 500k-step run, and the crash rate over 400-500k falls from 6.9%
// to 2.1% (docs/results.md). A checkpoint records the capacity; one written with another is
// refused.
inline constexpr int kReplayCapacity = 500000;

// The SITL firmware image's learner (platform/cortex-m/sitl/sitl_image.hpp; the image refuses
// a Hello with other sizes): `ccge sitl --target host` runs it in process, and `ccge eval`
// flies the QuadX-Hover policy of this width that `ccge sitl` fetches from the target.
inline constexpr int kSitlHidden = 32, kSitlBatch = 32, kSitlReplaySlots = 2064;

}  // namespace ccge::host::train
