// SAC-v2 with Critic Confidence Guided Exploration (docs/algorithm.md; the paper's section 4 and
// ../shared/reference/quadx-and-ccge.md section 5 for the reference code's exact formulas).
//
//   Learner<float, Obs, Act, Hidden, Batch, Critics>
//
// holds everything one learner needs, all sized at compile time: the tanh-Gaussian actor
// (Obs-Hidden-Hidden-2 Act, ReLU: mean and log-std), Critics critics and their Polyak targets
// (Obs+Act-Hidden-Hidden-2, ReLU: Q and the raw uncertainty head), AMSGrad-AdamW for the actor
// and each critic, Adam on log alpha, every workspace and gradient, the learner's random stream
// and its statistics. It is large (megabytes at Hidden 256, Batch 256): the caller owns it in
// static storage or an arena, never on the stack. Nothing allocates after construction.
//
// One update(sample) is, in order (the reference code's order):
//   critic step  y   = r + (1 - term) (gamma min_i Qbar_i(s',a') - alpha log pi(a'|s'))
//                L_Q = sum_i mean_b (Q_i - y)^2                                     (eq. 1)
//                explicit uncertainty (eqs. 15-17), U_i = softplus(raw_i + b_i):
//                y_U = sqrt((Q_i - y)^2 + (gamma (1 - term) min_j Ubar_j(s',a'))^2)   (stop-grad)
//                L_U = sum_i mean_b (U_i - y_U)^2;  one step on L_Q + L_U; Polyak targets.
//   actor step   a ~ pi(.|s) reparameterised; sup_b = CCGE decision on (a, a_o) (guidance.hpp)
//                L_pi = mean[(1 - sup) (-min_i Q_i(s,a))] + mean[sup |a - a_o|^2]
//                       + mean[alpha log pi(a|s)]                        (eqs. 2, 10, 13)
//                or, with actor_loss awac (AWAC, Nair et al. 2020), for the stored action a_b:
//                V(s) = min_i Q_i(s,a), A = min_i Q_i(s,a_b) - V(s),
//                w = B softmax_batch(A / awac_lambda) (held fixed),
//                L_pi = mean[-w log pi(a_b|s)] + mean[alpha log pi(a|s)]
//   alpha step   L_alpha = -log_alpha mean(log pi(a|s) + target_entropy)
// A step whose loss or gradient is non-finite is skipped (nothing written) and counted.
//
// The per-critic work of an update (targets, forwards, backwards, optimizer steps) can run on
// several threads through set_fork_join (ccge/runtime/fork_join.hpp): the results are the same
// bit for bit with or without it.
//
// act() is the rollout decision (eq. 12): the policy's sample, and at training the oracle's
// action instead when the decision says so; evaluation acts with tanh(mean) and never defers.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "ccge/bytes.hpp"
#include "ccge/crc32.hpp"
#include "ccge/eigen.hpp"
#include "ccge/fields.hpp"
#include "ccge/nn/mlp.hpp"
#include "ccge/optim/adam.hpp"
#include "ccge/optim/vector_ops.hpp"
#include "ccge/rl/guidance.hpp"
#include "ccge/rl/policy.hpp"
#include "ccge/rl/replay.hpp"
#include "ccge/rl/rollout_policy.hpp"
#include "ccge/rl/squashed_gaussian.hpp"
#include "ccge/rng.hpp"
#include "ccge/runtime/fork_join.hpp"

namespace ccge::rl {

// How the oracle takes part (the paper's section 5.1 ablations). Plain SAC is Off.
enum class OracleUse : std::uint8_t {
  Off,              // SAC-v2: no oracle
  Both,             // CCGE: rollout override (guidance) and supervised actor loss
  GuidanceOnly,     // override during rollout; the actor loss never supervises
  SupervisionOnly,  // supervised actor loss; the rollout never defers to the oracle
};

constexpr bool uses_guidance(OracleUse u) noexcept {
  return u == OracleUse::Both || u == OracleUse::GuidanceOnly;
}
constexpr bool uses_supervision(OracleUse u) noexcept {
  return u == OracleUse::Both || u == OracleUse::SupervisionOnly;
}

// The actor's loss. Sac: SAC's reparameterised loss, with CCGE's per-sample supervision where
// the oracle use has it (eqs. 2, 10, 13). Awac: AWAC's advantage-weighted log-likelihood of
// the stored actions (docs/algorithm.md, "AWAC"); the critic step is SAC's for both.
enum class ActorLoss : std::uint8_t { Sac, Awac };

// Run-time hyper-parameters (defaults: the reference code's QuadX values), listed once by
// for_each_field below. Checked by error() at start-up: a learner constructed with an invalid
// configuration refuses to update or act on anything but the oracle, and says which field.
struct LearnerConfig {
  float gamma = 0.99f;
  float tau = 0.02f;           // Polyak rate of the target critics, after every critic step
  float actor_lr = 4e-4f;      // AMSGrad-AdamW
  float critic_lr = 4e-4f;     // AMSGrad-AdamW
  float weight_decay = 0.01f;  // AdamW, actor and critics
  float max_grad_norm = 0.0f;  // 0: no clipping
  float alpha_lr = 0.01f;      // Adam on log alpha
  float initial_log_alpha = 0.0f;
  bool learn_alpha = true;                // automatic entropy tuning
  float target_entropy = 0.0f;            // used when target_entropy_is_default is false
  bool target_entropy_is_default = true;  // -dim(A), the paper's choice
  OracleUse oracle = OracleUse::Both;
  Uncertainty uncertainty = Uncertainty::Explicit;
  float lambda = 0.1f;                      // confidence scale (eq. 10)
  float q_epsilon = 1e-3f;                  // k = improvement / max(|Q|, q_epsilon)
  float uncertainty_offset_scale = 100.0f;  // b_i = scale * U(0, 1), fixed per critic
  std::uint64_t seed = 1;
  ActorLoss actor_loss = ActorLoss::Sac;
  float awac_lambda = 0.3f;  // AWAC's Lagrangian multiplier: the weights are softmax(A / lambda)

