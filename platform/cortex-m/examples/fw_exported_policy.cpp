// A policy exported as a C++ header (ccge_host/policy_export.hpp, the writer of `ccge train`)
// compiled into firmware: kPolicyParams is a constexpr array in flash, copied into a
// DeterministicPolicy the way the header's comment says. The target's forward pass on the
// header's probe inputs is checked against the host's outputs (relative tolerance 1e-4;
// outputs near zero are judged against the probe's largest output), and so is the deployed
// action DeterministicPolicy::act() against tanh of the host's means (absolute tolerance
// 1e-4 x max(1, the probe's largest output)). The header is generated at build time by
// gen_exported_policy.cpp. Exit status 0 = all match, 1 = a mismatch.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>

#include "ccge/rl/policy.hpp"
#include "ccge_fw/semihosting.h"
#include "exported_policy.hpp"

namespace {

namespace p = ccge_policy;
// The header's own recipe (policy_export.hpp).
using Policy = ccge::rl::DeterministicPolicy<float, p::kPolicyObs, p::kPolicyAct, p::kPolicyHidden>;
static_assert(Policy::Net::kParams == p::kPolicyParamCount, "the header's parameter count");

Policy g_policy;  // static storage
Policy::Net::Workspace<1> g_ws;

constexpr float kRelativeTolerance = 1e-4f;

}  // namespace

int main() {
  if (reinterpret_cast<std::uintptr_t>(p::kPolicyParams) % 64 != 0) {
    ccge_fw_write("fw_exported_policy: kPolicyParams is not 64-byte aligned\n");
    return 1;
  }
  std::copy(std::begin(p::kPolicyParams), std::end(p::kPolicyParams),
            g_policy.net().params().data());

  constexpr int kOut = 2 * p::kPolicyAct;
  int mismatches = 0;
  float worst = 0.0f;
  for (int probe = 0; probe < p::kPolicyProbes; ++probe) {
    for (int i = 0; i < p::kPolicyObs; ++i)
      g_ws.input()(i, 0) = p::kPolicyProbeInputs[probe * p::kPolicyObs + i];
    g_policy.net().forward(g_ws);
    const float* want = p::kPolicyProbeOutputs + probe * kOut;
    float scale = 0.0f;
    for (int i = 0; i < kOut; ++i) scale = std::fmax(scale, std::fabs(want[i]));
    for (int i = 0; i < kOut; ++i) {
      const float got = g_ws.output()(i, 0);
      const float ref = std::fmax(std::fmax(std::fabs(want[i]), 1e-3f * scale), 1e-30f);
      const float err = std::fabs(got - want[i]) / ref;
      if (!(err <= kRelativeTolerance)) ++mismatches;
      if (err > worst || err != err) worst = err;
    }
    // The deployed action: tanh of the mean outputs, from the policy's own workspace.
    const auto action = g_policy.act(p::kPolicyProbeInputs + probe * p::kPolicyObs);
    for (int i = 0; i < p::kPolicyAct; ++i) {
      const float err = std::fabs(action[i] - std::tanh(want[i]));
      if (!(err <= kRelativeTolerance * std::fmax(scale, 1.0f))) ++mismatches;
    }
  }
  ccge_fw_write("fw_exported_policy: ");
  ccge_fw_write_i32(p::kPolicyProbes);
  ccge_fw_write(" probes, ");
  ccge_fw_write_i32(p::kPolicyParamCount);
  ccge_fw_write(" parameters, mismatches ");
  ccge_fw_write_i32(mismatches);
  ccge_fw_write(", worst relative error x1e6 ");
  ccge_fw_write_f32(worst * 1e6f, 3);
  ccge_fw_write(mismatches == 0 && p::kPolicyProbes > 0 ? "\nexported policy: PASS\n"
                                                        : "\nexported policy: FAIL\n");
  return mismatches == 0 && p::kPolicyProbes > 0 ? 0 : 1;
}
