// The CCGE decision (paper section 4.1, equations 8-12): whether the oracle's action a_o looks
// better than the policy's a_pi once the critic's epistemic uncertainty is counted.
//
//   Q_UB(s, a)         = Q(s, a) + E(s, a)                                  (eq. 8)
//   improvement        = Q_UB(s, a_o) - Q_UB(s, a_pi)                       (eq. 9)
//   k                  = improvement / |Q(s, a_pi)|                         (eq. 11)
//   follow the oracle  when improvement > 0 and k >= lambda                 (eqs. 10, 12)
//
// over an ensemble of n critics, as the reference code does it:
//   explicit (uncertainty head U_i):
//     improvement = [mean_i Q_i(s,a_o) + max_i U_i(s,a_o)]
//                 - [mean_i Q_i(s,a_pi) + min_i U_i(s,a_pi)]
//   implicit (ensemble only):
//     improvement = max_i Q_i(s,a_o) - min_i Q_i(s,a_pi)
//   k = improvement / max(|mean_i Q_i(s,a_pi)|, q_epsilon)
//
// and, as an option, the paper's own implicit form (section 4.3.1: the ensemble variance is
// the uncertainty E of eq. 8, and Q is the ensemble minimum, as SAC takes it):
//   implicit-paper:
//     Q_UB(s,a)   = min_i Q_i(s,a) + var_i Q_i(s,a)     (var: population variance, 1/n)
//     improvement = Q_UB(s,a_o) - Q_UB(s,a_pi)
//     k = improvement / max(|min_i Q_i(s,a_pi)|, q_epsilon)
// The magnitude in k's denominator is kept there too: eq. 11 divides by Q itself, which for
// the negative values of a task with step penalties would turn every positive improvement
// into a negative k (never follow), not what the equation is for.
//
// Deviations from the reference, both deliberate (docs/algorithm.md): the denominator is
// guarded by q_epsilon (the reference divides by |Q| unguarded, so Q ~ 0 gives inf or NaN);
// and a non-positive improvement never selects the oracle, so lambda = 0 means "follow the
// oracle whenever it looks better" rather than "also when equal". A non-finite k (from
// non-finite critic outputs) never selects the oracle either.
#pragma once

#include <cmath>
#include <cstdint>

namespace ccge::rl {

enum class Uncertainty : std::uint8_t {
  Explicit,       // learned uncertainty head (paper eqs. 15-17)
  Implicit,       // spread of the critic ensemble, as the reference code (max Q_o - min Q_pi)
  ImplicitPaper,  // the paper's section 4.3.1: ensemble variance in Q_UB, min Q (see above)
};

template <typename T>
struct GuidanceDecision {
  T improvement = T(0);  // eq. 9 (with the ensemble reductions above)
  T k = T(0);            // eq. 11
  bool follow_oracle = false;
};

// q_oracle[i], u_oracle[i]: critic i's value and uncertainty at (s, a_o); the same at (s, a_pi).
// u_* are ignored in the implicit variants (may be null there).
template <typename T>
GuidanceDecision<T> guidance_decision(Uncertainty mode, const T* q_oracle, const T* u_oracle,
                                      const T* q_policy, const T* u_policy, int critics, T lambda,
                                      T q_epsilon) noexcept {
  T q_o_mean = T(0), q_o_max = q_oracle[0];
  T q_p_mean = T(0), q_p_min = q_policy[0];
  for (int i = 0; i < critics; ++i) {
    q_o_mean += q_oracle[i];
    q_p_mean += q_policy[i];
    q_o_max = q_oracle[i] > q_o_max ? q_oracle[i] : q_o_max;
    q_p_min = q_policy[i] < q_p_min ? q_policy[i] : q_p_min;
  }
  q_o_mean /= static_cast<T>(critics);
  q_p_mean /= static_cast<T>(critics);

  GuidanceDecision<T> d;
  if (mode == Uncertainty::ImplicitPaper) {
    T q_o_min = q_oracle[0];
    T var_o = T(0), var_p = T(0);
    for (int i = 0; i < critics; ++i) {
      q_o_min = q_oracle[i] < q_o_min ? q_oracle[i] : q_o_min;
      var_o += (q_oracle[i] - q_o_mean) * (q_oracle[i] - q_o_mean);
      var_p += (q_policy[i] - q_p_mean) * (q_policy[i] - q_p_mean);
    }
    var_o /= static_cast<T>(critics);
    var_p /= static_cast<T>(critics);
    d.improvement = (q_o_min + var_o) - (q_p_min + var_p);  // eqs. 8, 9
    const T magnitude = std::fabs(q_p_min);
    d.k = d.improvement / (magnitude > q_epsilon ? magnitude : q_epsilon);  // eq. 11
    d.follow_oracle = std::isfinite(d.k) && d.improvement > T(0) && d.k >= lambda;
    return d;
  }
  if (mode == Uncertainty::Explicit) {
    T u_o_max = u_oracle[0], u_p_min = u_policy[0];
    for (int i = 1; i < critics; ++i) {
      u_o_max = u_oracle[i] > u_o_max ? u_oracle[i] : u_o_max;
      u_p_min = u_policy[i] < u_p_min ? u_policy[i] : u_p_min;
    }
    d.improvement = (q_o_mean + u_o_max) - (q_p_mean + u_p_min);
  } else {
    d.improvement = q_o_max - q_p_min;
  }
  const T magnitude = std::fabs(q_p_mean);
  d.k = d.improvement / (magnitude > q_epsilon ? magnitude : q_epsilon);
  d.follow_oracle = std::isfinite(d.k) && d.improvement > T(0) && d.k >= lambda;
  return d;
}

}  // namespace ccge::rl
