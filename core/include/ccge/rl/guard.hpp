// The deployed guard: a trained policy flies, and hands control to a trusted oracle (the PID)
// whenever the critics say the oracle's action looks better once their uncertainty is counted.
// It is the CCGE rollout decision (paper section 4.1, eqs. 8-12, guidance.hpp) kept at
// deployment: a Simplex arrangement (a high-performance controller, a trusted fallback and a
// switch) whose switch is the critics' own confidence. (The paper's evaluation never defers
// to the oracle; here deferring is the point.)
//
//   Guard<T, Obs, Act, Hidden, Critics, Oracle> guard(oracle, settings);   // static storage
//   guard.policy().import_parameters(flat);      // Learner::export_rollout_parameters()
//   guard.reset();                               // episode start: the oracle, the hold
//   const auto s = guard.step(observation);      // execute s.action
//
// Each step, for observation s:
//   a_o  = oracle.step(s)      stepped every step, whoever flies (as in training), so its
//                              integrators follow the flight and it is ready to take over
//   a_pi = tanh(mean(s))       the deterministic policy (policy.hpp)
//   the critics evaluate (s, a_pi) and (s, a_o) in one batch-2 pass (critic_decision):
//   every critic's Q and U of both actions, the improvement and k (eqs. 9, 11)
//   the oracle flies when improvement > 0 and k >= lambda (eq. 12), or during a hold;
//   otherwise the policy.
// Hold (against chattering): on the step the oracle takes control, it keeps it for at least
// hold_steps further steps, whatever the decision says (a minimum dwell from the take-over;
// a decision for the oracle during the hold does not extend it). hold_steps = 0: no hold.
// Non-finite values anywhere (the observation, either action, any critic's Q or U, the
// improvement or k): the oracle flies and the step is counted; if the oracle's own action is
// not finite, zeros fly (the neutral command) and that is counted too. With a non-finite
// observation or action the critics are not run. The oracle sees every observation, a
// non-finite one too (as in training): coping with it is the oracle's part (QuadXPidOracle's
// output maps NaN to the neutral 0).
//
// lambda is a deploy-time choice: the training lambda chose when to learn from the oracle; at
// deployment it trades the policy's performance against the oracle's safety (larger: the
// policy flies more). lambda = +infinity never hands over on the decision (the guard then only
// catches non-finite values). The uncertainty estimate must be the one the critics were
// trained with (guard_file.hpp stores it). An invalid setting is refused by configure(): the
// guard then lets the oracle fly every step (reason InvalidSettings) and settings_error()
// names the field, like a Learner with an invalid configuration.
//
// Freestanding and allocation-free: the networks and workspaces are inside (tens to hundreds
// of KB: static storage or an arena, never the stack); step() allocates nothing (the test
// counts). Its cost is the same on every step with finite input (the critics always run,
// whoever flies, so the worst case is the usual case); a non-finite step is cheaper.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

#include "ccge/control/oracle.hpp"
#include "ccge/fields.hpp"
#include "ccge/optim/vector_ops.hpp"
#include "ccge/rl/guidance.hpp"
#include "ccge/rl/rollout_policy.hpp"

namespace ccge::rl {

// The deploy-time settings, listed once by for_each_field below (ccge/fields.hpp: the
// command line, validation and reports follow from the list). error(): the name of the
// first field outside its range, or null.
struct GuardSettings {
  float lambda = 0.1f;      // hand over when k >= lambda (eq. 12); +infinity: never
  float q_epsilon = 1e-3f;  // k = improvement / max(|mean Q(s, a_pi)|, q_epsilon)
  Uncertainty uncertainty = Uncertainty::Explicit;  // as the critics were trained
  int hold_steps = 0;  // further steps the oracle keeps control after taking it

