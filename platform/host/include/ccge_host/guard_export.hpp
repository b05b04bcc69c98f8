// Writes a guard (ccge/rl/guard.hpp: actor, critics with their uncertainty offsets, and the
// decision settings) as a C++ header that firmware compiles in (no file system, no parser):
//
// clang-format off
//   alignas(64) inline constexpr float kGuardActorParams[]   the actor's flat Mlp array
//   alignas(64) inline constexpr float kGuardCriticParams[]  critic c at c * kGuardCriticParamCount
//   inline constexpr float kGuardUncertaintyOffsets[]        one per critic
//   template <typename Policy> void load_parameters(Policy&) copies them into guard.policy()
// clang-format on
//
// each array exactly as it is in memory (column-major weights, 16-element aligned segments,
// zero padding), printed with %.9g so that every float reads back bit for bit; the sizes, the
// uncertainty estimate, the training lambda, and probes: a short sequence of observations
// with what the host's Guard did on them at the given deploy settings, the oracle's state
// evolving over the sequence (the guard is reset once, before the first probe): the policy's
// action, the oracle's action, the executed action, who flew and why, k, the improvement and
// every critic's Q and U of both actions. A target flying the same guard and oracle over the
// same sequence must match.
//
// Decisions at a near tie: float noise between host and target (FMA contraction, summation
// order: ~1e-5 relative) can flip a decision whose k lies within that noise of lambda, or whose
// improvement is within it of 0. kGuardProbeNearTie marks those probes (|k - lambda| <=
// kGuardTieTolerance * k_scale, or |improvement| <= kGuardTieTolerance * u_scale, with
// u_scale = sum over critics of |Q| + |U| of both actions and k_scale = u_scale /
// max(|mean Q(s, a_pi)|, q_epsilon)); a target may decide either way there, and after a
// differing decision the hold may differ for a while, so its pilots are no longer comparable.
// The actions, k and the readings do not depend on earlier decisions (the oracle is stepped
// every step whoever flies), so they stay comparable throughout.
//
// Header-only and dependent on the core and the standard library only: `ccge train` /
// `ccge export` and the firmware test's build-time generator use this same writer.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>

#include "ccge/rl/guard.hpp"
#include "ccge/rl/guard_file.hpp"
#include "ccge_host/policy_export.hpp"

