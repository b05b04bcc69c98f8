// A guard exported as a C++ header (ccge_host/guard_export.hpp, the writer of `ccge train`)
// flown on the target: the header's actor, critics and offsets are loaded into a
// ccge::rl::Guard with the QuadX PID oracle, which flies the header's probe sequence (reset
// once before the first probe, so the oracle's state evolves as it did on the host) at the
// header's deploy settings. Checked against the host's outputs:
//   actions (policy, oracle, executed): |diff| <= 1e-4 x max(1, the probe's largest |action|)
//   each critic's Q and U: relative 1e-4 against max(|value|, 1e-3 x the probe's largest)
//   improvement and k: |diff| <= 1e-4 x their float-noise scales (guard_export.hpp)
//   pilot and reason: exactly, except at a probe the header marks as a near tie (where either
//   decision is right; after a differing one the pilots are no longer compared, since the
//   hold may then differ). The generator picks lambda clear of every probe's k, so there are
//   none in this test's header.
// Then it counts the instructions of a guarded step against a plain policy step
// (DeterministicPolicy of the same sizes) on the same probes, and of the pieces (the oracle,
// the critics' decision). Exit status 0 = all match and nothing touched the heap, 1 = not.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "ccge/control/quadx_oracle.hpp"
#include "ccge/rl/guard.hpp"
#include "ccge/rl/policy.hpp"
#include "ccge_fw/instr_count.h"
#include "ccge_fw/runtime.h"
#include "ccge_fw/semihosting.h"
#include "exported_guard.hpp"

namespace {

namespace g = ccge_guard;
using Oracle = ccge::control::QuadXPidOracle;
using Guard =
    ccge::rl::Guard<float, g::kGuardObs, g::kGuardAct, g::kGuardHidden, g::kGuardCritics, Oracle>;
using Plain = ccge::rl::DeterministicPolicy<float, g::kGuardObs, g::kGuardAct, g::kGuardHidden>;
constexpr float kOracleDt = 1.0f / 30.0f;  // the header's oracle (its comment says)
constexpr float kTolerance = 1e-4f;
constexpr int kAct = g::kGuardAct;
constexpr int kCritics = g::kGuardCritics;

Guard g_guard(Oracle{kOracleDt});  // static storage: networks, workspaces, oracle
Plain g_plain;
Oracle g_oracle_alone{kOracleDt};

int g_mismatches = 0;
float g_worst = 0.0f;  // worst error relative to its tolerance's scale

void check(bool ok, float relative_error) {
  if (!ok) ++g_mismatches;
  if (relative_error > g_worst || relative_error != relative_error) g_worst = relative_error;
}

void check_actions(const float* got, const float* want) {
  float scale = 1.0f;
  for (int i = 0; i < kAct; ++i) scale = std::fmax(scale, std::fabs(want[i]));
  for (int i = 0; i < kAct; ++i) {
    const float err = std::fabs(got[i] - want[i]) / scale;
    check(err <= kTolerance, err);
  }
}

struct Counts {
  std::uint32_t min = 0xFFFFFFFFu, max = 0;
  std::uint64_t sum = 0;
  int n = 0;
  void add(std::uint32_t v) {
    min = std::min(min, v);
    max = std::max(max, v);
    sum += v;
    ++n;
  }
  std::uint32_t mean() const { return n > 0 ? static_cast<std::uint32_t>(sum / n) : 0; }
};

void print_counts(const char* name, const Counts& c) {
  ccge_fw_write("{\"fw_guard\": \"");
  ccge_fw_write(name);
  ccge_fw_write("\", \"hidden\": ");
  ccge_fw_write_i32(g::kGuardHidden);
  ccge_fw_write(", \"instructions_min\": ");
  ccge_fw_write_u32(c.min);
  ccge_fw_write(", \"instructions_mean\": ");
  ccge_fw_write_u32(c.mean());
  ccge_fw_write(", \"instructions_max\": ");
  ccge_fw_write_u32(c.max);
  ccge_fw_write("}\n");
}

}  // namespace