  // The name of the first field outside its range (for_each_field gives the ranges), or null.
  constexpr const char* error() const noexcept;
};

inline constexpr const char* kOracleUseNames[] = {"off", "both", "guidance", "supervision"};
inline constexpr const char* kUncertaintyNames[] = {"explicit", "implicit", "implicit-paper"};
inline constexpr const char* kActorLossNames[] = {"sac", "awac"};

// The fields of LearnerConfig in checkpoint order. Checkpoints store the values in this order,
// so a new field goes at the end, with a default that behaves as the learner did without it
// (a checkpoint written before it existed loads with that default).
template <typename C, typename F>
requires std::is_same_v<std::remove_const_t<C>, LearnerConfig>
constexpr void for_each_field(C& c, F&& f) {
  using Real = FieldRef<C, float>;
  f(Number<Real>{"gamma", "discount", c.gamma, 0.0f, 1.0f, false, true});
  f(Number<Real>{"tau", "Polyak rate of the target critics", c.tau, 0.0f, 1.0f, true, false});
  f(Number<Real>{"actor_lr", "actor AMSGrad-AdamW learning rate", c.actor_lr, 0.0f, 1.0f, true,
                 true});
  f(Number<Real>{"critic_lr", "critic AMSGrad-AdamW learning rate", c.critic_lr, 0.0f, 1.0f, true,
                 true});
  f(Number<Real>{"weight_decay", "AdamW decoupled weight decay", c.weight_decay, 0.0f, 1.0f, false,
                 true});
  f(Number<Real>{"max_grad_norm", "gradient-norm clip (0: none)", c.max_grad_norm, 0.0f, 1e30f,
                 false, true});
  f(Number<Real>{"alpha_lr", "Adam learning rate of log alpha", c.alpha_lr, 0.0f, 1.0f, true,
                 true});
  f(Number<Real>{"initial_log_alpha", "initial log alpha", c.initial_log_alpha, -20.0f, 10.0f});
  f(Number<Real>{"target_entropy", "entropy target of the alpha step (default -dim(A))",
                 c.target_entropy, -1e6f, 1e6f, true, true});
  f(Number<Real>{"lambda", "confidence scale: follow the oracle when k >= lambda", c.lambda, 0.0f,
                 1e6f, false, true});
  f(Number<Real>{"q_epsilon", "k = improvement / max(|Q|, q_epsilon)", c.q_epsilon, 0.0f, 1e6f,
                 true, true});
  f(Number<Real>{"uncertainty_offset_scale",
                 "explicit uncertainty: per-critic offset b ~ scale U(0, 1)",
                 c.uncertainty_offset_scale, 0.0f, 1e4f});
  f(Flag<FieldRef<C, bool>>{"learn_alpha", "automatic entropy tuning", c.learn_alpha});
  f(Flag<FieldRef<C, bool>>{"target_entropy_is_default", "the entropy target is -dim(A)",
                            c.target_entropy_is_default});
  f(Choice<FieldRef<C, OracleUse>>{"oracle_use", "how the oracle takes part", c.oracle,
                                   kOracleUseNames, 4});
  f(Choice<FieldRef<C, Uncertainty>>{
      "uncertainty",
      "the critic's uncertainty estimate: explicit (learned head), implicit (ensemble, max Q_o - "
      "min Q_pi) or implicit-paper (ensemble variance and min Q, the paper's section 4.3.1)",
      c.uncertainty, kUncertaintyNames, 3});
  f(Seed<FieldRef<C, std::uint64_t>>{"seed", "seed of the learner's networks and samples", c.seed});
  f(Choice<FieldRef<C, ActorLoss>>{"actor_loss",
                                   "the actor's loss: sac (with CCGE's supervision) or awac",
                                   c.actor_loss, kActorLossNames, 2});
  f(Number<Real>{"awac_lambda",
                 "AWAC: Lagrangian multiplier, the actor's weights are softmax(advantage / lambda)",
                 c.awac_lambda, 0.0f, 1e6f, true, true});
}

// Defined after the field list: clang instantiates the constexpr first_invalid_field at
// its first use, where the list must already be declared.
constexpr const char* LearnerConfig::error() const noexcept { return first_invalid_field(*this); }

// What the learner has seen and done. Counters only grow (they survive checkpoints); the
// loss fields describe the most recent applied update.
struct LearnerStats {
  std::uint64_t updates = 0;                // update() calls that ran (with a valid config)
  std::uint64_t critic_steps = 0;           // applied critic steps
  std::uint64_t actor_steps = 0;            // applied actor steps
  std::uint64_t rejected_critic_steps = 0;  // non-finite loss or gradient: skipped
  std::uint64_t rejected_actor_steps = 0;
  std::uint64_t rejected_alpha_steps = 0;
  std::uint64_t rejected_observations = 0;  // act() calls with a non-finite observation
  std::uint64_t decisions = 0;              // act() calls at training, and the loop's roll-in steps
  std::uint64_t oracle_decisions = 0;       // ... of which executed the oracle's action
  std::uint64_t supervised_samples = 0;     // actor-loss samples that used the supervised loss
  std::uint64_t actor_samples = 0;          // all actor-loss samples
  float critic_loss = 0.0f;                 // L_Q (summed over critics)
  float uncertainty_loss = 0.0f;            // L_U (summed over critics; 0 for implicit)
  float actor_loss = 0.0f;                  // L_pi
  float alpha_loss = 0.0f;
  float alpha = 1.0f;
  float entropy = 0.0f;           // -mean log pi(a|s) of the last actor batch
  float mean_q = 0.0f;            // mean over the batch of min_i Q_i(s, a_pi)
  float mean_uncertainty = 0.0f;  // explicit: mean U_i(s, a_pi); implicit: mean ensemble variance
  float supervised_fraction = 0.0f;  // of the last actor batch
};

template <typename T, int ObsSize, int ActSize, int Hidden, int Batch, int Critics = 2>
class Learner {
  static_assert(ObsSize >= 1 && ActSize >= 1 && Hidden >= 1, "sizes must be positive");
  static_assert(Batch >= 1, "batch must be positive");
  static_assert(Critics >= 1 && Critics <= 16, "between 1 and 16 critics");

 public:
  using Scalar = T;
  static constexpr int kObs = ObsSize;
  static constexpr int kAct = ActSize;
  static constexpr int kHidden = Hidden;
  static constexpr int kBatch = Batch;
  static constexpr int kCritics = Critics;

