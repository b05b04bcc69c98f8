// Host side of fw_exported_policy, compiled and run at build time: a deterministic actor of
// a waypoints learner's shape (26-64-64-8, ReLU: two observed targets) written as a C++ header
// by the same writer `ccge train` and `ccge export` use
// (platform/host/include/ccge_host/policy_export.hpp), with probe inputs and the host's
// forward-pass outputs.
#include <cstdio>
#include <string>

#include "ccge/control/quadx_observation.hpp"
#include "ccge/nn/mlp.hpp"
#include "ccge_host/policy_export.hpp"

namespace {
using Actor = ccge::nn::Mlp<float, ccge::control::quadx_obs::size(2), 64, 64, 8, ccge::nn::ReLU>;
Actor g_actor;  // static storage
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: gen_exported_policy <output header>\n");
    return 2;
  }
  ccge::Rng rng(7);
  g_actor.init(rng);
  ccge::host::PolicyHeaderOptions options;
  options.source = "platform/cortex-m/examples/gen_exported_policy.cpp (a deterministic actor)";
  options.probes = 8;
  const std::string header = ccge::host::policy_header(g_actor, options);
  std::FILE* f = std::fopen(argv[1], "w");
  if (f == nullptr) {
    std::fprintf(stderr, "gen_exported_policy: cannot write %s\n", argv[1]);
    return 1;
  }
  const bool ok = std::fwrite(header.data(), 1, header.size(), f) == header.size();
  if (std::fclose(f) != 0 || !ok) {
    std::fprintf(stderr, "gen_exported_policy: writing %s failed\n", argv[1]);
    return 1;
  }
  return 0;
}
