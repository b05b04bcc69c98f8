// A firmware image built against the ccge package: it loads the policy and the guard that
// `ccge export` wrote as headers, flies the guard's probe sequence with the QuadX PID oracle
// and checks what it does against what the host did, and the policy alone on its own probes.
// Exit status 0 when everything matches (within 1e-4), 1 otherwise.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>

#include "ccge/control/quadx_oracle.hpp"  // ccge headers before any Eigen header
#include "ccge/rl/guard.hpp"
#include "ccge/rl/policy.hpp"
#include "ccge_fw/instr_count.h"
#include "ccge_fw/semihosting.h"
#include "guard.hpp"   // from ccge export: namespace ccge_guard
#include "policy.hpp"  // from ccge export: namespace ccge_policy

namespace {

namespace gh = ccge_guard;
namespace ph = ccge_policy;

using Policy =
    ccge::rl::DeterministicPolicy<float, ph::kPolicyObs, ph::kPolicyAct, ph::kPolicyHidden>;
using Guard = ccge::rl::Guard<float, gh::kGuardObs, gh::kGuardAct, gh::kGuardHidden,
                              gh::kGuardCritics, ccge::control::QuadXPidOracle>;

// Static storage: the networks and their workspaces are tens of KB.
Policy g_policy;
Guard g_guard(ccge::control::QuadXPidOracle(1.0f / 30.0f));  // the oracle the probes used

bool close(const float* got, const float* want, int n) {
  float scale = 1.0f;
  for (int i = 0; i < n; ++i) scale = std::fmax(scale, std::fabs(want[i]));
  for (int i = 0; i < n; ++i)
    if (!(std::fabs(got[i] - want[i]) <= 1e-4f * scale)) return false;
  return true;
}

}  // namespace

int main() {
  // The policy: its parameter array into the network, then act on the probes.
  std::copy(std::begin(ph::kPolicyParams), std::end(ph::kPolicyParams),
            g_policy.net().params().data());
  int bad = 0;
  for (int p = 0; p < ph::kPolicyProbes; ++p) {
    const auto a = g_policy.act(ph::kPolicyProbeInputs + p * ph::kPolicyObs);
    float want[ph::kPolicyAct];
    for (int i = 0; i < ph::kPolicyAct; ++i)
      want[i] = std::tanh(ph::kPolicyProbeOutputs[p * 2 * ph::kPolicyAct + i]);
    bad += close(a.data(), want, ph::kPolicyAct) ? 0 : 1;
  }

  // The guard: parameters, deploy settings, an episode over the probe sequence.
  gh::load_parameters(g_guard.policy());
  ccge::rl::GuardSettings settings;
  settings.lambda = gh::kGuardLambda;
  settings.q_epsilon = gh::kGuardQEpsilon;
  settings.uncertainty = static_cast<ccge::rl::Uncertainty>(gh::kGuardUncertainty);
  settings.hold_steps = gh::kGuardHoldSteps;
  if (g_guard.configure(settings) != nullptr) return 1;
  g_guard.reset();
  std::uint32_t worst = 0;
  bool pilots_comparable = true;  // until a near tie was decided the other way (guard_export.hpp)
  for (int p = 0; p < gh::kGuardProbes; ++p) {
    ccge_fw_count_start();
    const auto s = g_guard.step(gh::kGuardProbeInputs + p * gh::kGuardObs);
    worst = std::max(worst, ccge_fw_count_stop());
    bad +=
        close(s.action.data(), gh::kGuardProbeActions + p * gh::kGuardAct, gh::kGuardAct) ? 0 : 1;
    const bool same_pilot = (s.pilot == ccge::rl::Pilot::Oracle) == (gh::kGuardProbePilots[p] != 0);
    if (pilots_comparable && !same_pilot) {
      if (gh::kGuardProbeNearTie[p] != 0)
        pilots_comparable = false;
      else
        ++bad;
    }
  }

  ccge_fw_write("flight: policy probes ");
  ccge_fw_write_i32(ph::kPolicyProbes);
  ccge_fw_write(", guard probes ");
  ccge_fw_write_i32(gh::kGuardProbes);
  ccge_fw_write(", hand-overs ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(g_guard.counts().handovers));
  ccge_fw_write(", worst guarded step ");
  ccge_fw_write_u32(worst);
  ccge_fw_write(" instructions, mismatches ");
  ccge_fw_write_i32(bad);
  ccge_fw_write(bad == 0 ? "\nflight: PASS\n" : "\nflight: FAIL\n");
  return bad == 0 ? 0 : 1;
}