  using Actor = PolicyNet<T, ObsSize, ActSize, Hidden>;
  using Critic = CriticNet<T, ObsSize, ActSize, Hidden>;
  using ActorOptimizer = optim::Adam<T, Actor::kParams, true>;
  using CriticOptimizer = optim::Adam<T, Critic::kParams, true>;
  using AlphaOptimizer = optim::Adam<T, 1, false>;
  template <int Capacity>
  using Replay = ReplayBuffer<T, ObsSize, ActSize, Capacity>;
  using Sample = ReplaySample<T, ObsSize, ActSize, Batch>;
  using Observation = std::array<T, ObsSize>;
  using Action = std::array<T, ActSize>;

  using ObsBatch = Eigen::Matrix<T, ObsSize, Batch>;
  using ActBatch = Eigen::Matrix<T, ActSize, Batch>;
  using Row = Eigen::Matrix<T, 1, Batch>;
  using EnsembleRows = Eigen::Matrix<T, Critics, Batch>;

  explicit Learner(const LearnerConfig& config = {}) noexcept { reset(config); }

  // Fresh networks and optimizers from config.seed (PyTorch initialisation; targets = critics).
  void reset(const LearnerConfig& config) noexcept {
    config_ = config;
    config_error_ = config.error();
    rng_.seed(config.seed);
    actor_.init(rng_);
    for (int i = 0; i < Critics; ++i) {
      critics_[i].init(rng_);
      optim::copy(targets_[i], critics_[i]);
      offsets_[i] = static_cast<T>(config.uncertainty_offset_scale * rng_.uniform());
    }
    apply_optimizer_config();
    actor_opt_.reset();
    for (auto& o : critic_opt_) o.reset();
    alpha_opt_.reset();
    log_alpha_[0] = static_cast<T>(config.initial_log_alpha);
    stats_ = {};
    stats_.alpha = static_cast<float>(alpha());
  }

  const LearnerConfig& config() const noexcept { return config_; }
  const char* config_error() const noexcept { return config_error_; }
  bool ok() const noexcept { return config_error_ == nullptr; }
  const LearnerStats& stats() const noexcept { return stats_; }

  const Actor& actor() const noexcept { return actor_; }
  const Critic& critic(int i) const noexcept { return critics_[i]; }
  const Critic& target_critic(int i) const noexcept { return targets_[i]; }
  Actor& actor_for_testing() noexcept { return actor_; }
  Critic& critic_for_testing(int i) noexcept { return critics_[i]; }
  Critic& target_for_testing(int i) noexcept { return targets_[i]; }
  T uncertainty_offset(int i) const noexcept { return offsets_[i]; }
  T alpha() const noexcept { return std::exp(log_alpha_[0]); }
  T target_entropy() const noexcept {
    return config_.target_entropy_is_default ? -static_cast<T>(ActSize)
                                             : static_cast<T>(config_.target_entropy);
  }
  Rng& rng() noexcept { return rng_; }

  // ---------------------------------------------------------------------------------------
  // Rollout parameters: what a copy of the learner acting elsewhere (the control thread of the
  // two-core runtime, another core of a flight controller) needs from it to act: the actor,
  // the critics (the CCGE decision) and the uncertainty offsets, as one flat float array.
  // Optimizers, targets, alpha and statistics are not part of it. Make the acting copy by
  // copying the learner once (same configuration), then import() publications into it.

  static constexpr std::size_t kRolloutParams =
      static_cast<std::size_t>(Actor::kParams) +
      static_cast<std::size_t>(Critics) * static_cast<std::size_t>(Critic::kParams) +
      static_cast<std::size_t>(Critics);

  void export_rollout_parameters(T* out) const noexcept {
    for (int i = 0; i < Actor::kParams; ++i) *out++ = actor_.data()[i];
    for (int c = 0; c < Critics; ++c)
      for (int i = 0; i < Critic::kParams; ++i) *out++ = critics_[c].data()[i];
    for (int c = 0; c < Critics; ++c) *out++ = offsets_[c];
  }
  void import_rollout_parameters(const T* in) noexcept {
    for (int i = 0; i < Actor::kParams; ++i) actor_.data()[i] = *in++;
    for (int c = 0; c < Critics; ++c)
      for (int i = 0; i < Critic::kParams; ++i) critics_[c].data()[i] = *in++;
    for (int c = 0; c < Critics; ++c) offsets_[c] = *in++;
  }
  // Takes over the rollout counters (decisions, oracle decisions, rejected observations) of
  // the copy that acted, so that statistics and checkpoints of the learner count its rollouts.
  void set_rollout_counts(const LearnerStats& acting) noexcept {
    stats_.decisions = acting.decisions;
    stats_.oracle_decisions = acting.oracle_decisions;
    stats_.rejected_observations = acting.rejected_observations;
  }

  // ---------------------------------------------------------------------------------------
  // Rollout.

  // Training decision: samples a ~ pi(.|s) and, with guidance on, executes oracle_action
  // instead when the CCGE decision says so. oracle_action may be null when the oracle is off.
  // A non-finite observation is counted and answered with the oracle's action (or zeros).
  Decision<T, ActSize> act(const T* observation, const T* oracle_action) noexcept {
    Decision<T, ActSize> d;
    if (!optim::all_finite<ObsSize>(observation) || config_error_ != nullptr) {
      if (config_error_ == nullptr) ++stats_.rejected_observations;
      fallback(oracle_action, d);
      return d;
    }
    ++stats_.decisions;
    sample_action<ActSize>(actor_, act_ws_, act_head_, rng_, observation, d.policy_action.data());
    d.action = d.policy_action;

    if (uses_guidance(config_.oracle) && oracle_action != nullptr &&
        optim::all_finite<ActSize>(oracle_action)) {
      const GuidanceDecision<T> g = decide_one(observation, d.policy_action.data(), oracle_action);
      d.k = g.k;
      d.improvement = g.improvement;
      if (g.follow_oracle) {
        d.followed_oracle = true;
        ++stats_.oracle_decisions;
        for (int i = 0; i < ActSize; ++i) d.action[i] = oracle_action[i];
      }
    }
    return d;
  }

  // A training step in which the loop's roll-in executed the oracle's action without asking
  // the policy (JSRL's guide steps, AWAC's demonstrations: training.hpp): counted as a
  // decision that executed the oracle's, so the guidance ratio is the share of steps the
  // oracle flew. Draws nothing.
  void count_roll_in_step() noexcept {
    ++stats_.decisions;
    ++stats_.oracle_decisions;
  }