namespace ccge::host {

struct GuardHeaderOptions {
  std::string name_space = "ccge_guard";  // the header's namespace
  std::string source = "ccge";            // one line in the header's comment: what produced it
  std::string oracle = "the oracle";      // how to build the probes' oracle (the comment says)
};

// Relative tolerance for near ties (see above): 10x the largest host-target difference seen
// in the firmware golden test (forward passes, ~1e-5).
inline constexpr float kGuardTieTolerance = 1e-4f;

// The scales of a step's k and improvement, from its readings (see above).
template <typename T, int Critics>
void guard_step_scales(const rl::CriticReadings<T, Critics>& r, T q_epsilon, T& u_scale,
                       T& k_scale) noexcept {
  T sum = T(0), q_mean = T(0);
  for (int c = 0; c < Critics; ++c) {
    sum += std::fabs(r.q_policy[c]) + std::fabs(r.u_policy[c]) + std::fabs(r.q_oracle[c]) +
           std::fabs(r.u_oracle[c]);
    q_mean += r.q_policy[c];
  }
  q_mean = std::fabs(q_mean / static_cast<T>(Critics));
  u_scale = sum;
  k_scale = sum / (q_mean > q_epsilon ? q_mean : q_epsilon);
}

template <typename T, int Act, int Critics>
bool guard_step_near_tie(const rl::GuardStep<T, Act, Critics>& s, T lambda, T q_epsilon) noexcept {
  if (!s.evaluated) return false;
  T u_scale = T(0), k_scale = T(0);
  guard_step_scales(s.readings, q_epsilon, u_scale, k_scale);
  return std::fabs(s.k - lambda) <= kGuardTieTolerance * k_scale ||
         std::fabs(s.improvement) <= kGuardTieTolerance * u_scale;
}

// policy: the guard's parameters (a RolloutPolicy: guard.policy(), or one filled from
// Learner::export_rollout_parameters()). oracle: a fresh oracle as the target will build it
// (copied; reset before the first probe). info: the file header's fields (uncertainty
// estimate, training lambda and q_epsilon, task). deploy: the settings the probes fly with
// (its uncertainty must be info's). probe_observations: probes x Obs floats, in flight order.
template <typename Policy, typename Oracle>
std::string guard_header(const Policy& policy, const Oracle& oracle, const rl::GuardFileInfo& info,
                         const rl::GuardSettings& deploy, const float* probe_observations,
                         int probes, const GuardHeaderOptions& o = {}) {
  using Actor = typename Policy::Actor;
  using Critic = typename Policy::Critic;
  static_assert(std::is_same_v<typename Actor::Scalar, float>, "float guards only");
  constexpr int kObs = Policy::kObs, kAct = Policy::kAct, kHidden = Policy::kHidden,
                kCritics = Policy::kCritics;
  using Guard = rl::Guard<float, kObs, kAct, kHidden, kCritics, Oracle>;
  if (probes < 0 || (probes > 0 && probe_observations == nullptr)) probes = 0;

  std::string h;
  h.reserve((static_cast<std::size_t>(Actor::kParams) +
             static_cast<std::size_t>(kCritics) * Critic::kParams) *
                18 +
            static_cast<std::size_t>(probes) * (kObs + 8 * kAct + 4 * kCritics) * 18 + 8192);
  auto line = [&h](const std::string& s) { h += s + "\n"; };
  auto num = [](auto v) { return std::to_string(v); };
  auto flt = [](float v) {
    std::string s;
    detail::append_float(s, v);
    return s;
  };
  const std::string obs = num(kObs), hid = num(kHidden), act = num(kAct), crit = num(kCritics);
  const int uncertainty = static_cast<int>(info.uncertainty);

  line("// Generated by " + o.source + ". Do not edit.");
  line("// Written by ccge_host/guard_export.hpp.");
  line("//");
  line("// A CCGE guard (ccge/rl/guard.hpp): the actor ccge::nn::Mlp<float, " + obs + ", " + hid +
       ", " + hid + ", " + num(2 * kAct) + ", ccge::nn::ReLU>,");
  line("// " + crit + " critics ccge::nn::Mlp<float, " + num(kObs + kAct) + ", " + hid + ", " +
       hid + ", 2, ccge::nn::ReLU> (Q and the raw uncertainty head)");
  line("// and their uncertainty offsets; " + std::string(rl::kGuardUncertaintyNames[uncertainty]) +
       " uncertainty. The arrays are the networks' flat parameter");
  line("// arrays as they are in memory (column-major weights, 16-element aligned segments,");
  line("// zero padding). To fly it:");
  line("//");
  line("//   #include \"ccge/rl/guard.hpp\"");
  line("//   using Guard = ccge::rl::Guard<float, kGuardObs, kGuardAct, kGuardHidden,");
  line("//                                 kGuardCritics, YourOracle>;");
  line("//   static Guard guard(YourOracle(...));  // static storage");
  line("//   load_parameters(guard.policy());");
  line(
      "//   guard.configure({lambda, q_epsilon, ccge::rl::Uncertainty(kGuardUncertainty), hold});");
  line("//   guard.reset();                        // at every episode start");
  line("//   const auto s = guard.step(observation);  // execute s.action");
  line("//");
  line("// The probes fly this guard with lambda kGuardLambda, q_epsilon kGuardQEpsilon and hold");
  line("// kGuardHoldSteps, and the oracle " + o.oracle + ", reset before");
  line("// the first probe: inputs in flight order, and the host's policy action, oracle action,");
  line("// executed action, pilot (0 policy, 1 oracle), reason (ccge::rl::GuardReason), k,");
  line("// improvement and readings (per probe, per critic: Q and U of the policy's action, then");
  line("// of the oracle's). Expect ~1e-5 relative differences on a target (FMA contraction and");
  line("// summation order); kGuardProbeNearTie marks the probes whose decision lies within");
  line("// kGuardTieTolerance of flipping (ccge_host/guard_export.hpp says how that is judged).");

  bool finite = true;
  const auto check = [&finite](const float* v, int n) {
    for (int i = 0; i < n; ++i) finite = finite && std::isfinite(v[i]);
  };
  check(policy.actor().data(), Actor::kParams);
  for (int c = 0; c < kCritics; ++c) check(policy.critic(c).data(), Critic::kParams);
  for (int c = 0; c < kCritics; ++c) {
    const float b = policy.offset(c);
    check(&b, 1);
  }
  if (!finite) line("#error \"the exported guard has a non-finite parameter\"");
  if (deploy.error() != nullptr || deploy.uncertainty != info.uncertainty)
    line("#error \"the probes' deploy settings are invalid or not the trained uncertainty\"");
  line("#pragma once");
  line("");
  line("namespace " + o.name_space + " {");
  line("");
  line("inline constexpr int kGuardObs = " + obs + ";");
  line("inline constexpr int kGuardAct = " + act + ";");
  line("inline constexpr int kGuardHidden = " + hid + ";");
  line("inline constexpr int kGuardCritics = " + crit + ";");
  line("inline constexpr int kGuardActorParamCount = " + num(Actor::kParams) + ";");
  line("inline constexpr int kGuardCriticParamCount = " + num(Critic::kParams) + ";");
  line(
      "// ccge::rl::Uncertainty: 0 explicit (the critics' U heads), 1 implicit (ensemble spread), "
      "2 implicit-paper (ensemble variance and min Q).");
  line("inline constexpr int kGuardUncertainty = " + num(uncertainty) + ";");
  line("inline constexpr unsigned kGuardTask = " + num(info.task) + "u;");
  line("inline constexpr float kGuardTrainingLambda = " + flt(info.training_lambda) + ";");
  line("inline constexpr float kGuardTrainingQEpsilon = " + flt(info.training_q_epsilon) + ";");
  line("inline constexpr float kGuardLambda = " + flt(deploy.lambda) + ";");
  line("inline constexpr float kGuardQEpsilon = " + flt(deploy.q_epsilon) + ";");
  line("inline constexpr int kGuardHoldSteps = " + num(deploy.hold_steps) + ";");
  line("inline constexpr float kGuardTieTolerance = " + flt(kGuardTieTolerance) + ";");
  line("");
  h += "alignas(64) inline constexpr float kGuardActorParams[" + num(Actor::kParams) + "] = {";
  detail::append_array(h, policy.actor().data(), Actor::kParams, 8);
  h += "alignas(64) inline constexpr float kGuardCriticParams[" + num(kCritics) +
       " * kGuardCriticParamCount] = {";
  for (int c = 0; c < kCritics; ++c) {
    std::string a;
    detail::append_array(a, policy.critic(c).data(), Critic::kParams, 8);
    h += "\n    // critic " + num(c) + a.substr(0, a.size() - 4);
  }
  h += "\n};\n";
  float offsets[kCritics];
  for (int c = 0; c < kCritics; ++c) offsets[c] = policy.offset(c);
  h += "inline constexpr float kGuardUncertaintyOffsets[" + num(kCritics) + "] = {";
  detail::append_array(h, offsets, kCritics, 8);
  line("");
  line("// Copies the parameters into a ccge::rl::RolloutPolicy of these sizes (guard.policy()).");
  line("template <typename Policy>");
  line("void load_parameters(Policy& p) {");
  line("  static_assert(Policy::Actor::kParams == kGuardActorParamCount, \"actor size\");");
  line("  static_assert(Policy::Critic::kParams == kGuardCriticParamCount, \"critic size\");");
  line("  static_assert(Policy::kCritics == kGuardCritics, \"critics\");");
  line(
      "  for (int i = 0; i < kGuardActorParamCount; ++i) p.actor().data()[i] = "
      "kGuardActorParams[i];");
  line("  for (int c = 0; c < kGuardCritics; ++c) {");
  line("    for (int i = 0; i < kGuardCriticParamCount; ++i)");
  line("      p.critic(c).data()[i] = kGuardCriticParams[c * kGuardCriticParamCount + i];");
  line("    p.set_offset(c, kGuardUncertaintyOffsets[c]);");
  line("  }");
  line("}");
  line("");

  // The probes: the host's guard over the sequence.
  auto guard = std::make_unique<Guard>(oracle, deploy);
  {
    std::unique_ptr<float[]> flat(new float[Policy::kParams]);
    policy.export_parameters(flat.get());
    guard->policy().import_parameters(flat.get());
  }
  guard->reset();
  std::string in, pa, oa, ex, pilots, reasons, ks, imps, ties, readings;
  int near_ties = 0, oracle_steps = 0;
  for (int p = 0; p < probes; ++p) {
    const float* s = probe_observations + static_cast<std::size_t>(p) * kObs;
    const auto step = guard->step(s);
    auto block = [&p](std::string& out, const float* v, int n) {
      std::string a;
      detail::append_array(a, v, n, 8);
      out += "\n    // probe " + std::to_string(p) + a.substr(0, a.size() - 4);
    };
    block(in, s, kObs);
    block(pa, step.policy_action.data(), kAct);
    block(oa, step.oracle_action.data(), kAct);
    block(ex, step.action.data(), kAct);
    float r[4 * kCritics];
    for (int c = 0; c < kCritics; ++c) {
      r[4 * c + 0] = step.readings.q_policy[c];
      r[4 * c + 1] = step.readings.u_policy[c];
      r[4 * c + 2] = step.readings.q_oracle[c];
      r[4 * c + 3] = step.readings.u_oracle[c];
    }
    block(readings, r, 4 * kCritics);
    const bool tie = guard_step_near_tie(step, deploy.lambda, deploy.q_epsilon);
    near_ties += tie ? 1 : 0;
    oracle_steps += step.pilot == rl::Pilot::Oracle ? 1 : 0;
    const std::string sep = p % 16 == 0 ? "\n    " : " ";
    pilots += sep + (step.pilot == rl::Pilot::Oracle ? "1," : "0,");
    reasons += sep + num(static_cast<int>(step.reason)) + ",";
    ties += sep + (tie ? "1," : "0,");
    ks += (p % 8 == 0 ? "\n    " : " ") + flt(step.k) + ",";
    imps += (p % 8 == 0 ? "\n    " : " ") + flt(step.improvement) + ",";
  }
  const std::string dim = num(probes > 0 ? probes : 1);
  line("inline constexpr int kGuardProbes = " + num(probes) + ";");
  line("inline constexpr int kGuardProbeOracleSteps = " + num(oracle_steps) + ";");
  line("inline constexpr int kGuardProbeNearTies = " + num(near_ties) + ";");
  h += "inline constexpr float kGuardProbeInputs[" + dim + " * kGuardObs] = {" + in + "\n};\n";
  h += "inline constexpr float kGuardProbePolicyActions[" + dim + " * kGuardAct] = {" + pa +
       "\n};\n";
  h += "inline constexpr float kGuardProbeOracleActions[" + dim + " * kGuardAct] = {" + oa +
       "\n};\n";
  h += "inline constexpr float kGuardProbeActions[" + dim + " * kGuardAct] = {" + ex + "\n};\n";
  h += "inline constexpr unsigned char kGuardProbePilots[" + dim + "] = {" + pilots + "\n};\n";
  h += "inline constexpr unsigned char kGuardProbeReasons[" + dim + "] = {" + reasons + "\n};\n";
  h += "inline constexpr unsigned char kGuardProbeNearTie[" + dim + "] = {" + ties + "\n};\n";
  h += "inline constexpr float kGuardProbeK[" + dim + "] = {" + ks + "\n};\n";
  h += "inline constexpr float kGuardProbeImprovement[" + dim + "] = {" + imps + "\n};\n";
  h += "inline constexpr float kGuardProbeReadings[" + dim + " * 4 * kGuardCritics] = {" +
       readings + "\n};\n";
  line("");
  line("static_assert(sizeof(kGuardActorParams) / sizeof(float) == kGuardActorParamCount);");
  line("");
  line("}  // namespace " + o.name_space);
  return h;
}

}  // namespace ccge::host
