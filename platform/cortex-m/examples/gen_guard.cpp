// Host side of fw_guard and fw_guard_h64, compiled and run at build time: a deterministic
// learner of the Waypoints shape `ccge train` uses (observation 23, action 4, two critics,
// explicit uncertainty; hidden 128, and 64 for boards with 256 KB of RAM) as a seeded Learner
// constructs it (its networks and uncertainty offsets, through export_rollout_parameters(): no
// update is run, which keeps this build-time program quick to compile; the target runs the
// same code on any values), written as a guard header by the writer `ccge train` and
// `ccge export` use
// (platform/host/include/ccge_host/guard_export.hpp), with probes and the host's guard
// decisions on them.
//
// The probes are a random walk through plausible QuadX observations (rates, attitude,
// velocity, position, previous action, throttles and the target's delta in their usual
// ranges, each moving a little per step), not a simulated flight: the firmware build has no
// simulator (this generator is compiled with the host compiler alone), and what the target
// must reproduce is the guard's arithmetic and the oracle's state over a sequence, which a
// correlated sequence of states exercises as a flight would. The deploy lambda is chosen in
// the widest gap between the probes' k values near their middle (relative to each k's
// float-noise scale) among those where the decision changes at least four times along the
// sequence, so that both pilots occur, hand-overs and returns happen and no decision is a near
// tie; the hold is 2 steps, so that it acts too. `ccge export` passes the observations of a
// real episode to the same writer.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "ccge/control/quadx_observation.hpp"
#include "ccge/control/quadx_oracle.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge_host/guard_export.hpp"