  // Evaluation: the deterministic policy tanh(mean), never the oracle.
  // (policy.hpp's deterministic_action: what an exported policy executes.)
  Action act_deterministic(const T* observation) noexcept {
    Action a;
    if (!deterministic_action<ActSize>(actor_, act_ws_, observation, a.data()))
      ++stats_.rejected_observations;
    return a;
  }

  // The CCGE decision for one state and a pair of actions (no statistics touched).
  GuidanceDecision<T> decide_one(const T* observation, const T* policy_action,
                                 const T* oracle_action) noexcept {
    return critic_decision<ObsSize, ActSize>(critics_, offsets_, decision_ws_, observation,
                                             policy_action, oracle_action, decision_settings());
  }
  DecisionSettings<T> decision_settings() const noexcept {
    return {config_.uncertainty, static_cast<T>(config_.lambda), static_cast<T>(config_.q_epsilon)};
  }

  // ---------------------------------------------------------------------------------------
  // Learning.

  // Where update() runs its per-critic work: null (the default) runs it in order on the
  // calling thread. The ForkJoin must outlive the updates that use it; a copy of the learner
  // shares it.
  void set_fork_join(runtime::ForkJoin* fj) noexcept { fork_join_ = fj; }

  // One critic step, one actor step and one alpha step on a sampled batch.
  void update(const Sample& batch) noexcept {
    if (config_error_ != nullptr) return;
    ++stats_.updates;
    update_critics(batch);
    update_actor_and_alpha(batch);
  }

  // Critic losses (L_Q, L_U) on a batch and their gradients into critic_gradient(i), without
  // touching any weight. Public for tests (finite differences, hand-worked targets).
  struct CriticLosses {
    T q = T(0);
    T u = T(0);
  };
  CriticLosses critic_gradients(const Sample& b) noexcept {
    // Next actions from the current policy.
    actor_ws_.input() = b.next_observation;
    actor_.forward(actor_ws_);
    draw_noise();
    head_.forward(actor_ws_.output().template topRows<ActSize>(),
                  actor_ws_.output().template bottomRows<ActSize>(), noise_);

    // Targets, each in its critic's workspace (the critic's own forward follows).
    auto target = [&](int c) noexcept {
      auto& ws = critic_ws_[c];
      ws.input().template topRows<ObsSize>() = b.next_observation;
      ws.input().template bottomRows<ActSize>() = head_.action;
      targets_[c].forward(ws);
      next_q_.row(c) = ws.output().row(0);
      next_u_.row(c) = softplus_row(ws.output().row(1), offsets_[c]);
    };
    runtime::fork_join(fork_join_, Critics, target);
    const T gamma = static_cast<T>(config_.gamma);
    const Row not_done = (Row::Ones() - b.terminated);
    const T a = alpha();
    target_q_ =
        b.reward + not_done.cwiseProduct(gamma * next_q_.colwise().minCoeff() - a * head_.log_prob);
    target_u_bootstrap_ = gamma * not_done.cwiseProduct(next_u_.colwise().minCoeff());
    const bool explicit_u = config_.uncertainty == Uncertainty::Explicit;

    const T inv_b = T(1) / static_cast<T>(Batch);
    T loss_q[Critics], loss_u[Critics];
    auto critic_pass = [&](int c) noexcept {
      auto& ws = critic_ws_[c];
      auto& d = d_critic_[c];
      ws.input().template topRows<ObsSize>() = b.observation;
      ws.input().template bottomRows<ActSize>() = b.action;
      critics_[c].forward(ws);
      const Row q = ws.output().row(0);
      const Row raw = ws.output().row(1);
      const Row err = q - target_q_;
      loss_q[c] = err.squaredNorm() * inv_b;
      loss_u[c] = T(0);
      d.row(0) = T(2) * inv_b * err;
      if (explicit_u) {
        const Row u = softplus_row(raw, offsets_[c]);
        // y_U holds the squared TD error fixed (stop-gradient), as the reference does.
        const Row target_u =
            (err.array().square() + target_u_bootstrap_.array().square()).sqrt().matrix();
        const Row err_u = u - target_u;
        loss_u[c] = err_u.squaredNorm() * inv_b;
        d.row(1) = (T(2) * inv_b * err_u.array() * sigmoid_row(raw, offsets_[c]).array()).matrix();
      } else {
        d.row(1).setZero();
      }
      critics_[c].backward(ws, d, &critic_grad_[c]);
    };
    runtime::fork_join(fork_join_, Critics, critic_pass);
    CriticLosses losses;
    for (int c = 0; c < Critics; ++c) {  // in critic order, whichever thread ran each
      losses.q += loss_q[c];
      losses.u += loss_u[c];
    }
    return losses;
  }

  // Critic step alone: gradients, the finiteness check, AdamW, Polyak. False when rejected.
  bool update_critics(const Sample& b) noexcept {
    const CriticLosses losses = critic_gradients(b);
    bool finite_step = std::isfinite(losses.q) && std::isfinite(losses.u);
    for (int c = 0; c < Critics && finite_step; ++c)
      finite_step = optim::all_finite<Critic::kParams>(critic_grad_[c].data());
    if (!finite_step) {
      ++stats_.rejected_critic_steps;
      return false;
    }
    auto critic_step = [&](int c) noexcept {
      critic_opt_[c].step(critics_[c].data(), critic_grad_[c].data());
      optim::polyak_update(targets_[c], critics_[c], static_cast<T>(config_.tau));
    };
    runtime::fork_join(fork_join_, Critics, critic_step);
    ++stats_.critic_steps;
    stats_.critic_loss = static_cast<float>(losses.q);
    stats_.uncertainty_loss = static_cast<float>(losses.u);
    return true;
  }

