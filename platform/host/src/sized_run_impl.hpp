// The one implementation of SizedRun and SizedPolicy (sized_run.hpp) for a task and its
// compile-time sizes. Included only by the generated translation units that instantiate it
// (one per (task, hidden, batch) this ccge is built with: platform/host/CMakeLists.txt).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ccge/nn/serialize.hpp"
#include "ccge/rl/bootstrapped_oracle.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge/rl/policy.hpp"
#include "ccge/rl/training.hpp"
#include "ccge_host/fork_join_thread.hpp"
#include "ccge_host/guard_export.hpp"
#include "ccge_host/policy_export.hpp"
#include "ccge_host/two_core_training.hpp"
#include "evaluation.hpp"
#include "sized_guard.hpp"
#include "sized_run.hpp"
#include "sizes.hpp"
#include "tasks.hpp"

namespace ccge::host::train {

template <typename Task, int Hidden, int Batch>
class SizedRunImpl final : public SizedRun {
 public:
  using Env = typename Task::Env;
  using Oracle = typename Task::Oracle;
  using LearnerT = rl::Learner<float, Env::kObservationSize, Env::kActionSize, Hidden, Batch>;
  using Actor = typename LearnerT::Actor;
  // The loop's oracle: the task's, until --bootstrap-oracle adopts a frozen policy.
  using FrozenPolicy =
      rl::DeterministicPolicy<float, Env::kObservationSize, Env::kActionSize, Hidden>;
  using LoopOracle = rl::BootstrappedOracle<Oracle, FrozenPolicy>;
  using Loop = rl::TrainingLoop<Env, LoopOracle, LearnerT, kReplayCapacity>;
  using TwoCore = TwoCoreTraining<Loop>;
  using GuardOf =
      rl::Guard<float, Env::kObservationSize, Env::kActionSize, Hidden, LearnerT::kCritics, Oracle>;

  // Everything large is allocated here, once.
  explicit SizedRunImpl(const SizedRunSpec& spec)
      : env_(make_training_env(spec)),
        eval_env_(Task::make_env()),
        oracle_(Task::make_oracle(spec.oracle && Task::kHasOracle)),
        frozen_oracle_(std::make_unique<FrozenPolicy>()),
        loop_oracle_(std::make_unique<LoopOracle>(*oracle_, *frozen_oracle_)),
        learner_(std::make_unique<LearnerT>(spec.learner)),
        loop_(std::make_unique<Loop>(*env_, *loop_oracle_, *learner_, spec.training,
                                     spec.schedule)) {}

  int observation_size() const override { return Env::kObservationSize; }
  int action_size() const override { return Env::kActionSize; }
  int critics() const override { return LearnerT::kCritics; }
  int max_episode_steps() const override { return Task::max_episode_steps(*env_); }
  bool observes_targets() const override { return Task::kId == TaskId::Waypoints; }
  int observed_targets() const override {
    if constexpr (requires { Env::kObservedTargets; })
      return Env::kObservedTargets;
    else
      return 0;
  }
  const char* config_error() const override { return loop_->config_error(); }

  std::string start_runtime(const RuntimeSettings& rt, std::uint64_t acting_seed) override {
    if (rt.update_threads == 2) {
      fork_join_ = std::make_unique<ForkJoinThread>();
      learner_->set_fork_join(fork_join_.get());
      update_threads_ = 2;
    }
    if (rt.runtime != RuntimeMode::TwoCore) return {};
    TwoCoreOptions o;
    o.work = rt.free_learner ? LearnerWork::Free : LearnerWork::Locked;
    o.max_lead = rt.max_lead;
    o.publish_every = rt.publish_every;
    o.learner_core = rt.learner_core;
    o.acting_seed = acting_seed;
    if (const char* e = TwoCore::error(o)) return e;
    policy_ = std::make_unique<LearnerT>(*learner_);  // the acting copy (same configuration)
    policy_->set_fork_join(nullptr);                  // it acts; only the learner updates
    two_core_ = std::make_unique<TwoCore>(*loop_, *learner_, *policy_, o);
    two_core_->start();
    return {};
  }
  bool step() override { return two_core_ != nullptr ? two_core_->step() : loop_->step(); }
  void pause() override {
    if (two_core_ != nullptr) two_core_->pause();
  }
  void resume() override {
    if (two_core_ != nullptr) two_core_->resume();
  }
  void stop_runtime() override {
    if (two_core_ != nullptr) two_core_->stop();
    learner_->set_fork_join(nullptr);
    fork_join_.reset();
  }
  RuntimeCounters runtime_counters() const override {
    RuntimeCounters c;
    c.update_threads = update_threads_;
    if (two_core_ != nullptr) {
      c.two_core = true;
      c.options = two_core_->options();
      c.stats = two_core_->stats();
    }
    return c;
  }