namespace {

namespace o = ccge::control::quadx_obs;
constexpr int kObs = o::size(1);  // 23: QuadX-Waypoints observing one target
constexpr int kAct = 4;
constexpr int kBatch = 16;
constexpr int kProbes = 32;
constexpr int kHold = 2;
constexpr float kOracleDt = 1.0f / 30.0f;
using Oracle = ccge::control::QuadXPidOracle;

// Half-widths of each observation component's range, and of its step per probe.
void ranges(float* range, float* step) {
  for (int i = 0; i < 3; ++i) {
    range[o::kAngularVelocity + i] = 2.0f;
    range[o::kEuler + i] = 0.5f;
    range[o::kLinearVelocity + i] = 1.5f;
    range[o::kPosition + i] = 3.0f;
    range[o::kTargets + i] = 3.0f;
  }
  for (int i = 0; i < 4; ++i) {
    range[o::kPreviousAction + i] = 1.0f;
    range[o::kThrottles + i] = 0.3f;  // about 0.45
  }
  for (int i = 0; i < kObs; ++i) step[i] = 0.3f * range[i];
}

std::vector<float> probe_walk(ccge::Rng& rng) {
  float range[kObs], step[kObs], s[kObs];
  ranges(range, step);
  for (int i = 0; i < kObs; ++i) s[i] = rng.uniform(-0.5f, 0.5f) * range[i];
  std::vector<float> out;
  for (int p = 0; p < kProbes; ++p) {
    for (int i = 0; i < kObs; ++i) {
      s[i] += rng.uniform(-1.0f, 1.0f) * step[i];
      s[i] = std::fmax(-range[i], std::fmin(range[i], s[i]));
      const float v = (i >= o::kThrottles && i < o::kThrottles + 4) ? 0.45f + s[i] : s[i];
      out.push_back(v);
    }
  }
  return out;
}

// The header of a guard of hidden width Hidden; empty on failure (said on stderr).
template <int Hidden>
std::string guard_header_of_width() {
  using Learner = ccge::rl::Learner<float, kObs, kAct, Hidden, kBatch, 2>;  // batch unused
  using Policy = ccge::rl::RolloutPolicy<float, kObs, kAct, Hidden, 2>;
  using Guard = ccge::rl::Guard<float, kObs, kAct, Hidden, 2, Oracle>;
  ccge::rl::LearnerConfig config;
  config.seed = 7;
  auto learner = std::make_unique<Learner>(config);
  ccge::Rng rng(2024);
  auto policy = std::make_unique<Policy>();
  {
    std::vector<float> flat(Learner::kRolloutParams);
    learner->export_rollout_parameters(flat.data());
    policy->import_parameters(flat.data());
  }
  const std::vector<float> probes = probe_walk(rng);

  // Each probe's k and its noise scale (k does not depend on lambda or the hold).
  ccge::rl::GuardFileInfo info;
  info.uncertainty = config.uncertainty;
  info.training_lambda = config.lambda;
  info.training_q_epsilon = config.q_epsilon;
  ccge::rl::GuardSettings deploy = ccge::rl::guard_settings(info, kHold);
  std::vector<float> k(kProbes), k_scale(kProbes);
  {
    auto g = std::make_unique<Guard>(Oracle(kOracleDt), deploy);
    std::vector<float> flat(Policy::kParams);
    policy->export_parameters(flat.data());
    g->policy().import_parameters(flat.data());
    g->reset();
    for (int p = 0; p < kProbes; ++p) {
      const auto s = g->step(probes.data() + p * kObs);
      float u_scale = 0.0f;
      ccge::host::guard_step_scales(s.readings, deploy.q_epsilon, u_scale, k_scale[p]);
      k[p] = s.improvement > 0.0f ? s.k : -1.0f;  // never for the oracle
    }
  }
  // lambda: among the midpoints between consecutive sorted k in the middle half where the
  // decision changes at least 4 times, the one farthest (relative to every probe's noise
  // scale) from all of them.
  std::vector<float> sorted = k;
  std::sort(sorted.begin(), sorted.end());
  float best = -1.0f, best_margin = -1.0f;
  for (int j = kProbes / 4; j < 3 * kProbes / 4; ++j) {
    const float lambda = 0.5f * (sorted[j] + sorted[j + 1]);
    if (!(lambda >= 0.0f)) continue;
    int changes = 0;
    for (int p = 1; p < kProbes; ++p) changes += (k[p] >= lambda) != (k[p - 1] >= lambda) ? 1 : 0;
    if (changes < 4) continue;
    float margin = 1e30f;
    for (int p = 0; p < kProbes; ++p)
      margin = std::fmin(margin, std::fabs(k[p] - lambda) / k_scale[p]);
    if (margin > best_margin) {
      best_margin = margin;
      best = lambda;
    }
  }
  if (!(best >= 0.0f) || best_margin <= 10.0f * ccge::host::kGuardTieTolerance) {
    std::fprintf(stderr, "gen_guard: hidden %d: no lambda clear of the probes' k (margin %g)\n",
                 Hidden, static_cast<double>(best_margin));
    return {};
  }
  deploy.lambda = best;

  ccge::host::GuardHeaderOptions options;
  options.source = "platform/cortex-m/examples/gen_guard.cpp (a deterministic learner, hidden " +
                   std::to_string(Hidden) + ")";
  options.oracle = "ccge::control::QuadXPidOracle(1.0f / 30.0f)";
  std::string header = ccge::host::guard_header(*policy, Oracle(kOracleDt), info, deploy,
                                                probes.data(), kProbes, options);
  if (header.find("kGuardProbeNearTies = 0;") == std::string::npos ||
      header.find("#error") != std::string::npos) {
    std::fprintf(stderr, "gen_guard: hidden %d: near ties in the probes, or an invalid guard\n",
                 Hidden);
    return {};
  }
  std::printf("gen_guard: hidden %d, lambda %g (margin %g noise scales)\n", Hidden,
              static_cast<double>(best), static_cast<double>(best_margin));
  return header;
}

bool write(const char* path, const std::string& text) {
  std::FILE* f = std::fopen(path, "w");
  if (f == nullptr) {
    std::fprintf(stderr, "gen_guard: cannot write %s\n", path);
    return false;
  }
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !ok) {
    std::fprintf(stderr, "gen_guard: writing %s failed\n", path);
    return false;
  }
  return true;
}

}  // namespace

// gen_guard <header, hidden 128> <header, hidden 64>
int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: gen_guard <header hidden 128> <header hidden 64>\n");
    return 2;
  }
  const std::string h128 = guard_header_of_width<128>();
  const std::string h64 = guard_header_of_width<64>();
  if (h128.empty() || h64.empty()) return 1;
  return write(argv[1], h128) && write(argv[2], h64) ? 0 : 1;
}