  // The actor loss on a batch and its gradient into actor_gradient(), without touching any
  // weight. Public for tests.
  T actor_gradients(const Sample& b) noexcept {
    const T a = alpha();
    const T inv_b = T(1) / static_cast<T>(Batch);
    const T loss = actor_loss_pieces(b, a);
    if (config_.actor_loss == ActorLoss::Awac) {
      awac_backward(a);
      return loss;
    }

    // Backward: critics (frozen, input gradient only), the squashed Gaussian, the actor.
    d_action_ = T(2) * inv_b * (head_.action - b.oracle_action) * sup_.asDiagonal();
    auto critic_input_gradient = [&](int c) noexcept {
      auto& d = d_critic_[c];
      d.setZero();
      for (int j = 0; j < Batch; ++j)
        if (argmin_[static_cast<std::size_t>(j)] == c) d(0, j) = -(T(1) - sup_(j)) * inv_b;
      critics_[c].template backward_input_tail<ActSize>(critic_ws_[c], d);
    };
    runtime::fork_join(fork_join_, Critics, critic_input_gradient);
    for (int c = 0; c < Critics; ++c)
      d_action_ += critic_ws_[c].template input_gradient_tail<ActSize>();
    const Row d_log_prob = Row::Constant(a * inv_b);
    head_.backward(d_action_, d_log_prob, d_mean_, d_log_std_);
    d_actor_.template topRows<ActSize>() = d_mean_;
    d_actor_.template bottomRows<ActSize>() = d_log_std_;
    actor_.backward(actor_ws_, d_actor_, &actor_grad_);
    return loss;
  }

  // Actor and alpha steps alone. False when the actor step was rejected as non-finite (the
  // alpha step is then skipped too).
  bool update_actor_and_alpha(const Sample& b) noexcept {
    const T loss = actor_gradients(b);
    if (!std::isfinite(loss) || !optim::all_finite<Actor::kParams>(actor_grad_.data())) {
      ++stats_.rejected_actor_steps;
      return false;
    }
    actor_opt_.step(actor_.data(), actor_grad_.data());
    ++stats_.actor_steps;
    stats_.actor_loss = static_cast<float>(loss);
    stats_.actor_samples += Batch;
    std::uint64_t supervised = 0;
    for (int j = 0; j < Batch; ++j) supervised += sup_(j) > T(0) ? 1u : 0u;
    stats_.supervised_samples += supervised;
    stats_.supervised_fraction = static_cast<float>(supervised) / static_cast<float>(Batch);

    // Entropy temperature.
    const T mean_log_prob = head_.log_prob.mean();
    stats_.entropy = static_cast<float>(-mean_log_prob);
    if (config_.learn_alpha) {
      const T excess = mean_log_prob + target_entropy();
      alpha_grad_[0] = -excess;
      stats_.alpha_loss = static_cast<float>(-log_alpha_[0] * excess);
      if (alpha_opt_.step(log_alpha_, alpha_grad_) != optim::StepStatus::Applied) {
        ++stats_.rejected_alpha_steps;
      } else {
        // Keep alpha in a range where exp() stays finite and positive.
        log_alpha_[0] =
            log_alpha_[0] < T(-20) ? T(-20) : (log_alpha_[0] > T(10) ? T(10) : log_alpha_[0]);
      }
    }
    stats_.alpha = static_cast<float>(alpha());
    return true;
  }

  // The actor loss of the last actor_loss_pieces() call (for tests).
  T last_actor_loss() const noexcept { return last_actor_loss_; }
  const Row& last_supervision() const noexcept { return sup_; }
  // AWAC's pieces of the last actor batch: A(s, a_b), the weights w, log pi(a_b|s).
  const Row& last_advantages() const noexcept { return advantage_; }
  const Row& last_awac_weights() const noexcept { return awac_weight_; }
  const Row& last_stored_log_prob() const noexcept { return stored_log_prob_; }
  // Stored actions are clamped to +-kAwacActionLimit before atanh (a tanh policy never
  // reaches +-1 exactly; a clipped oracle action may).
  static constexpr T kAwacActionLimit = T(1) - T(1e-6);

  // Forward half of the actor step: samples a, evaluates the critics at (s, a) and (s, a_o),
  // decides supervision per sample and returns the actor loss. Leaves every cache the backward
  // half needs. Public so that tests can take finite differences of the loss.
  T actor_loss_pieces(const Sample& b, T a) noexcept {
    const T inv_b = T(1) / static_cast<T>(Batch);
    actor_ws_.input() = b.observation;
    actor_.forward(actor_ws_);
    draw_noise();
    head_.forward(actor_ws_.output().template topRows<ActSize>(),
                  actor_ws_.output().template bottomRows<ActSize>(), noise_);
    if (config_.actor_loss == ActorLoss::Awac) return awac_loss_pieces(b, a);

    const bool supervise = uses_supervision(config_.oracle);
    const bool explicit_u = config_.uncertainty == Uncertainty::Explicit;
    auto critic_values = [&](int c) noexcept {
      auto& ws = critic_ws_[c];
      ws.input().template topRows<ObsSize>() = b.observation;
      if (supervise) {
        // Critics at the oracle's actions first; the workspace is then reused for (s, a).
        ws.input().template bottomRows<ActSize>() = b.oracle_action;
        critics_[c].forward(ws);
        oracle_q_.row(c) = ws.output().row(0);
        oracle_u_.row(c) = softplus_row(ws.output().row(1), offsets_[c]);
      }
      ws.input().template bottomRows<ActSize>() = head_.action;
      critics_[c].forward(ws);
      policy_q_.row(c) = ws.output().row(0);
      policy_u_.row(c) = softplus_row(ws.output().row(1), offsets_[c]);
    };
    runtime::fork_join(fork_join_, Critics, critic_values);

    T loss = T(0), q_sum = T(0), u_sum = T(0);
    for (int j = 0; j < Batch; ++j) {
      int arg = 0;
      for (int c = 1; c < Critics; ++c)
        if (policy_q_(c, j) < policy_q_(arg, j)) arg = c;
      argmin_[static_cast<std::size_t>(j)] = arg;
      const T min_q = policy_q_(arg, j);
      q_sum += min_q;
      if (explicit_u) {
        u_sum += policy_u_.col(j).mean();
      } else {
        const T m = policy_q_.col(j).mean();
        u_sum += (policy_q_.col(j).array() - m).square().mean();
      }
      bool sup = false;
      if (supervise) {
        const GuidanceDecision<T> g = guidance_decision<T>(
            config_.uncertainty, oracle_q_.col(j).data(), oracle_u_.col(j).data(),
            policy_q_.col(j).data(), policy_u_.col(j).data(), Critics,
            static_cast<T>(config_.lambda), static_cast<T>(config_.q_epsilon));
        sup = g.follow_oracle;
      }
      sup_(j) = sup ? T(1) : T(0);
      if (sup) {
        loss += (head_.action.col(j) - b.oracle_action.col(j)).squaredNorm() * inv_b;
      } else {
        loss -= min_q * inv_b;
      }
      loss += a * head_.log_prob(j) * inv_b;
    }
    stats_.mean_q = static_cast<float>(q_sum * inv_b);
    stats_.mean_uncertainty = static_cast<float>(u_sum * inv_b);
    last_actor_loss_ = loss;
    return loss;
  }