  constexpr const char* error() const noexcept;
};

// As LearnerConfig's (learner.hpp): explicit, implicit, implicit-paper.
inline constexpr const char* kGuardUncertaintyNames[] = {"explicit", "implicit", "implicit-paper"};

template <typename S, typename F>
requires std::is_same_v<std::remove_const_t<S>, GuardSettings>
constexpr void for_each_field(S& s, F&& f) {
  using Real = FieldRef<S, float>;
  f(Number<Real>{"lambda", "hand over to the oracle when k >= lambda (inf: never)", s.lambda, 0.0f,
                 std::numeric_limits<float>::infinity()});
  f(Number<Real>{"q_epsilon", "k = improvement / max(|Q|, q_epsilon)", s.q_epsilon, 0.0f, 1e6f,
                 true, true});
  f(Choice<FieldRef<S, Uncertainty>>{"uncertainty",
                                     "the critics' uncertainty estimate (as trained)",
                                     s.uncertainty, kGuardUncertaintyNames, 3});
  f(Number<FieldRef<S, int>>{"hold_steps",
                             "steps the oracle keeps control after taking it, at least",
                             s.hold_steps, 0, 1000000});
}

// Defined after the field list: clang instantiates the constexpr first_invalid_field at
// its first use, where the list must already be declared.
constexpr const char* GuardSettings::error() const noexcept { return first_invalid_field(*this); }

enum class Pilot : std::uint8_t { Policy, Oracle };

enum class GuardReason : std::uint8_t {
  Decision,         // the CCGE decision chose the pilot
  Hold,             // the decision chose the policy, but the oracle's hold had not run out
  NonFinite,        // a non-finite value somewhere (GuardStep::non_finite says where)
  InvalidSettings,  // configure() refused the settings: the oracle flies every step
};

constexpr const char* describe(Pilot p) noexcept {
  return p == Pilot::Oracle ? "oracle" : "policy";
}
constexpr const char* describe(GuardReason r) noexcept {
  switch (r) {
    case GuardReason::Decision: return "decision";
    case GuardReason::Hold: return "hold";
    case GuardReason::NonFinite: return "non-finite";
    case GuardReason::InvalidSettings: return "invalid settings";
  }
  return "unknown";
}

// Where a step met a non-finite value (bits of GuardStep::non_finite).
namespace guard_non_finite {
inline constexpr std::uint8_t kObservation = 1u << 0;
inline constexpr std::uint8_t kPolicyAction = 1u << 1;
inline constexpr std::uint8_t kOracleAction = 1u << 2;
inline constexpr std::uint8_t kCriticOutput = 1u << 3;  // a Q or U of either action
inline constexpr std::uint8_t kDecision = 1u << 4;      // the improvement or k
}  // namespace guard_non_finite

// What one step did.
template <typename T, int ActSize, int Critics>
struct GuardStep {
  std::array<T, ActSize> action{};         // what to execute
  std::array<T, ActSize> policy_action{};  // tanh(mean); zeros for a non-finite observation
  std::array<T, ActSize> oracle_action{};  // as the oracle returned it
  Pilot pilot = Pilot::Policy;
  GuardReason reason = GuardReason::Decision;
  std::uint8_t non_finite = 0;            // guard_non_finite bits; 0 when everything was finite
  bool evaluated = false;                 // the critics ran (finite observation and actions)
  bool decision_for_oracle = false;       // improvement > 0 and k >= lambda (the decision alone)
  T k = T(0);                             // eq. 11 (0 when not evaluated)
  T improvement = T(0);                   // eq. 9 (0 when not evaluated)
  CriticReadings<T, Critics> readings{};  // every critic's Q and U of both actions
};

// Counters since construction (or reset_counts()); reset() at an episode start keeps them.
struct GuardCounts {
  std::uint64_t steps = 0;
  std::uint64_t oracle_steps = 0;       // steps the oracle flew (for any reason)
  std::uint64_t hold_steps = 0;         // ... of which only because of the hold
  std::uint64_t handovers = 0;          // policy -> oracle (the first step of an episode
                                        // counts as following the policy)
  std::uint64_t returns = 0;            // oracle -> policy
  std::uint64_t non_finite_steps = 0;   // steps with a non-finite value anywhere
  std::uint64_t non_finite_oracle = 0;  // ... of which the oracle's action (zeros flew)
};

template <typename T, int ObsSize, int ActSize, int Hidden, int Critics, typename Oracle>
class Guard {
  static_assert(std::is_same_v<T, float>, "the oracle interface is float");
  static_assert(control::Oracle<Oracle, ActSize>,
                "Oracle needs reset() and step(const float*) -> std::array<float, Act>");

 public:
  using Policy = RolloutPolicy<T, ObsSize, ActSize, Hidden, Critics>;
  using Step = GuardStep<T, ActSize, Critics>;
  using Action = std::array<T, ActSize>;
  static constexpr int kObs = ObsSize;
  static constexpr int kAct = ActSize;
  static constexpr int kHidden = Hidden;
  static constexpr int kCritics = Critics;

  explicit Guard(Oracle oracle, const GuardSettings& settings = {}) noexcept(
      std::is_nothrow_move_constructible_v<Oracle>)
      : oracle_(std::move(oracle)) {
    configure(settings);
  }

  // Null when the settings are valid (and taken), else the first invalid field's name (the
  // oracle then flies).
  const char* configure(const GuardSettings& settings) noexcept {
    settings_ = settings;
    settings_error_ = settings.error();
    if (settings_error_ == nullptr)
      policy_.configure({settings.uncertainty, settings.lambda, settings.q_epsilon}, true);
    return settings_error_;
  }
  const GuardSettings& settings() const noexcept { return settings_; }
  const char* settings_error() const noexcept { return settings_error_; }