int main() {
  if (reinterpret_cast<std::uintptr_t>(g::kGuardActorParams) % 64 != 0 ||
      reinterpret_cast<std::uintptr_t>(g::kGuardCriticParams) % 64 != 0) {
    ccge_fw_write("fw_guard: parameter arrays are not 64-byte aligned\n");
    return 1;
  }
  g::load_parameters(g_guard.policy());
  std::copy(std::begin(g::kGuardActorParams), std::end(g::kGuardActorParams),
            g_plain.net().params().data());
  ccge::rl::GuardSettings settings;
  settings.lambda = g::kGuardLambda;
  settings.q_epsilon = g::kGuardQEpsilon;
  settings.uncertainty = static_cast<ccge::rl::Uncertainty>(g::kGuardUncertainty);
  settings.hold_steps = g::kGuardHoldSteps;
  if (g_guard.configure(settings) != nullptr) {
    ccge_fw_write("fw_guard: the header's settings are invalid: ");
    ccge_fw_write(g_guard.settings_error());
    ccge_fw_write("\n");
    return 1;
  }

  // The probe sequence, checked step by step.
  g_guard.reset();
  bool pilots_comparable = true;
  int pilot_mismatches = 0, oracle_steps = 0;
  Counts guarded;
  for (int p = 0; p < g::kGuardProbes; ++p) {
    const float* s = g::kGuardProbeInputs + p * g::kGuardObs;
    ccge_fw_count_start();
    const auto step = g_guard.step(s);
    guarded.add(ccge_fw_count_stop());
    oracle_steps += step.pilot == ccge::rl::Pilot::Oracle ? 1 : 0;

    check_actions(step.policy_action.data(), g::kGuardProbePolicyActions + p * kAct);
    check_actions(step.oracle_action.data(), g::kGuardProbeOracleActions + p * kAct);
    check_actions(step.action.data(), g::kGuardProbeActions + p * kAct);

    const float* want = g::kGuardProbeReadings + p * 4 * kCritics;
    float got[4 * kCritics];
    for (int c = 0; c < kCritics; ++c) {
      got[4 * c + 0] = step.readings.q_policy[c];
      got[4 * c + 1] = step.readings.u_policy[c];
      got[4 * c + 2] = step.readings.q_oracle[c];
      got[4 * c + 3] = step.readings.u_oracle[c];
    }
    float largest = 0.0f;
    for (int i = 0; i < 4 * kCritics; ++i) largest = std::fmax(largest, std::fabs(want[i]));
    for (int i = 0; i < 4 * kCritics; ++i) {
      const float ref = std::fmax(std::fmax(std::fabs(want[i]), 1e-3f * largest), 1e-30f);
      const float err = std::fabs(got[i] - want[i]) / ref;
      check(err <= kTolerance, err);
    }
    // k and the improvement, against their noise scales (from the host's readings).
    float u_scale = 0.0f, q_mean = 0.0f;
    for (int c = 0; c < kCritics; ++c) {
      u_scale += std::fabs(want[4 * c]) + std::fabs(want[4 * c + 1]) + std::fabs(want[4 * c + 2]) +
                 std::fabs(want[4 * c + 3]);
      q_mean += want[4 * c];
    }
    q_mean = std::fabs(q_mean / static_cast<float>(kCritics));
    const float k_scale = u_scale / std::fmax(q_mean, g::kGuardQEpsilon);
    const float k_err = std::fabs(step.k - g::kGuardProbeK[p]) / k_scale;
    const float i_err = std::fabs(step.improvement - g::kGuardProbeImprovement[p]) / u_scale;
    check(k_err <= kTolerance, k_err);
    check(i_err <= kTolerance, i_err);

    const bool same = (step.pilot == ccge::rl::Pilot::Oracle) == (g::kGuardProbePilots[p] != 0) &&
                      static_cast<int>(step.reason) == g::kGuardProbeReasons[p];
    if (pilots_comparable && !same) {
      if (g::kGuardProbeNearTie[p] != 0) {
        pilots_comparable = false;  // either decision is right; the holds may now differ
      } else {
        ++pilot_mismatches;
        ccge_fw_write("fw_guard: probe ");
        ccge_fw_write_i32(p);
        ccge_fw_write(": pilot or reason differs from the host's\n");
      }
    }
  }
  g_mismatches += pilot_mismatches;

  // The plain policy and the pieces, on the same probes.
  Counts plain, oracle_alone, decision;
  for (int p = 0; p < g::kGuardProbes; ++p) {
    const float* s = g::kGuardProbeInputs + p * g::kGuardObs;
    ccge_fw_count_start();
    const auto a = g_plain.act(s);
    plain.add(ccge_fw_count_stop());
    check_actions(a.data(), g::kGuardProbePolicyActions + p * kAct);
    ccge_fw_count_start();
    const auto o = g_oracle_alone.step(s);
    oracle_alone.add(ccge_fw_count_stop());
    ccge_fw_count_start();
    const auto d = g_guard.policy().decide(s, a.data(), o.data());
    decision.add(ccge_fw_count_stop());
    check(d.k == d.k, 0.0f);
  }

  print_counts("guarded_step", guarded);
  print_counts("policy_step", plain);
  print_counts("oracle_step", oracle_alone);
  print_counts("critic_decision", decision);
  ccge_fw_write("{\"fw_guard\": \"summary\", \"hidden\": ");
  ccge_fw_write_i32(g::kGuardHidden);
  ccge_fw_write(", \"ratio_mean_x1000\": ");
  ccge_fw_write_u32(
      plain.mean() > 0 ? static_cast<std::uint32_t>(1000ull * guarded.mean() / plain.mean()) : 0u);
  ccge_fw_write(", \"guard_bytes\": ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(sizeof(Guard)));
  ccge_fw_write(", \"policy_bytes\": ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(sizeof(Plain)));
  ccge_fw_write(", \"probes\": ");
  ccge_fw_write_i32(g::kGuardProbes);
  ccge_fw_write(", \"oracle_steps\": ");
  ccge_fw_write_i32(oracle_steps);
  ccge_fw_write(", \"host_oracle_steps\": ");
  ccge_fw_write_i32(g::kGuardProbeOracleSteps);
  ccge_fw_write(", \"hand_overs\": ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(g_guard.counts().handovers));
  ccge_fw_write(", \"hold_steps\": ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(g_guard.counts().hold_steps));
  ccge_fw_write(", \"mismatches\": ");
  ccge_fw_write_i32(g_mismatches);
  ccge_fw_write(", \"worst_error_x1e6\": ");
  ccge_fw_write_f32(g_worst * 1e6f, 3);
  ccge_fw_write("}\n");

  const bool ok = g_mismatches == 0 && g::kGuardProbes > 0 && ccge_fw_heap_requests() == 0;
  ccge_fw_write(ok ? "guard: PASS\n" : "guard: FAIL\n");
  return ok ? 0 : 1;
}