  // Noise of the next update can be fixed by tests: with this set, draw_noise() uses it.
  void set_fixed_noise_for_testing(const ActBatch* noise) noexcept { fixed_noise_ = noise; }
  const typename Actor::Gradient& actor_gradient() const noexcept { return actor_grad_; }
  const typename Critic::Gradient& critic_gradient(int i) const noexcept { return critic_grad_[i]; }
  const ActBatch& last_actions() const noexcept { return head_.action; }
  const Row& last_log_prob() const noexcept { return head_.log_prob; }
  const Row& last_target_q() const noexcept { return target_q_; }
  // gamma (1 - terminated) min_j Ubar_j(s', a') of the last critic batch.
  const Row& last_target_u_bootstrap() const noexcept { return target_u_bootstrap_; }
  void set_log_alpha(T v) noexcept { log_alpha_[0] = v; }

  // ---------------------------------------------------------------------------------------
  // Checkpoints: everything needed to continue exactly (networks, targets, offsets,
  // optimizers, log alpha, the random stream, statistics, the configuration). Layout:
  //   "CCGE-LRN" | version u32 | scalar bytes u32 | obs, act, hidden, batch, critics u32 |
  //   [version 2: configuration fields stored u32] | payload | CRC-32 of everything before it
  // with the configuration last in the payload: LearnerConfig's fields in for_each_field order
  // (ccge/fields.hpp). Version 1 stored the first 17 of them without a count; a state that
  // stores fewer fields than this learner knows loads with the defaults for the rest.
  static_assert(sizeof(LearnerStats) == 11 * 8 + 10 * 4, "LearnerStats must have no padding");
  static constexpr char kMagic[8] = {'C', 'C', 'G', 'E', '-', 'L', 'R', 'N'};
  static constexpr std::uint32_t kVersion = 2;
  static constexpr int kConfigFields = field_count<LearnerConfig>();
  static constexpr int kConfigFieldsV1 = 17;
  static constexpr std::size_t kConfigBytes = fields_bytes<LearnerConfig>();
  static constexpr std::size_t kHeaderBytes = 8 + 8 * sizeof(std::uint32_t);
  static constexpr std::size_t kHeaderBytesV1 = 8 + 7 * sizeof(std::uint32_t);
  static constexpr std::size_t kParameterBytes =
      sizeof(T) * (Actor::kParams + 2 * Critics * Critic::kParams + Critics + 1);
  static constexpr std::size_t kStateBodyBytes =
      kParameterBytes + ActorOptimizer::kStateBytes + Critics * CriticOptimizer::kStateBytes +
      AlphaOptimizer::kStateBytes + sizeof(Rng::State) + sizeof(LearnerStats);
  static constexpr std::size_t kPayloadBytes = kStateBodyBytes + kConfigBytes;
  static constexpr std::size_t kStateBytes = kHeaderBytes + kPayloadBytes + sizeof(std::uint32_t);
  static_assert(kConfigFields >= kConfigFieldsV1, "configuration fields are only appended");
  // The length of a state of `version` storing `fields` configuration fields.
  static constexpr std::size_t state_bytes(std::uint32_t version, int fields) noexcept {
    return (version == 1 ? kHeaderBytesV1 : kHeaderBytes) + kStateBodyBytes +
           fields_bytes<LearnerConfig>(fields) + sizeof(std::uint32_t);
  }

  enum class LoadError : std::uint8_t {
    Ok = 0,
    WrongLength,  // not the size this learner's state has (truncated or another shape)
    BadMagic,     // not a learner checkpoint
    UnsupportedVersion,
    ShapeMismatch,  // scalar, sizes or ensemble differ
    Corrupt,        // checksum mismatch, or a random stream no learner reaches
    NonFinite,      // a NaN or infinity among parameters, offsets or log alpha
    InvalidConfig,  // the stored configuration does not validate
  };
  static constexpr const char* describe(LoadError e) noexcept {
    switch (e) {
      case LoadError::Ok: return "ok";
      case LoadError::WrongLength: return "wrong length (truncated, or another learner shape)";
      case LoadError::BadMagic: return "not a ccge learner state (bad magic)";
      case LoadError::UnsupportedVersion: return "unsupported learner state version";
      case LoadError::ShapeMismatch: return "learner shape differs (scalar, sizes or critics)";
      case LoadError::Corrupt: return "corrupt (checksum mismatch, or an impossible random state)";
      case LoadError::NonFinite: return "non-finite value in parameters";
      case LoadError::InvalidConfig: return "stored configuration is invalid";
    }
    return "unknown error";
  }

  // Writes kStateBytes into out; returns the bytes written (0 when capacity is too small).
  std::size_t save(std::uint8_t* out, std::size_t capacity) const noexcept {
    if (capacity < kStateBytes) return 0;
    ByteWriter w(out, capacity);
    w.put_bytes(kMagic, 8);
    w.put(kVersion);
    for (std::uint32_t v : shape_words()) w.put(v);
    w.put(static_cast<std::uint32_t>(kConfigFields));
    w.put_bytes(actor_.data(), sizeof(T) * Actor::kParams);
    for (int c = 0; c < Critics; ++c) {
      w.put_bytes(critics_[c].data(), sizeof(T) * Critic::kParams);
      w.put_bytes(targets_[c].data(), sizeof(T) * Critic::kParams);
    }
    w.put_bytes(offsets_, sizeof(offsets_));
    w.put(log_alpha_[0]);
    actor_opt_.save(w);
    for (const auto& o : critic_opt_) o.save(w);
    alpha_opt_.save(w);
    w.put(rng_.state());
    w.put(stats_);
    put_fields(w, config_);
    const std::uint32_t crc = crc32(out, w.size());
    w.put(crc);
    return w.overflow() ? 0 : w.size();
  }