  // The networks: import_parameters() of Learner::export_rollout_parameters()' flat array,
  // or load_guard_file() (guard_file.hpp), which validates first.
  Policy& policy() noexcept { return policy_; }
  const Policy& policy() const noexcept { return policy_; }
  Oracle& oracle() noexcept { return oracle_; }
  const Oracle& oracle() const noexcept { return oracle_; }

  // Episode start: the oracle's state, the hold; the policy is the pilot again.
  void reset() noexcept {
    oracle_.reset();
    pilot_ = Pilot::Policy;
    hold_left_ = 0;
  }

  const GuardCounts& counts() const noexcept { return counts_; }
  void reset_counts() noexcept { counts_ = {}; }
  Pilot pilot() const noexcept { return pilot_; }  // who flew the last step
  int hold_left() const noexcept { return hold_left_; }

  Step step(const T* observation) noexcept {
    namespace nf = guard_non_finite;
    Step s;
    const auto oracle_action = oracle_.step(observation);
    for (int i = 0; i < ActSize; ++i) s.oracle_action[i] = oracle_action[i];
    const bool oracle_finite = optim::all_finite<ActSize>(s.oracle_action.data());
    if (!oracle_finite) s.non_finite |= nf::kOracleAction;

    if (!optim::all_finite<ObsSize>(observation)) {
      s.non_finite |= nf::kObservation;  // policy_action stays zeros; no critic pass
    } else {
      s.policy_action = policy_.act_deterministic(observation);
      if (!optim::all_finite<ActSize>(s.policy_action.data())) s.non_finite |= nf::kPolicyAction;
    }

    if (settings_error_ == nullptr && s.non_finite == 0) {
      const GuidanceDecision<T> g =
          policy_.decide(observation, s.policy_action.data(), s.oracle_action.data(), &s.readings);
      s.evaluated = true;
      s.k = g.k;
      s.improvement = g.improvement;
      s.decision_for_oracle = g.follow_oracle;
      if (!readings_finite(s.readings)) s.non_finite |= nf::kCriticOutput;
      if (!std::isfinite(g.k) || !std::isfinite(g.improvement)) s.non_finite |= nf::kDecision;
    }

    // Who flies.
    if (settings_error_ != nullptr) {
      s.pilot = Pilot::Oracle;
      s.reason = GuardReason::InvalidSettings;
    } else if (s.non_finite != 0) {
      s.pilot = Pilot::Oracle;
      s.reason = GuardReason::NonFinite;
    } else if (s.decision_for_oracle) {
      s.pilot = Pilot::Oracle;
      s.reason = GuardReason::Decision;
    } else if (pilot_ == Pilot::Oracle && hold_left_ > 0) {
      s.pilot = Pilot::Oracle;
      s.reason = GuardReason::Hold;
    } else {
      s.pilot = Pilot::Policy;
      s.reason = GuardReason::Decision;
    }

    if (s.pilot == Pilot::Oracle) {
      for (int i = 0; i < ActSize; ++i) s.action[i] = oracle_finite ? s.oracle_action[i] : T(0);
    } else {
      s.action = s.policy_action;
    }

    // The hold: set on the take-over, counted down on every later step the oracle flies.
    if (s.pilot == Pilot::Oracle) {
      if (pilot_ == Pilot::Policy) {
        ++counts_.handovers;
        hold_left_ = settings_.hold_steps > 0 ? settings_.hold_steps : 0;
      } else if (hold_left_ > 0) {
        --hold_left_;
      }
    } else {
      if (pilot_ == Pilot::Oracle) ++counts_.returns;
      hold_left_ = 0;
    }
    pilot_ = s.pilot;

    ++counts_.steps;
    if (s.pilot == Pilot::Oracle) ++counts_.oracle_steps;
    if (s.reason == GuardReason::Hold) ++counts_.hold_steps;
    if (s.non_finite != 0) ++counts_.non_finite_steps;
    if (!oracle_finite) ++counts_.non_finite_oracle;
    return s;
  }

 private:
  static bool readings_finite(const CriticReadings<T, Critics>& r) noexcept {
    return optim::all_finite<Critics>(r.q_policy) && optim::all_finite<Critics>(r.u_policy) &&
           optim::all_finite<Critics>(r.q_oracle) && optim::all_finite<Critics>(r.u_oracle);
  }

  Policy policy_;
  Oracle oracle_;
  GuardSettings settings_{};
  const char* settings_error_ = nullptr;
  Pilot pilot_ = Pilot::Policy;
  int hold_left_ = 0;
  GuardCounts counts_{};
};

}  // namespace ccge::rl