  std::uint64_t env_steps() const override { return loop_->env_steps(); }
  std::uint64_t episodes() const override { return loop_->episodes(); }
  bool in_episode() const override { return loop_->in_episode(); }
  const rl::EpisodeSummary& last_episode() const override { return loop_->last_episode(); }
  const rl::LearnerStats& learner_stats() const override { return learner_->stats(); }
  const rl::LearnerConfig& learner_config() const override { return learner_->config(); }
  float target_entropy() const override { return learner_->target_entropy(); }
  std::uint64_t rejected_transitions() const override { return loop_->replay().rejected(); }
  std::uint32_t replay_capacity() const override { return kReplayCapacity; }

  EvalResult evaluate(int first, int count) override {
    double ret_sum = 0.0, targets_sum = 0.0, length_sum = 0.0;
    int crashes = 0;
    for (int i = first; i < first + count; ++i) {
      const EpisodeOutcome e = run_eval_episode(
          *eval_env_, i, [&](const float* obs) { return learner_->act_deterministic(obs); });
      targets_sum += e.targets_reached;
      crashes += e.terminated ? 1 : 0;
      length_sum += e.length;
      ret_sum += e.episode_return;
    }
    EvalResult r;
    r.mean_return = ret_sum / count;
    r.mean_targets = targets_sum / count;
    r.crash_rate = static_cast<double>(crashes) / count;
    r.mean_length = length_sum / count;
    return r;
  }

  std::size_t learner_state_bytes() const override { return LearnerT::kStateBytes; }
  std::size_t loop_state_bytes(bool with_replay) const override {
    return Loop::state_bytes(with_replay);
  }
  bool save_learner(std::uint8_t* out) const override {
    return learner_->save(out, LearnerT::kStateBytes) == LearnerT::kStateBytes;
  }
  bool save_loop(std::uint8_t* out, bool with_replay) const override {
    const std::size_t n = Loop::state_bytes(with_replay);
    return loop_->save(out, n, with_replay) == n;
  }
  std::string restore_learner(const std::uint8_t* data, std::size_t size) override {
    if (const auto e = learner_->load(data, size); e != LearnerT::LoadError::Ok)
      return std::string("learner state: ") + LearnerT::describe(e);
    return {};
  }
  std::string restore_loop(const std::uint8_t* data, std::size_t size) override {
    if (!loop_->load(data, size)) return "training-loop state is malformed";
    return {};
  }

  std::string adopt_oracle_policy(const std::vector<std::uint8_t>& blob) override {
    if (const nn::LoadError e = nn::load(frozen_oracle_->net(), blob.data(), blob.size());
        e != nn::LoadError::Ok)
      return std::string("the oracle's policy: ") + nn::describe(e);
    loop_oracle_->adopt();
    return {};
  }

  std::vector<std::uint8_t> policy_blob() const override {
    std::vector<std::uint8_t> blob(nn::serialized_size<Actor>());
    if (nn::save(learner_->actor(), blob.data(), blob.size()) != blob.size()) blob.clear();
    return blob;
  }
  std::string policy_header(const std::vector<std::uint8_t>& blob,
                            const PolicyHeaderOptions& options) const override {
    auto actor = std::make_unique<Actor>();
    if (nn::load(*actor, blob.data(), blob.size()) != nn::LoadError::Ok) return {};
    return host::policy_header(*actor, options);
  }