  // Validates everything before writing anything: on error the learner is unchanged.
  // Reads versions 1 and 2.
  LoadError load(const std::uint8_t* data, std::size_t size) noexcept {
    if (size < kHeaderBytes + sizeof(std::uint32_t)) return LoadError::WrongLength;
    for (int i = 0; i < 8; ++i)
      if (static_cast<char>(data[i]) != kMagic[i]) return LoadError::BadMagic;
    ByteReader r(data, size);
    char magic[8];
    std::uint32_t version = 0;
    r.get_bytes(magic, 8);
    r.get(version);
    if (version != 1 && version != kVersion) return LoadError::UnsupportedVersion;
    for (std::uint32_t expected : shape_words()) {
      std::uint32_t v = 0;
      r.get(v);
      if (v != expected) return LoadError::ShapeMismatch;
    }
    std::uint32_t fields = kConfigFieldsV1;
    if (version >= 2) {
      r.get(fields);
      if (fields < static_cast<std::uint32_t>(kConfigFieldsV1) ||
          fields > static_cast<std::uint32_t>(kConfigFields))
        return LoadError::ShapeMismatch;  // a newer learner's configuration
    }
    if (size != state_bytes(version, static_cast<int>(fields))) return LoadError::WrongLength;
    std::uint32_t stored_crc = 0;
    std::memcpy(&stored_crc, data + size - sizeof(stored_crc), sizeof(stored_crc));
    if (crc32(data, size - sizeof(stored_crc)) != stored_crc) return LoadError::Corrupt;
    // Parameters must be finite, and the configuration valid, before anything is copied.
    const std::size_t params_at = r.offset();
    for (std::size_t off = params_at; off < params_at + kParameterBytes; off += sizeof(T)) {
      T v;
      std::memcpy(&v, data + off, sizeof(T));
      if (!std::isfinite(v)) return LoadError::NonFinite;
    }
    // Every optimizer state must be one its load() takes (the same AMSGrad variant).
    const std::uint8_t* opt = data + params_at + kParameterBytes;
    bool optimizers_ok = ActorOptimizer::loadable(opt);
    opt += ActorOptimizer::kStateBytes;
    for (int c = 0; c < Critics; ++c, opt += CriticOptimizer::kStateBytes)
      optimizers_ok = optimizers_ok && CriticOptimizer::loadable(opt);
    if (!optimizers_ok || !AlphaOptimizer::loadable(opt)) return LoadError::ShapeMismatch;
    Rng::State stored_rng;
    std::memcpy(&stored_rng, opt + AlphaOptimizer::kStateBytes, sizeof stored_rng);
    if (!Rng::reachable(stored_rng)) return LoadError::Corrupt;
    LearnerConfig stored;
    const std::size_t config_bytes = fields_bytes<LearnerConfig>(static_cast<int>(fields));
    ByteReader config_reader(data + size - sizeof(std::uint32_t) - config_bytes, config_bytes);
    if (!get_fields(config_reader, stored, static_cast<int>(fields)) || stored.error() != nullptr)
      return LoadError::InvalidConfig;

    r.get_bytes(actor_.data(), sizeof(T) * Actor::kParams);
    for (int c = 0; c < Critics; ++c) {
      r.get_bytes(critics_[c].data(), sizeof(T) * Critic::kParams);
      r.get_bytes(targets_[c].data(), sizeof(T) * Critic::kParams);
    }
    r.get_bytes(offsets_, sizeof(offsets_));
    r.get(log_alpha_[0]);
    actor_opt_.load(r);
    for (auto& o : critic_opt_) o.load(r);
    alpha_opt_.load(r);
    Rng::State rs{};
    r.get(rs);
    rng_.set_state(rs);
    r.get(stats_);
    config_ = stored;
    config_error_ = nullptr;
    apply_optimizer_config();
    return LoadError::Ok;
  }

 private:
  // AWAC's actor loss, after the policy's sample a_pi ~ pi(.|s) (head_): the critics at the
  // stored actions and at a_pi, the advantages and their weights, log pi(a_b|s).
  T awac_loss_pieces(const Sample& b, T a) noexcept {
    const T inv_b = T(1) / static_cast<T>(Batch);
    const bool explicit_u = config_.uncertainty == Uncertainty::Explicit;
    for (int c = 0; c < Critics; ++c) {  // Q_i(s, a_b): the stored (executed) actions
      auto& ws = critic_ws_[c];
      ws.input().template topRows<ObsSize>() = b.observation;
      ws.input().template bottomRows<ActSize>() = b.action;
      critics_[c].forward(ws);
      oracle_q_.row(c) = ws.output().row(0);
    }
    for (int c = 0; c < Critics; ++c) {  // Q_i(s, a_pi): V(s) from the policy's sample
      auto& ws = critic_ws_[c];
      ws.input().template topRows<ObsSize>() = b.observation;
      ws.input().template bottomRows<ActSize>() = head_.action;
      critics_[c].forward(ws);
      policy_q_.row(c) = ws.output().row(0);
      policy_u_.row(c) = softplus_row(ws.output().row(1), offsets_[c]);
    }
    T q_sum = T(0), u_sum = T(0);
    for (int j = 0; j < Batch; ++j) {
      const T v = policy_q_.col(j).minCoeff();
      advantage_(j) = oracle_q_.col(j).minCoeff() - v;
      q_sum += v;
      if (explicit_u) {
        u_sum += policy_u_.col(j).mean();
      } else {
        const T m = policy_q_.col(j).mean();
        u_sum += (policy_q_.col(j).array() - m).square().mean();
      }
    }
    // w = B softmax(A / lambda) over the batch, shifted by the largest exponent (finite for
    // any finite A; a non-finite A makes the loss non-finite and the step is rejected).
    const T inv_lambda = T(1) / static_cast<T>(config_.awac_lambda);
    const T top = advantage_.maxCoeff() * inv_lambda;
    awac_weight_ = (advantage_.array() * inv_lambda - top).exp().matrix();
    awac_weight_ *= static_cast<T>(Batch) / awac_weight_.sum();

    // log pi(a_b|s) = sum_i [-eps_i^2/2 - log sigma_i - log(2 pi)/2 - log(1 - a_i^2)],
    // eps = (atanh(a_b) - mean) / sigma.
    constexpr T kHalfLog2Pi = T(0.91893853320467274178);
    const auto mean = actor_ws_.output().template topRows<ActSize>();
    const ActBatch log_sigma = actor_ws_.output()
                                   .template bottomRows<ActSize>()
                                   .cwiseMax(SquashedGaussian<T, ActSize, Batch>::kLogStdMin)
                                   .cwiseMin(SquashedGaussian<T, ActSize, Batch>::kLogStdMax);
    const ActBatch stored = b.action.cwiseMax(-kAwacActionLimit).cwiseMin(kAwacActionLimit);
    stored_eps_ = ((stored.array().atanh() - mean.array()) / head_.sigma.array()).matrix();
    stored_log_prob_ = (T(-0.5) * stored_eps_.array().square() - log_sigma.array() - kHalfLog2Pi -
                        (T(1) - stored.array().square()).log())
                           .matrix()
                           .colwise()
                           .sum();
    T loss = T(0);
    for (int j = 0; j < Batch; ++j)
      loss += (-awac_weight_(j) * stored_log_prob_(j) + a * head_.log_prob(j)) * inv_b;
    sup_.setZero();
    stats_.mean_q = static_cast<float>(q_sum * inv_b);
    stats_.mean_uncertainty = static_cast<float>(u_sum * inv_b);
    last_actor_loss_ = loss;
    return loss;
  }

