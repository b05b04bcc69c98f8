// SAC-v2 / CCGE learner (core/include/ccge/rl/learner.hpp, guidance.hpp): the decision k on
// hand-worked values (the reference code's forms and the paper's implicit one), critic and
// uncertainty targets on hand-built networks, the per-sample loss choice, the ablations,
// AWAC's actor loss (hand-worked and by finite differences), gradients by finite differences,
// containment of non-finite values, checkpoints.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <type_traits>
#include <vector>

#include "ccge/nn/serialize.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge/rl/policy.hpp"

namespace {

using ccge::rl::guidance_decision;
using ccge::rl::GuidanceDecision;
using ccge::rl::LearnerConfig;
using ccge::rl::OracleUse;
using ccge::rl::Uncertainty;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---------------------------------------------------------------------------------------------
// The decision (eqs. 8-12), hand-worked.

TEST(Guidance, ExplicitHandWorked) {
  // Q(s,a_o) = {10, 12}, U(s,a_o) = {1, 3}; Q(s,a_pi) = {8, 10}, U(s,a_pi) = {2, 0.5}.
  // improvement = (11 + 3) - (9 + 0.5) = 4.5; k = 4.5 / |9| = 0.5.
  const double qo[] = {10, 12}, uo[] = {1, 3}, qp[] = {8, 10}, up[] = {2, 0.5};
  auto d = guidance_decision<double>(Uncertainty::Explicit, qo, uo, qp, up, 2, 0.1, 1e-3);
  EXPECT_DOUBLE_EQ(d.improvement, 4.5);
  EXPECT_DOUBLE_EQ(d.k, 0.5);
  EXPECT_TRUE(d.follow_oracle);
  EXPECT_TRUE(guidance_decision<double>(Uncertainty::Explicit, qo, uo, qp, up, 2, 0.5, 1e-3)
                  .follow_oracle);  // k == lambda follows (eq. 10: k >= lambda)
  EXPECT_FALSE(guidance_decision<double>(Uncertainty::Explicit, qo, uo, qp, up, 2, 0.51, 1e-3)
                   .follow_oracle);
}

TEST(Guidance, ImplicitHandWorked) {
  // improvement = max Q(s,a_o) - min Q(s,a_pi) = 12 - 8 = 4; k = 4 / |mean Q(s,a_pi)| = 4 / 9.
  const double qo[] = {10, 12}, qp[] = {8, 10};
  auto d = guidance_decision<double>(Uncertainty::Implicit, qo, nullptr, qp, nullptr, 2, 0.1, 1e-3);
  EXPECT_DOUBLE_EQ(d.improvement, 4.0);
  EXPECT_DOUBLE_EQ(d.k, 4.0 / 9.0);
  EXPECT_TRUE(d.follow_oracle);
}

// The paper's implicit form (section 4.3.1): Q_UB = min_i Q_i + var_i Q_i (population
// variance), k = improvement / |min_i Q_i(s,a_pi)|.
TEST(Guidance, ImplicitPaperHandWorked) {
  // Q(s,a_o) = {10, 12}: min 10, var 1 -> 11; Q(s,a_pi) = {8, 10}: min 8, var 1 -> 9.
  // improvement = 2, k = 2 / 8.
  const double qo[] = {10, 12}, qp[] = {8, 10};
  auto d =
      guidance_decision<double>(Uncertainty::ImplicitPaper, qo, nullptr, qp, nullptr, 2, 0.1, 1e-3);
  EXPECT_DOUBLE_EQ(d.improvement, 2.0);
  EXPECT_DOUBLE_EQ(d.k, 0.25);
  EXPECT_TRUE(d.follow_oracle);
  EXPECT_FALSE(
      guidance_decision<double>(Uncertainty::ImplicitPaper, qo, nullptr, qp, nullptr, 2, 0.26, 1e-3)
          .follow_oracle);
  // Where the two implicit forms disagree: Q(s,a_o) = {5, 6} (min 5, var 0.25 -> 5.25),
  // Q(s,a_pi) = {4, 8} (min 4, var 4 -> 8): the paper's improvement is 5.25 - 8 = -2.75 (never
  // follow); the reference's is max 6 - min 4 = 2, k = 2 / |mean 6| (follow).
  const double qo2[] = {5, 6}, qp2[] = {4, 8};
  const auto paper = guidance_decision<double>(Uncertainty::ImplicitPaper, qo2, nullptr, qp2,
                                               nullptr, 2, 0.1, 1e-3);
  EXPECT_DOUBLE_EQ(paper.improvement, -2.75);
  EXPECT_DOUBLE_EQ(paper.k, -2.75 / 4.0);
  EXPECT_FALSE(paper.follow_oracle);
  const auto reference =
      guidance_decision<double>(Uncertainty::Implicit, qo2, nullptr, qp2, nullptr, 2, 0.1, 1e-3);
  EXPECT_DOUBLE_EQ(reference.improvement, 2.0);
  EXPECT_DOUBLE_EQ(reference.k, 2.0 / 6.0);
  EXPECT_TRUE(reference.follow_oracle);
  // Negative values and three critics: Q(s,a_o) = {-10, -12, -14} (min -14, var 8/3),
  // Q(s,a_pi) = {-20, -20, -23} (min -23, var 2): improvement = (-14 + 8/3) - (-23 + 2),
  // k = improvement / 23.
  const double qo3[] = {-10, -12, -14}, qp3[] = {-20, -20, -23};
  const auto three = guidance_decision<double>(Uncertainty::ImplicitPaper, qo3, nullptr, qp3,
                                               nullptr, 3, 0.1, 1e-3);
  const double improvement = (-14.0 + 8.0 / 3.0) - (-23.0 + 2.0);
  EXPECT_NEAR(three.improvement, improvement, 1e-12);
  EXPECT_NEAR(three.k, improvement / 23.0, 1e-12);
  EXPECT_TRUE(three.follow_oracle);
  // min Q(s,a_pi) = 0: guarded by q_epsilon.
  const double qo4[] = {1, 1}, qp4[] = {0, 0};
  EXPECT_DOUBLE_EQ(guidance_decision<double>(Uncertainty::ImplicitPaper, qo4, nullptr, qp4, nullptr,
                                             2, 0.1, 1e-3)
                       .k,
                   1.0 / 1e-3);
}

TEST(Guidance, NegativeQUsesTheMagnitude) {
  // Q(s,a_pi) = {-20, -22} (mean -21), Q(s,a_o) = {-15, -17}, no uncertainty:
  // improvement = -16 - (-21) = 5 > 0, k = 5 / 21 (positive: the oracle is better).
  const double qo[] = {-15, -17}, uo[] = {0, 0}, qp[] = {-20, -22}, up[] = {0, 0};
  auto d = guidance_decision<double>(Uncertainty::Explicit, qo, uo, qp, up, 2, 0.1, 1e-3);
  EXPECT_DOUBLE_EQ(d.improvement, 5.0);
  EXPECT_DOUBLE_EQ(d.k, 5.0 / 21.0);
  EXPECT_TRUE(d.follow_oracle);
}

TEST(Guidance, NegativeImprovementNeverFollows) {
  const double qo[] = {1, 1}, uo[] = {0, 0}, qp[] = {3, 3}, up[] = {0, 0};
  auto d = guidance_decision<double>(Uncertainty::Explicit, qo, uo, qp, up, 2, 0.0, 1e-3);
  EXPECT_DOUBLE_EQ(d.improvement, -2.0);
  EXPECT_LT(d.k, 0.0);
  EXPECT_FALSE(d.follow_oracle);  // even with lambda = 0
  // Zero improvement with lambda = 0 does not follow either.
  const double qe[] = {3, 3};
  EXPECT_FALSE(
      guidance_decision<double>(Uncertainty::Explicit, qe, uo, qp, up, 2, 0.0, 1e-3).follow_oracle);
}

TEST(Guidance, QNearZeroIsGuardedByEpsilon) {
  // mean Q(s,a_pi) = 0: the reference divides by zero; here k = improvement / q_epsilon.
  const double qo[] = {0.5, 0.5}, uo[] = {0, 0}, qp[] = {1, -1}, up[] = {0, 0};
  auto d = guidance_decision<double>(Uncertainty::Explicit, qo, uo, qp, up, 2, 0.1, 1e-3);
  EXPECT_DOUBLE_EQ(d.improvement, 0.5);
  EXPECT_DOUBLE_EQ(d.k, 0.5 / 1e-3);
  EXPECT_TRUE(std::isfinite(d.k));
  EXPECT_TRUE(d.follow_oracle);
  // |Q| just above epsilon uses |Q|.
  const double qp2[] = {0.002, 0.002};
  EXPECT_DOUBLE_EQ(
      guidance_decision<double>(Uncertainty::Explicit, qo, uo, qp2, up, 2, 0.1, 1e-3).k,
      (0.5 - 0.002) / 0.002);
}

TEST(Guidance, NonFiniteNeverFollows) {
  const double qo[] = {kNaN, 1}, uo[] = {0, 0}, qp[] = {1, 1}, up[] = {0, 0};
  EXPECT_FALSE(
      guidance_decision<double>(Uncertainty::Explicit, qo, uo, qp, up, 2, 0.1, 1e-3).follow_oracle);
  const double qinf[] = {std::numeric_limits<double>::infinity(), 1};
  EXPECT_FALSE(guidance_decision<double>(Uncertainty::Explicit, qinf, uo, qp, up, 2, 0.1, 1e-3)
                   .follow_oracle);
}

// ---------------------------------------------------------------------------------------------
// Hand-built networks: a critic whose Q is g * x[j] + c and whose raw uncertainty is r (so
// U = softplus(r + b)); an actor with constant mean and log-std.

constexpr int kObs = 3, kAct = 2, kHid = 8, kBatch = 4;
using SmallLearner = ccge::rl::Learner<double, kObs, kAct, kHid, kBatch, 2>;
using Sample = SmallLearner::Sample;

template <typename Critic>
void make_linear_critic(Critic& net, int input, double g, double c, double raw_u) {
  net.params().set_zero();
  constexpr double kShift = 10.0;  // keeps the ReLU units active for |x| < 10
  net.template weight<0>()(0, input) = 1.0;
  net.template bias<0>()(0) = kShift;
  net.template weight<1>()(0, 0) = 1.0;
  net.template weight<2>()(0, 0) = g;
  net.template bias<2>()(0) = c - g * kShift;
  net.template bias<2>()(1) = raw_u;
}

template <typename Actor>
void make_constant_actor(Actor& net, const double (&mean)[kAct], const double (&log_std)[kAct]) {
  net.params().set_zero();
  for (int i = 0; i < kAct; ++i) {
    net.template bias<2>()(i) = mean[i];
    net.template bias<2>()(kAct + i) = log_std[i];
  }
}

double softplus(double x) { return std::max(x, 0.0) + std::log1p(std::exp(-std::fabs(x))); }

Sample make_sample(ccge::Rng& rng) {
  Sample s;
  for (int j = 0; j < kBatch; ++j) {
    for (int i = 0; i < kObs; ++i) {
      s.observation(i, j) = rng.uniform(-1.0f, 1.0f);
      s.next_observation(i, j) = rng.uniform(-1.0f, 1.0f);
    }
    for (int i = 0; i < kAct; ++i) {
      s.action(i, j) = rng.uniform(-0.9f, 0.9f);
      s.oracle_action(i, j) = rng.uniform(-0.9f, 0.9f);
    }
    s.reward(0, j) = rng.uniform(-2.0f, 2.0f);
    s.terminated(0, j) = 0;
    s.truncated(0, j) = 0;
  }
  return s;
}

LearnerConfig ccge_config(Uncertainty u = Uncertainty::Explicit) {
  LearnerConfig c;
  c.oracle = OracleUse::Both;
  c.uncertainty = u;
  c.seed = 7;
  return c;
}

TEST(Learner, RejectsInvalidConfiguration) {
  LearnerConfig c;
  c.gamma = 1.5f;
  auto l = std::make_unique<SmallLearner>(c);
  EXPECT_FALSE(l->ok());
  EXPECT_STREQ(l->config_error(), "gamma");  // the first field outside its range
  c = {};
  c.lambda = -1.0f;
  EXPECT_NE(c.error(), nullptr);
  c = {};
  c.q_epsilon = 0.0f;
  EXPECT_NE(c.error(), nullptr);
  c = {};
  c.tau = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(c.error(), nullptr);
  // An invalid learner never updates and acts with the oracle's action.
  ccge::Rng rng(1);
  const Sample s = make_sample(rng);
  const std::vector<double> before(l->actor().data(),
                                   l->actor().data() + SmallLearner::Actor::kParams);
  l->update(s);
  EXPECT_EQ(0, std::memcmp(before.data(), l->actor().data(), before.size() * sizeof(double)));
  const double obs[kObs] = {0, 0, 0}, oracle[kAct] = {0.25, -0.5};
  const auto d = l->act(obs, oracle);
  EXPECT_TRUE(d.followed_oracle);
  EXPECT_EQ(d.action[0], 0.25);
  EXPECT_EQ(d.action[1], -0.5);
}

// Critic targets: y = r + (1 - term)(gamma min_i Qbar_i - alpha log pi(a'|s')), with terminated
// and truncated samples; the uncertainty target and both losses by hand.
TEST(Learner, CriticAndUncertaintyTargetsHandWorked) {
  auto l = std::make_unique<SmallLearner>(ccge_config());
  const double mean[kAct] = {0.3, -0.2}, log_std[kAct] = {-1.0, -0.5};
  make_constant_actor(l->actor_for_testing(), mean, log_std);
  // Current critics: Q = 2 a_0 + 1 and Q = -a_1 - 3 (negative values), raw U = 0.5 / -1.
  make_linear_critic(l->critic_for_testing(0), kObs + 0, 2.0, 1.0, 0.5);
  make_linear_critic(l->critic_for_testing(1), kObs + 1, -1.0, -3.0, -1.0);
  // Targets: Qbar = 5 (constant) and Qbar = 0.5 s'_0 + 4; raw Ubar = 1 / 2.
  make_linear_critic(l->target_for_testing(0), 0, 0.0, 5.0, 1.0);
  make_linear_critic(l->target_for_testing(1), 0, 0.5, 4.0, 2.0);
  const double log_alpha = std::log(0.2);
  l->set_log_alpha(log_alpha);
  SmallLearner::ActBatch noise;
  noise << 0.5, -1.0, 0.0, 2.0,  //
      1.5, 0.25, -0.75, 0.0;
  l->set_fixed_noise_for_testing(&noise);

  ccge::Rng rng(3);
  Sample s = make_sample(rng);
  s.terminated(0, 1) = 1;  // no bootstrap
  s.truncated(0, 2) = 1;   // truncation still bootstraps
  s.reward(0, 3) = -7.5;

  const auto losses = l->critic_gradients(s);
  const double gamma = static_cast<double>(0.99f), alpha = 0.2;  // the config holds floats
  double loss_q = 0, loss_u = 0;
  for (int j = 0; j < kBatch; ++j) {
    // Next action and its log-probability (change of variables, by hand).
    double logp = 0;
    for (int i = 0; i < kAct; ++i) {
      const double sigma = std::exp(log_std[i]);
      const double u = mean[i] + sigma * noise(i, j);
      const double a = std::tanh(u);
      logp += -0.5 * noise(i, j) * noise(i, j) - log_std[i] - 0.5 * std::log(2 * M_PI) -
              std::log(1 - a * a);
    }
    EXPECT_NEAR(l->last_log_prob()(j), logp, 1e-9);
    const double qbar0 = 5.0, qbar1 = 0.5 * s.next_observation(0, j) + 4.0;
    const double not_done = 1.0 - s.terminated(0, j);
    const double y = s.reward(0, j) + not_done * (gamma * std::min(qbar0, qbar1) - alpha * logp);
    EXPECT_NEAR(l->last_target_q()(j), y, 1e-9) << "sample " << j;
    const double ubar0 = softplus(1.0 + l->uncertainty_offset(0));
    const double ubar1 = softplus(2.0 + l->uncertainty_offset(1));
    const double boot = gamma * not_done * std::min(ubar0, ubar1);
    EXPECT_NEAR(l->last_target_u_bootstrap()(j), boot, 1e-9);
    const double q0 = 2.0 * s.action(0, j) + 1.0, q1 = -s.action(1, j) - 3.0;
    const double u0 = softplus(0.5 + l->uncertainty_offset(0));
    const double u1 = softplus(-1.0 + l->uncertainty_offset(1));
    loss_q += ((q0 - y) * (q0 - y) + (q1 - y) * (q1 - y)) / kBatch;
    const double yu0 = std::sqrt((q0 - y) * (q0 - y) + boot * boot);
    const double yu1 = std::sqrt((q1 - y) * (q1 - y) + boot * boot);
    loss_u += ((u0 - yu0) * (u0 - yu0) + (u1 - yu1) * (u1 - yu1)) / kBatch;
  }
  EXPECT_NEAR(losses.q, loss_q, 1e-9 * std::max(1.0, loss_q));
  EXPECT_NEAR(losses.u, loss_u, 1e-9 * std::max(1.0, loss_u));
  // Terminated: the target is the reward alone, and nothing bootstraps the uncertainty.
  EXPECT_DOUBLE_EQ(l->last_target_q()(1), s.reward(0, 1));
  EXPECT_DOUBLE_EQ(l->last_target_u_bootstrap()(1), 0.0);
  EXPECT_GT(l->last_target_u_bootstrap()(2), 0.0);  // truncated: bootstraps

  // The implicit variants train no uncertainty head.
  auto li = std::make_unique<SmallLearner>(ccge_config(Uncertainty::Implicit));
  EXPECT_EQ(li->critic_gradients(s).u, 0.0);
  auto lp = std::make_unique<SmallLearner>(ccge_config(Uncertainty::ImplicitPaper));
  EXPECT_EQ(lp->critic_gradients(s).u, 0.0);
}

// Per-sample choice between the supervised loss and the SAC loss, and the loss value.
TEST(Learner, PerSampleLossChoiceHandWorked) {
  for (const Uncertainty mode :
       {Uncertainty::Explicit, Uncertainty::Implicit, Uncertainty::ImplicitPaper}) {
    auto l = std::make_unique<SmallLearner>(ccge_config(mode));
    const double mean[kAct] = {0.1, 0.0}, log_std[kAct] = {-2.0, -2.0};
    make_constant_actor(l->actor_for_testing(), mean, log_std);
    // Q_0 = 3 a_0 - 2, Q_1 = 3 a_0 - 2.5: Q grows with the first action component.
    make_linear_critic(l->critic_for_testing(0), kObs + 0, 3.0, -2.0, -50.0);
    make_linear_critic(l->critic_for_testing(1), kObs + 0, 3.0, -2.5, -50.0);
    const double alpha = 0.05;
    l->set_log_alpha(std::log(alpha));
    SmallLearner::ActBatch noise = SmallLearner::ActBatch::Zero();
    l->set_fixed_noise_for_testing(&noise);
    ccge::Rng rng(5);
    Sample s = make_sample(rng);
    // Oracle first components: far better, a little better, worse, equal.
    s.oracle_action.row(0) << 0.9, 0.15, -0.5, std::tanh(0.1);

    const double loss = l->actor_gradients(s);
    const double a0 = std::tanh(0.1), a1 = 0.0;
    double expected = 0;
    const double u_p[] = {softplus(-50.0 + l->uncertainty_offset(0)),
                          softplus(-50.0 + l->uncertainty_offset(1))};
    for (int j = 0; j < kBatch; ++j) {
      const double qo[] = {3 * s.oracle_action(0, j) - 2, 3 * s.oracle_action(0, j) - 2.5};
      const double qp[] = {3 * a0 - 2, 3 * a0 - 2.5};
      const GuidanceDecision<double> d =
          guidance_decision<double>(mode, qo, u_p, qp, u_p, 2, 0.1, 1e-3);
      EXPECT_EQ(l->last_supervision()(j), d.follow_oracle ? 1.0 : 0.0) << "sample " << j;
      double logp = 0;
      for (int i = 0; i < kAct; ++i) {
        const double a = i == 0 ? a0 : a1;
        logp += 2.0 - 0.5 * std::log(2 * M_PI) - std::log(1 - a * a);
      }
      if (d.follow_oracle) {
        const double e0 = a0 - s.oracle_action(0, j), e1 = a1 - s.oracle_action(1, j);
        expected += (e0 * e0 + e1 * e1) / kBatch;
      } else {
        expected -= std::min(qp[0], qp[1]) / kBatch;
      }
      expected += alpha * logp / kBatch;
    }
    EXPECT_NEAR(loss, expected, 1e-9);
    // Both branches are exercised: sample 0 (far better) is supervised in both variants; in
    // the implicit one sample 2 (worse: max Q_o = -3.5 < min Q_pi = 3 tanh(0.1) - 2.5) is not.
    EXPECT_EQ(l->last_supervision()(0), 1.0);
    if (mode == Uncertainty::Implicit) {
      EXPECT_EQ(l->last_supervision()(2), 0.0);
    }
  }
}

TEST(Learner, SacNeverSupervises) {
  LearnerConfig c;
  c.oracle = OracleUse::Off;
  auto l = std::make_unique<SmallLearner>(c);
  ccge::Rng rng(9);
  const Sample s = make_sample(rng);
  l->actor_gradients(s);
  EXPECT_EQ(l->last_supervision().sum(), 0.0);
  c.oracle = OracleUse::GuidanceOnly;
  auto g = std::make_unique<SmallLearner>(c);
  g->actor_gradients(s);
  EXPECT_EQ(g->last_supervision().sum(), 0.0);
}

// The ablations of the paper's section 5.1 (quadx-and-ccge.md 5): guidance only = the rollout
// override on and no supervised sample in the actor loss; supervision only = the supervised
// loss and no override; both = CCGE; off = SAC. On hand-built networks where the oracle's
// action is clearly better, so that the decision says "follow" for every sample.
TEST(Learner, AblationsSplitGuidanceFromSupervision) {
  const double mean[kAct] = {-0.5, 0.0}, log_std[kAct] = {-6.0, -6.0};
  const double obs[kObs] = {0.1, 0.2, 0.3}, better[kAct] = {0.5, 0.0};
  ccge::Rng rng(37);
  Sample s = make_sample(rng);
  s.oracle_action.row(0).setConstant(0.9);
  struct Case {
    OracleUse use;
    bool guidance, supervision;  // what the paper's ablation says each does
  };
  for (const Case k :
       {Case{OracleUse::Both, true, true}, Case{OracleUse::GuidanceOnly, true, false},
        Case{OracleUse::SupervisionOnly, false, true}, Case{OracleUse::Off, false, false}}) {
    const OracleUse use = k.use;
    LearnerConfig c = ccge_config();
    c.oracle = use;
    auto l = std::make_unique<SmallLearner>(c);
    make_constant_actor(l->actor_for_testing(), mean, log_std);
    make_linear_critic(l->critic_for_testing(0), kObs + 0, 4.0, -1.0, -200.0);
    make_linear_critic(l->critic_for_testing(1), kObs + 0, 4.0, -1.0, -200.0);
    // The decision itself says "follow" whatever the oracle use.
    const double a_pi[kAct] = {std::tanh(-0.5), 0.0};
    ASSERT_TRUE(l->decide_one(obs, a_pi, better).follow_oracle);
    const auto d = l->act(obs, better);
    EXPECT_EQ(d.followed_oracle, k.guidance) << static_cast<int>(use);
    EXPECT_EQ(l->stats().oracle_decisions, k.guidance ? 1u : 0u);
    SmallLearner::ActBatch noise = SmallLearner::ActBatch::Zero();
    l->set_fixed_noise_for_testing(&noise);
    l->actor_gradients(s);
    EXPECT_EQ(l->last_supervision().sum(), k.supervision ? kBatch : 0.0) << static_cast<int>(use);
  }
}

// ---------------------------------------------------------------------------------------------
// Gradients by finite differences (double, random networks, fixed noise).

template <typename F>
double max_rel_error(double* params, int n, const double* analytic, F&& loss) {
  double worst = 0;
  for (int k = 0; k < n; ++k) {
    const double saved = params[k];
    const double h = 1e-5 * std::max(1.0, std::fabs(saved));
    params[k] = saved + h;
    const double up = loss();
    params[k] = saved - h;
    const double down = loss();
    params[k] = saved;
    const double numeric = (up - down) / (2 * h);
    const double scale = std::max({std::fabs(numeric), std::fabs(analytic[k]), 1e-3});
    worst = std::max(worst, std::fabs(numeric - analytic[k]) / scale);
  }
  return worst;
}

void check_actor_gradient(OracleUse use, Uncertainty mode) {
  LearnerConfig c = ccge_config(mode);
  c.oracle = use;
  c.lambda = 0.05f;
  auto l = std::make_unique<SmallLearner>(c);
  l->set_log_alpha(std::log(0.3));
  ccge::Rng rng(11);
  SmallLearner::ActBatch noise;
  for (int j = 0; j < kBatch; ++j)
    for (int i = 0; i < kAct; ++i) noise(i, j) = rng.normal();
  l->set_fixed_noise_for_testing(&noise);
  const Sample s = make_sample(rng);
  l->actor_gradients(s);
  const SmallLearner::Row sup = l->last_supervision();
  std::vector<double> analytic(l->actor_gradient().data(),
                               l->actor_gradient().data() + SmallLearner::Actor::kParams);
  auto& actor = l->actor_for_testing();
  const double err =
      max_rel_error(actor.data(), SmallLearner::Actor::kParams, analytic.data(),
                    [&] { return l->actor_loss_pieces(s, std::exp(std::log(0.3))); });
  // The supervision choice must not flip under the perturbations, or the loss is not smooth.
  l->actor_loss_pieces(s, 0.3);
  EXPECT_EQ(sup, l->last_supervision());
  EXPECT_LT(err, 1e-6);
}

TEST(Learner, ActorGradientThroughCriticsMatchesFiniteDifferences) {
  check_actor_gradient(OracleUse::Off, Uncertainty::Explicit);
  check_actor_gradient(OracleUse::Both, Uncertainty::Explicit);
  check_actor_gradient(OracleUse::Both, Uncertainty::Implicit);
  check_actor_gradient(OracleUse::Both, Uncertainty::ImplicitPaper);
}

TEST(Learner, ActorGradientMixesSupervisedAndSacSamples) {
  // A linear critic makes the decision differ between samples; FD still agree. No offsets:
  // the decision then rests on Q alone.
  LearnerConfig c = ccge_config();
  c.uncertainty_offset_scale = 0.0f;
  auto l = std::make_unique<SmallLearner>(c);
  make_linear_critic(l->critic_for_testing(0), kObs + 0, 3.0, -2.0, -60.0);
  make_linear_critic(l->critic_for_testing(1), kObs + 0, 3.0, -2.2, -60.0);
  SmallLearner::ActBatch noise = SmallLearner::ActBatch::Constant(0.3);
  l->set_fixed_noise_for_testing(&noise);
  ccge::Rng rng(13);
  Sample s = make_sample(rng);
  s.oracle_action.row(0) << 0.9, -0.9, 0.8, -0.8;
  l->actor_gradients(s);
  const double supervised = l->last_supervision().sum();
  EXPECT_GT(supervised, 0.0);
  EXPECT_LT(supervised, kBatch);
  std::vector<double> analytic(l->actor_gradient().data(),
                               l->actor_gradient().data() + SmallLearner::Actor::kParams);
  const double a = l->alpha();
  const double err = max_rel_error(l->actor_for_testing().data(), SmallLearner::Actor::kParams,
                                   analytic.data(), [&] { return l->actor_loss_pieces(s, a); });
  EXPECT_LT(err, 1e-6);
}

// The reference loss is evaluated here, independently of the learner's loss code: critic k's
// forward pass, its squared TD error against the learner's target y, and for the explicit head
// (softplus(raw + b_k) - y_U)^2 with y_U held at its value before the perturbation (the
// reference's stop-gradient).
TEST(Learner, CriticGradientMatchesFiniteDifferences) {
  for (const Uncertainty mode :
       {Uncertainty::Explicit, Uncertainty::Implicit, Uncertainty::ImplicitPaper}) {
    LearnerConfig c = ccge_config(mode);
    c.uncertainty_offset_scale = 1.0f;  // keep softplus away from its linear regime
    auto l = std::make_unique<SmallLearner>(c);
    SmallLearner::ActBatch noise = SmallLearner::ActBatch::Constant(-0.4);
    l->set_fixed_noise_for_testing(&noise);
    ccge::Rng rng(17);
    Sample s = make_sample(rng);
    s.terminated(0, 0) = 1;
    l->critic_gradients(s);
    const SmallLearner::Row y = l->last_target_q();
    const SmallLearner::Row boot = l->last_target_u_bootstrap();
    for (int k = 0; k < 2; ++k) {
      auto& critic = l->critic_for_testing(k);
      auto ws = std::make_unique<SmallLearner::Critic::Workspace<kBatch>>();
      ws->input().topRows<kObs>() = s.observation;
      ws->input().bottomRows<kAct>() = s.action;
      critic.forward(*ws);
      SmallLearner::Row y_u;
      for (int j = 0; j < kBatch; ++j) {
        const double e = ws->output()(0, j) - y(j);
        y_u(j) = std::sqrt(e * e + boot(j) * boot(j));
      }
      const double b = l->uncertainty_offset(k);
      auto loss = [&] {
        critic.forward(*ws);
        double total = 0;
        for (int j = 0; j < kBatch; ++j) {
          const double e = ws->output()(0, j) - y(j);
          total += e * e / kBatch;
          if (mode == Uncertainty::Explicit) {
            const double eu = softplus(ws->output()(1, j) + b) - y_u(j);
            total += eu * eu / kBatch;
          }
        }
        return total;
      };
      std::vector<double> analytic(l->critic_gradient(k).data(),
                                   l->critic_gradient(k).data() + SmallLearner::Critic::kParams);
      const double err =
          max_rel_error(critic.data(), SmallLearner::Critic::kParams, analytic.data(), loss);
      EXPECT_LT(err, 1e-6) << "critic " << k;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// AWAC's actor loss: V(s) = min_i Q_i(s, a_pi), A = min_i Q_i(s, a_b) - V(s) at the stored
// action a_b, w = B softmax(A / lambda), L = mean[-w log pi(a_b|s)] + mean[alpha log pi(a_pi|s)].

LearnerConfig awac_config() {
  LearnerConfig c;
  c.oracle = OracleUse::Off;
  c.actor_loss = ccge::rl::ActorLoss::Awac;
  c.seed = 41;
  return c;
}

// log pi(a|s) of a tanh-Gaussian with the given mean and log-std, by the change of variables.
double tanh_gaussian_log_prob(const double* a, const double* mean, const double* log_std, int n) {
  double lp = 0;
  for (int i = 0; i < n; ++i) {
    const double sigma = std::exp(log_std[i]);
    const double eps = (std::atanh(a[i]) - mean[i]) / sigma;
    lp += -0.5 * eps * eps - log_std[i] - 0.5 * std::log(2 * M_PI) - std::log(1 - a[i] * a[i]);
  }
  return lp;
}

TEST(Learner, AwacWeightsAndLossHandWorked) {
  auto l = std::make_unique<SmallLearner>(awac_config());
  const double mean[kAct] = {0.1, 0.0}, log_std[kAct] = {-1.0, -0.5};
  make_constant_actor(l->actor_for_testing(), mean, log_std);
  // Q_0 = 3 a_0 - 2, Q_1 = 3 a_0 - 2.5: min_i Q_i = 3 a_0 - 2.5.
  make_linear_critic(l->critic_for_testing(0), kObs + 0, 3.0, -2.0, 0.0);
  make_linear_critic(l->critic_for_testing(1), kObs + 0, 3.0, -2.5, 0.0);
  const double alpha = 0.2;
  l->set_log_alpha(std::log(alpha));
  SmallLearner::ActBatch noise = SmallLearner::ActBatch::Zero();  // a_pi = tanh(mean)
  l->set_fixed_noise_for_testing(&noise);
  ccge::Rng rng(43);
  Sample s = make_sample(rng);
  s.action.row(0) << 0.9, 0.15, -0.5, 1.0;  // the last at the bound: clamped before atanh
  s.action.row(1) << 0.3, -0.7, 0.0, 0.2;

  const double loss = l->actor_gradients(s);
  const double lambda = static_cast<double>(0.3f);
  const double limit = SmallLearner::kAwacActionLimit;
  const double a_pi[kAct] = {std::tanh(0.1), 0.0};
  const double v = 3 * a_pi[0] - 2.5;
  double adv[kBatch], z = 0;
  for (int j = 0; j < kBatch; ++j) {  // the critics see the stored action as it is
    adv[j] = (3 * s.action(0, j) - 2.5) - v;
    z += std::exp(adv[j] / lambda);
  }
  const double logp_pi = tanh_gaussian_log_prob(a_pi, mean, log_std, kAct);
  double expected = 0;
  for (int j = 0; j < kBatch; ++j) {
    const double w = kBatch * std::exp(adv[j] / lambda) / z;
    const double a_b[kAct] = {std::min(s.action(0, j), limit), s.action(1, j)};  // clamped
    const double logp_b = tanh_gaussian_log_prob(a_b, mean, log_std, kAct);
    EXPECT_NEAR(l->last_advantages()(j), adv[j], 1e-9) << "sample " << j;
    EXPECT_NEAR(l->last_awac_weights()(j), w, 1e-9) << "sample " << j;
    EXPECT_NEAR(l->last_stored_log_prob()(j), logp_b, 1e-6 * std::max(1.0, std::fabs(logp_b)));
    expected += (-w * logp_b + alpha * logp_pi) / kBatch;
  }
  EXPECT_NEAR(loss, expected, 1e-6 * std::max(1.0, std::fabs(expected)));
  EXPECT_NEAR(l->last_awac_weights().sum(), kBatch, 1e-9);
  EXPECT_EQ(l->last_supervision().sum(), 0.0);
  EXPECT_TRUE(std::isfinite(l->last_stored_log_prob()(3)));
  // The best stored action (0.9 and 1.0 -> the bound) weighs most; the worst least.
  EXPECT_GT(l->last_awac_weights()(3), l->last_awac_weights()(0));
  EXPECT_LT(l->last_awac_weights()(2), l->last_awac_weights()(1));
}

// The gradient against finite differences of an independent evaluation of the loss (this
// test's own tanh-Gaussian log-densities on the actor's outputs), with the weights held at
// their values, as AWAC holds them (no gradient through the advantages).
TEST(Learner, AwacActorGradientMatchesFiniteDifferences) {
  auto l = std::make_unique<SmallLearner>(awac_config());
  const double alpha = 0.3;
  l->set_log_alpha(std::log(alpha));
  ccge::Rng rng(47);
  SmallLearner::ActBatch noise;
  for (int j = 0; j < kBatch; ++j)
    for (int i = 0; i < kAct; ++i) noise(i, j) = rng.normal();
  l->set_fixed_noise_for_testing(&noise);
  const Sample s = make_sample(rng);
  const double loss = l->actor_gradients(s);
  const SmallLearner::Row w = l->last_awac_weights();
  EXPECT_GT(w.maxCoeff() - w.minCoeff(), 0.1);  // the weights do differ between samples
  std::vector<double> analytic(l->actor_gradient().data(),
                               l->actor_gradient().data() + SmallLearner::Actor::kParams);
  auto& actor = l->actor_for_testing();
  auto ws = std::make_unique<SmallLearner::Actor::Workspace<kBatch>>();
  auto reference = [&] {
    ws->input() = s.observation;
    actor.forward(*ws);
    double total = 0;
    for (int j = 0; j < kBatch; ++j) {
      double mean[kAct], log_std[kAct], a_pi[kAct], a_b[kAct];
      for (int i = 0; i < kAct; ++i) {
        mean[i] = ws->output()(i, j);
        log_std[i] = std::clamp(ws->output()(kAct + i, j), -20.0, 2.0);
        a_pi[i] = std::tanh(mean[i] + std::exp(log_std[i]) * noise(i, j));
        a_b[i] = s.action(i, j);
      }
      total += (-w(j) * tanh_gaussian_log_prob(a_b, mean, log_std, kAct) +
                alpha * tanh_gaussian_log_prob(a_pi, mean, log_std, kAct)) /
               kBatch;
    }
    return total;
  };
  EXPECT_NEAR(reference(), loss, 1e-9 * std::max(1.0, std::fabs(loss)));
  const double err =
      max_rel_error(actor.data(), SmallLearner::Actor::kParams, analytic.data(), reference);
  EXPECT_LT(err, 1e-6);
}

TEST(Learner, AwacUpdatesInFloatAndNeverSupervises) {
  using L = ccge::rl::Learner<float, 26, 4, 32, 16, 2>;
  LearnerConfig c = awac_config();
  auto l = std::make_unique<L>(c);
  L::Sample s;
  ccge::Rng rng(53);
  for (int j = 0; j < 16; ++j) {
    for (int i = 0; i < 26; ++i) s.observation(i, j) = s.next_observation(i, j) = rng.normal();
    for (int i = 0; i < 4; ++i) s.action(i, j) = s.oracle_action(i, j) = rng.uniform(-1, 1);
    s.action(0, j) = 1.0f;  // a clipped oracle action at the bound
    s.reward(0, j) = rng.uniform(-1.0f, 100.0f);
    s.terminated(0, j) = s.truncated(0, j) = 0;
  }
  for (int i = 0; i < 20; ++i) l->update(s);
  EXPECT_EQ(l->stats().actor_steps, 20u);
  EXPECT_EQ(l->stats().rejected_actor_steps, 0u);
  EXPECT_EQ(l->stats().supervised_samples, 0u);
  EXPECT_TRUE(std::isfinite(l->stats().actor_loss));
  // AWAC's configuration travels with the learner's state.
  std::vector<std::uint8_t> blob(L::kStateBytes);
  ASSERT_EQ(l->save(blob.data(), blob.size()), blob.size());
  auto b = std::make_unique<L>();
  ASSERT_EQ(b->load(blob.data(), blob.size()), L::LoadError::Ok);
  EXPECT_EQ(b->config().actor_loss, ccge::rl::ActorLoss::Awac);
  EXPECT_EQ(b->config().awac_lambda, 0.3f);
}

// ---------------------------------------------------------------------------------------------
// Updates, containment, rollout decision, checkpoints.

TEST(Learner, NonFiniteBatchIsSkippedAndCounted) {
  auto l = std::make_unique<SmallLearner>(ccge_config());
  ccge::Rng rng(19);
  Sample s = make_sample(rng);
  s.reward(0, 2) = kNaN;  // the replay store refuses these; a direct caller might not
  std::vector<std::uint8_t> before(SmallLearner::kStateBytes);
  l->save(before.data(), before.size());
  EXPECT_FALSE(l->update_critics(s));
  EXPECT_EQ(l->stats().rejected_critic_steps, 1u);
  s.reward(0, 2) = 0.0;
  s.observation(1, 0) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(l->update_actor_and_alpha(s));
  EXPECT_EQ(l->stats().rejected_actor_steps, 1u);
  // No weight, moment, target or alpha changed (the stats and the RNG stream aside).
  std::vector<std::uint8_t> after(SmallLearner::kStateBytes);
  l->save(after.data(), after.size());
  const std::size_t weights_end =
      SmallLearner::kHeaderBytes +
      sizeof(double) * (SmallLearner::Actor::kParams + 4 * SmallLearner::Critic::kParams + 3) +
      SmallLearner::ActorOptimizer::kStateBytes + 2 * SmallLearner::CriticOptimizer::kStateBytes +
      SmallLearner::AlphaOptimizer::kStateBytes;
  EXPECT_EQ(0, std::memcmp(before.data(), after.data(), weights_end));
}

TEST(Learner, UpdateMovesEveryNetworkAndTargetsFollowByPolyak) {
  auto l = std::make_unique<SmallLearner>(ccge_config());
  ccge::Rng rng(23);
  const Sample s = make_sample(rng);
  std::vector<double> critic0(l->critic(0).data(),
                              l->critic(0).data() + SmallLearner::Critic::kParams);
  std::vector<double> target0(l->target_critic(0).data(),
                              l->target_critic(0).data() + SmallLearner::Critic::kParams);
  const double alpha0 = l->alpha();
  l->update(s);
  EXPECT_EQ(l->stats().critic_steps, 1u);
  EXPECT_EQ(l->stats().actor_steps, 1u);
  EXPECT_NE(l->alpha(), alpha0);
  for (int k = 0; k < SmallLearner::Critic::kParams; ++k) {
    const double expected = 0.98 * target0[k] + 0.02 * l->critic(0).data()[k];
    EXPECT_NEAR(l->target_critic(0).data()[k], expected, 1e-12);
  }
  EXPECT_NE(0, std::memcmp(critic0.data(), l->critic(0).data(), critic0.size() * sizeof(double)));
}

TEST(Learner, RolloutDecisionFollowsTheOracleWhenItLooksBetter) {
  auto l = std::make_unique<SmallLearner>(ccge_config());
  const double mean[kAct] = {-0.5, 0.0}, log_std[kAct] = {-6.0, -6.0};
  make_constant_actor(l->actor_for_testing(), mean, log_std);
  // Both critics: Q = 4 a_0 - 1, equal uncertainty offsets removed (raw U very negative).
  make_linear_critic(l->critic_for_testing(0), kObs + 0, 4.0, -1.0, -200.0);
  make_linear_critic(l->critic_for_testing(1), kObs + 0, 4.0, -1.0, -200.0);
  const double obs[kObs] = {0.1, 0.2, 0.3};
  const double better[kAct] = {0.5, 0.0}, worse[kAct] = {-0.9, 0.0};
  const auto d = l->act(obs, better);
  EXPECT_TRUE(d.followed_oracle);
  EXPECT_EQ(d.action[0], 0.5);
  EXPECT_NEAR(d.policy_action[0], std::tanh(-0.5), 2e-2);
  // improvement = 4 (0.5 - tanh(-0.5 + tiny)) ; k = improvement / |4 tanh(-0.5) - 1|
  const double q_pi = 4 * d.policy_action[0] - 1;
  EXPECT_NEAR(d.k, (4 * 0.5 - 1 - q_pi) / std::fabs(q_pi), 1e-6);
  const auto w = l->act(obs, worse);
  EXPECT_FALSE(w.followed_oracle);
  EXPECT_EQ(w.action[0], w.policy_action[0]);
  EXPECT_EQ(l->stats().decisions, 2u);
  EXPECT_EQ(l->stats().oracle_decisions, 1u);
  // Evaluation: tanh(mean), no oracle.
  const auto e = l->act_deterministic(obs);
  EXPECT_DOUBLE_EQ(e[0], std::tanh(-0.5));
  // Supervision only: the rollout never defers.
  LearnerConfig c = ccge_config();
  c.oracle = OracleUse::SupervisionOnly;
  l->reset(c);
  make_constant_actor(l->actor_for_testing(), mean, log_std);
  make_linear_critic(l->critic_for_testing(0), kObs + 0, 4.0, -1.0, -200.0);
  make_linear_critic(l->critic_for_testing(1), kObs + 0, 4.0, -1.0, -200.0);
  EXPECT_FALSE(l->act(obs, better).followed_oracle);
}

TEST(Learner, NonFiniteObservationIsCountedAndAnsweredWithTheOracle) {
  auto l = std::make_unique<SmallLearner>(ccge_config());
  const double obs[kObs] = {0.0, kNaN, 0.0}, oracle[kAct] = {0.1, 0.2};
  const auto d = l->act(obs, oracle);
  EXPECT_TRUE(d.followed_oracle);
  EXPECT_EQ(d.action[1], 0.2);
  EXPECT_EQ(l->stats().rejected_observations, 1u);
  const auto e = l->act_deterministic(obs);
  EXPECT_EQ(e[0], 0.0);
  EXPECT_EQ(l->stats().rejected_observations, 2u);
}

// The deployed policy (policy.hpp): what `ccge eval` and firmware run from policy.bin.
TEST(DeterministicPolicy, ActsAsTheLearnerAfterSaveAndLoad) {
  auto l = std::make_unique<SmallLearner>(ccge_config());
  ccge::Rng rng(31);
  for (int i = 0; i < 3; ++i) l->update(make_sample(rng));  // trained, not just initialised
  std::vector<std::uint8_t> blob(ccge::nn::serialized_size<SmallLearner::Actor>());
  ASSERT_EQ(ccge::nn::save(l->actor(), blob.data(), blob.size()), blob.size());
  using Policy = ccge::rl::DeterministicPolicy<double, kObs, kAct, kHid>;
  static_assert(std::is_same_v<Policy::Net, SmallLearner::Actor>);
  auto p = std::make_unique<Policy>();
  ASSERT_EQ(ccge::nn::load(p->net(), blob.data(), blob.size()), ccge::nn::LoadError::Ok);
  for (int t = 0; t < 20; ++t) {
    double obs[kObs];
    for (double& o : obs) o = rng.uniform(-2.0f, 2.0f);
    const auto want = l->act_deterministic(obs);
    const auto got = p->act(obs);
    for (int i = 0; i < kAct; ++i) EXPECT_EQ(got[i], want[i]) << "step " << t << ", action " << i;
  }
  EXPECT_EQ(p->rejected_observations(), 0u);
}

TEST(DeterministicPolicy, TanhOfTheMeanAndZerosForNonFiniteObservations) {
  auto p = std::make_unique<ccge::rl::DeterministicPolicy<double, kObs, kAct, kHid>>();
  const double mean[kAct] = {0.7, -2.0}, log_std[kAct] = {1.0, -3.0};
  make_constant_actor(p->net(), mean, log_std);
  const double obs[kObs] = {0.1, -0.4, 3.0};
  const auto a = p->act(obs);
  EXPECT_DOUBLE_EQ(a[0], std::tanh(0.7));  // the log-std never enters the action
  EXPECT_DOUBLE_EQ(a[1], std::tanh(-2.0));
  const double bad[kObs] = {0.0, 0.0, std::numeric_limits<double>::infinity()};
  const auto z = p->act(bad);
  EXPECT_EQ(z[0], 0.0);
  EXPECT_EQ(z[1], 0.0);
  EXPECT_EQ(p->rejected_observations(), 1u);
}

TEST(Learner, CheckpointRoundTripContinuesIdentically) {
  auto a = std::make_unique<SmallLearner>(ccge_config());
  ccge::Rng rng(29);
  for (int i = 0; i < 5; ++i) a->update(make_sample(rng));
  std::vector<std::uint8_t> blob(SmallLearner::kStateBytes);
  ASSERT_EQ(a->save(blob.data(), blob.size()), SmallLearner::kStateBytes);
  auto b = std::make_unique<SmallLearner>();  // other seed and config
  ASSERT_EQ(b->load(blob.data(), blob.size()), SmallLearner::LoadError::Ok);
  EXPECT_EQ(b->config().oracle, OracleUse::Both);
  for (int i = 0; i < 5; ++i) {
    const Sample s = make_sample(rng);
    a->update(s);
    b->update(s);
  }
  std::vector<std::uint8_t> sa(SmallLearner::kStateBytes), sb(SmallLearner::kStateBytes);
  a->save(sa.data(), sa.size());
  b->save(sb.data(), sb.size());
  EXPECT_EQ(sa, sb);
}

TEST(Learner, CorruptCheckpointIsRefusedAndNothingChanges) {
  auto a = std::make_unique<SmallLearner>(ccge_config());
  std::vector<std::uint8_t> blob(SmallLearner::kStateBytes);
  a->save(blob.data(), blob.size());
  auto b = std::make_unique<SmallLearner>();
  std::vector<std::uint8_t> before(SmallLearner::kStateBytes), after(SmallLearner::kStateBytes);
  b->save(before.data(), before.size());
  using E = SmallLearner::LoadError;
  // Every single-byte corruption (sampled) and every truncation length class is refused.
  for (std::size_t i = 0; i < blob.size(); i += 97) {
    auto bad = blob;
    bad[i] ^= 0x20;
    const E e = b->load(bad.data(), bad.size());
    EXPECT_NE(e, E::Ok) << "byte " << i;
  }
  EXPECT_EQ(b->load(blob.data(), blob.size() - 1), E::WrongLength);
  auto bad_magic = blob;
  bad_magic[0] = 'X';
  EXPECT_EQ(b->load(bad_magic.data(), bad_magic.size()), E::BadMagic);
  auto bad_shape = blob;
  bad_shape[8 + 4 + 4 * 3] ^= 1;  // the hidden width
  EXPECT_EQ(b->load(bad_shape.data(), bad_shape.size()), E::ShapeMismatch);
  b->save(after.data(), after.size());
  EXPECT_EQ(before, after);
  // Another shape is refused by its shape words (before its length is looked at).
  using Other = ccge::rl::Learner<double, kObs, kAct, kHid + 1, kBatch, 2>;
  auto o = std::make_unique<Other>();
  EXPECT_EQ(o->load(blob.data(), blob.size()), Other::LoadError::ShapeMismatch);
}

TEST(Learner, NonFiniteParameterInCheckpointIsRefused) {
  auto a = std::make_unique<SmallLearner>(ccge_config());
  a->actor_for_testing().data()[3] = kNaN;
  std::vector<std::uint8_t> blob(SmallLearner::kStateBytes);
  a->save(blob.data(), blob.size());  // a valid checksum over a NaN
  auto b = std::make_unique<SmallLearner>();
  EXPECT_EQ(b->load(blob.data(), blob.size()), SmallLearner::LoadError::NonFinite);
}

// The learner compiles and runs in float with the sizes of the QuadX task.
TEST(Learner, FloatQuadXSizesUpdate) {
  using L = ccge::rl::Learner<float, 26, 4, 32, 16, 2>;
  auto l = std::make_unique<L>();
  L::Sample s;
  ccge::Rng rng(31);
  for (int j = 0; j < 16; ++j) {
    for (int i = 0; i < 26; ++i) s.observation(i, j) = s.next_observation(i, j) = rng.normal();
    for (int i = 0; i < 4; ++i) s.action(i, j) = s.oracle_action(i, j) = rng.uniform(-1, 1);
    s.reward(0, j) = -0.1f;
    s.terminated(0, j) = s.truncated(0, j) = 0;
  }
  for (int i = 0; i < 20; ++i) l->update(s);
  EXPECT_EQ(l->stats().critic_steps, 20u);
  EXPECT_EQ(l->stats().actor_steps, 20u);
  EXPECT_TRUE(std::isfinite(l->stats().critic_loss));
  EXPECT_TRUE(std::isfinite(l->stats().actor_loss));
}

}  // namespace
