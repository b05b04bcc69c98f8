// The policies `ccge sitl` fetches from the SITL image (QuadX-Hover and QuadX-Waypoints at the
// image's hidden width), for `ccge eval`, whatever CCGE_TRAIN_SIZES builds: only the
// deterministic policy is instantiated here, not a learner.
#include "../sized_run_impl.hpp"
#include "../sizes.hpp"

namespace ccge::host::train {

std::unique_ptr<SizedPolicy> make_sitl_policy(const std::vector<std::uint8_t>& blob,
                                              nn::LoadError& error) {
  return make_sized_policy_for<HoverTask, kSitlHidden>(blob, error);
}

std::unique_ptr<SizedPolicy> make_sitl_waypoints_policy(const std::vector<std::uint8_t>& blob,
                                                        nn::LoadError& error) {
  return make_sized_policy_for<WaypointsTask, kSitlHidden>(blob, error);
}

}  // namespace ccge::host::train