  // The gradient of AWAC's loss (weights held fixed): the entropy term through the squashed
  // Gaussian (reparameterised), and the weighted log-likelihood directly:
  //   d log pi(a_b|s)/d mean = eps / sigma,  d log pi(a_b|s)/d log sigma = eps^2 - 1
  // (none where the log-std clamp is active).
  void awac_backward(T a) noexcept {
    const T inv_b = T(1) / static_cast<T>(Batch);
    head_.backward(ActBatch::Zero(), Row::Constant(a * inv_b), d_mean_, d_log_std_);
    for (int j = 0; j < Batch; ++j) {
      const T scale = -awac_weight_(j) * inv_b;
      for (int i = 0; i < ActSize; ++i) {
        const T eps = stored_eps_(i, j);
        d_mean_(i, j) += scale * eps / head_.sigma(i, j);
        if (!head_.clamped(i, j)) d_log_std_(i, j) += scale * (eps * eps - T(1));
      }
    }
    d_actor_.template topRows<ActSize>() = d_mean_;
    d_actor_.template bottomRows<ActSize>() = d_log_std_;
    actor_.backward(actor_ws_, d_actor_, &actor_grad_);
  }

  static constexpr std::array<std::uint32_t, 6> shape_words() noexcept {
    return {static_cast<std::uint32_t>(sizeof(T)), ObsSize, ActSize, Hidden, Batch, Critics};
  }

  void apply_optimizer_config() noexcept {
    optim::AdamConfig ac = optim::AdamConfig::adamw(config_.actor_lr, config_.weight_decay);
    ac.max_grad_norm = config_.max_grad_norm;
    actor_opt_.set_config(ac);
    optim::AdamConfig cc = optim::AdamConfig::adamw(config_.critic_lr, config_.weight_decay);
    cc.max_grad_norm = config_.max_grad_norm;
    for (auto& o : critic_opt_) o.set_config(cc);
    alpha_opt_.set_config(optim::AdamConfig::adam(config_.alpha_lr));
  }

  void draw_noise() noexcept {
    if (fixed_noise_ != nullptr) {
      noise_ = *fixed_noise_;
      return;
    }
    if constexpr (std::is_same_v<T, float>) {
      rng_.fill_normal(noise_.data(), ActSize * Batch);  // the same draws, column by column
    } else {
      for (int j = 0; j < Batch; ++j)
        for (int i = 0; i < ActSize; ++i) noise_(i, j) = static_cast<T>(rng_.normal());
    }
  }

  void fallback(const T* oracle_action, Decision<T, ActSize>& d) const noexcept {
    const bool usable = oracle_action != nullptr && optim::all_finite<ActSize>(oracle_action);
    for (int i = 0; i < ActSize; ++i) d.action[i] = usable ? oracle_action[i] : T(0);
    d.followed_oracle = usable;
  }

  template <typename R>
  static Row softplus_row(const R& raw, T offset) noexcept {
    const auto z = (raw.array() + offset).eval();
    return (z.max(T(0)) + (-z.abs()).exp().log1p()).matrix();
  }
  template <typename R>
  static Row sigmoid_row(const R& raw, T offset) noexcept {
    return (T(1) / (T(1) + (-(raw.array() + offset)).exp())).matrix();
  }

  LearnerConfig config_{};
  const char* config_error_ = nullptr;
  Rng rng_;
  LearnerStats stats_{};

  Actor actor_;
  Critic critics_[Critics];
  Critic targets_[Critics];
  T offsets_[Critics] = {};
  alignas(64) T log_alpha_[1] = {};
  alignas(64) T alpha_grad_[1] = {};
  ActorOptimizer actor_opt_;
  CriticOptimizer critic_opt_[Critics];
  AlphaOptimizer alpha_opt_;

  // Workspaces and gradients.
  typename Actor::template Workspace<Batch> actor_ws_;
  typename Critic::template Workspace<Batch> critic_ws_[Critics];
  typename Actor::template Workspace<1> act_ws_;
  typename Critic::template Workspace<2> decision_ws_;
  typename Actor::Gradient actor_grad_;
  typename Critic::Gradient critic_grad_[Critics];
  SquashedGaussian<T, ActSize, Batch> head_;
  SquashedGaussian<T, ActSize, 1> act_head_;

  ActBatch noise_ = ActBatch::Zero();
  const ActBatch* fixed_noise_ = nullptr;
  EnsembleRows next_q_, next_u_, policy_q_, policy_u_, oracle_q_, oracle_u_;
  Row target_q_ = Row::Zero();
  Row target_u_bootstrap_ = Row::Zero();
  Row sup_ = Row::Zero();
  Row advantage_ = Row::Zero(), awac_weight_ = Row::Zero(), stored_log_prob_ = Row::Zero();
  ActBatch stored_eps_ = ActBatch::Zero();
  std::array<int, Batch> argmin_{};
  Eigen::Matrix<T, 2, Batch> d_critic_[Critics];
  ActBatch d_action_, d_mean_, d_log_std_;
  Eigen::Matrix<T, 2 * ActSize, Batch> d_actor_;
  T last_actor_loss_ = T(0);
  runtime::ForkJoin* fork_join_ = nullptr;
};

}  // namespace ccge::rl