  std::vector<std::uint8_t> guard_blob() const override {
    if constexpr (!Task::kHasOracle) {
      return {};
    } else {
      using GuardPolicy = typename GuardOf::Policy;
      auto policy = std::make_unique<GuardPolicy>();
      std::vector<float> flat(LearnerT::kRolloutParams);
      learner_->export_rollout_parameters(flat.data());
      policy->import_parameters(flat.data());
      const rl::LearnerConfig& c = learner_->config();
      const rl::GuardFileInfo info{guard_task_tag(Task::kId), c.uncertainty, c.lambda, c.q_epsilon};
      std::vector<std::uint8_t> blob(rl::guard_file_size<GuardPolicy>());
      if (rl::save_guard_file(*policy, info, blob.data(), blob.size()) != blob.size()) blob.clear();
      return blob;
    }
  }
  std::string guard_header(const std::vector<std::uint8_t>& blob,
                           const std::string& source) const override {
    if constexpr (!Task::kHasOracle) {
      return {};
    } else {
      constexpr int kProbes = 32;
      auto guard = std::make_unique<GuardOf>(*Task::make_oracle(true));
      rl::GuardFileInfo info;
      if (rl::load_guard_file(guard->policy(), blob.data(), blob.size(), &info,
                              guard_task_tag(Task::kId)) != rl::GuardFileError::Ok)
        return {};
      const rl::GuardSettings deploy = rl::guard_settings(info);
      guard->configure(deploy);
      guard->reset();
      // The probes: evaluation episode 0 as the guard flies it.
      auto env = Task::make_env();
      std::vector<float> probes;
      auto obs = env->reset(rl::episode_seed(kEvalSeedBase, 0));
      for (int p = 0; p < kProbes; ++p) {
        probes.insert(probes.end(), obs.begin(), obs.end());
        const auto s = guard->step(obs.data());
        const auto r = env->step(s.action);
        if (r.terminated || r.truncated) break;
        obs = r.observation;
      }
      GuardHeaderOptions options;
      options.source = source;
      options.oracle = "of the task (platform/host/src/tasks.hpp)";
      return host::guard_header(guard->policy(), *Task::make_oracle(true), info, deploy,
                                probes.data(),
                                static_cast<int>(probes.size() / Env::kObservationSize), options);
    }
  }

 private:
  // Training episodes (dense Waypoints reward on request); evaluations keep the task's own.
  static std::unique_ptr<Env> make_training_env(const SizedRunSpec& spec) {
    if constexpr (requires { Task::make_env(true); })
      return Task::make_env(spec.dense_reward);
    else
      return Task::make_env();
  }

  std::unique_ptr<Env> env_, eval_env_;
  std::unique_ptr<Oracle> oracle_;
  std::unique_ptr<FrozenPolicy> frozen_oracle_;
  std::unique_ptr<LoopOracle> loop_oracle_;
  std::unique_ptr<LearnerT> learner_;
  std::unique_ptr<Loop> loop_;
  std::unique_ptr<LearnerT> policy_;  // two-core: the acting copy
  std::unique_ptr<TwoCore> two_core_;
  std::unique_ptr<ForkJoinThread> fork_join_;  // update_threads 2: the update's second thread
  int update_threads_ = 1;
};

template <typename Task, int Hidden>
class SizedPolicyImpl final : public SizedPolicy {
 public:
  using Env = typename Task::Env;
  using Policy = rl::DeterministicPolicy<float, Env::kObservationSize, Env::kActionSize, Hidden>;

  // nn::LoadError::Ok, or why the blob is not this policy.
  nn::LoadError load(const std::vector<std::uint8_t>& blob) {
    return nn::load(policy_->net(), blob.data(), blob.size());
  }
  int hidden() const override { return Hidden; }
  void reset() override {}
  void act(const float* observation, float* action) override {
    const auto a = policy_->act(observation);
    for (int i = 0; i < Env::kActionSize; ++i) action[i] = a[static_cast<std::size_t>(i)];
  }
  std::uint64_t rejected_observations() const override { return policy_->rejected_observations(); }

 private:
  std::unique_ptr<Policy> policy_ = std::make_unique<Policy>();
};

template <typename Task, int Hidden, int Batch>
std::unique_ptr<SizedRun> make_sized_run_for(const SizedRunSpec& spec) {
  return std::make_unique<SizedRunImpl<Task, Hidden, Batch>>(spec);
}

// The policy at this width, or null with the load error (ShapeMismatch: another width).
template <typename Task, int Hidden>
std::unique_ptr<SizedPolicy> make_sized_policy_for(const std::vector<std::uint8_t>& blob,
                                                   nn::LoadError& error) {
  auto p = std::make_unique<SizedPolicyImpl<Task, Hidden>>();
  error = p->load(blob);
  if (error != nn::LoadError::Ok) return nullptr;
  return p;
}

}  // namespace ccge::host::train
