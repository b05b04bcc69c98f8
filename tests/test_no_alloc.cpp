// After construction, forward, backward, optimizer steps, clipping, Polyak averaging,
// serialisation and RNG draws perform no heap allocation. The binary links
// counting_allocator.cpp, which replaces the global allocator to count every allocation.
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>

#include "ccge/nn/mlp.hpp"
#include "ccge/nn/serialize.hpp"
#include "ccge/optim/adam.hpp"
#include "ccge/optim/vector_ops.hpp"
#include "ccge/rl/replay.hpp"
#include "ccge/rl/training.hpp"
#include "ccge_sim/pendulum.hpp"
#include "counting_allocator.hpp"

namespace {

using ccge::test::CountAllocations;

TEST(AllocationCounter, SeesAllocations) {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  CountAllocations counter;
  // Through volatile pointers: the compiler may elide a new/delete or malloc/free pair it can
  // see whole, and then the counter would have nothing to see.
  int* volatile p = new int(3);
  void* volatile q = std::malloc(16);
  delete p;
  std::free(q);
  EXPECT_EQ(counter.count(), 2);
#endif
}

template <typename Net, int Batch>
struct Learner {
  Net net, target;
  typename Net::Gradient grad;
  typename Net::template Workspace<Batch> train_ws;
  typename Net::template Workspace<1> act_ws;
  ccge::optim::AdamFor<Net, true> opt{ccge::optim::AdamConfig::adamw(1e-3f)};
  std::uint8_t blob[ccge::nn::serialized_size<Net>()];
  ccge::Rng rng{3};
};

template <typename Net, int Batch>
void run_training_steps(Learner<Net, Batch>& l, int steps) {
  for (int s = 0; s < steps; ++s) {
    for (int j = 0; j < Batch; ++j)
      for (int i = 0; i < Net::kInputs; ++i) l.train_ws.input()(i, j) = l.rng.normal();
    l.net.forward(l.train_ws);
    const typename Net::template OutputBatch<Batch> d = l.train_ws.output();
    l.net.backward(l.train_ws, d, &l.grad, {.input_gradient = true});
    l.opt.step(l.net.data(), l.grad.data());
    ccge::optim::polyak_update(l.target, l.net, 0.02f);
    l.act_ws.input() = l.train_ws.input().col(0);
    l.net.forward(l.act_ws);
  }
  ccge::nn::save(l.net, l.blob, sizeof l.blob);
  EXPECT_EQ(ccge::nn::load(l.target, l.blob, sizeof l.blob), ccge::nn::LoadError::Ok);
}

template <typename Net, int Batch>
void expect_no_allocation() {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  // Construction (the only place allocation is allowed) happens before counting starts.
  auto learner = std::make_unique<Learner<Net, Batch> >();
  learner->net.init(learner->rng);
  learner->target = learner->net;
  long allocations = 0;
  {
    CountAllocations counter;
    run_training_steps(*learner, 20);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
#endif
}

TEST(NoAllocation, Mlp20x64x64x8Batch64) {
  expect_no_allocation<ccge::nn::Mlp<float, 20, 64, 64, 8, ccge::nn::ReLU>, 64>();
}

TEST(NoAllocation, Mlp20x256x256x8Batch256) {
  expect_no_allocation<ccge::nn::Mlp<float, 20, 256, 256, 8, ccge::nn::ReLU>, 256>();
}

TEST(NoAllocation, TanhSoftplusDouble) {
  expect_no_allocation<ccge::nn::Mlp<double, 7, 33, 2, ccge::nn::Tanh, ccge::nn::Softplus>, 5>();
}

TEST(NoAllocation, ReplayInsertAndSample) {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  using Store = ccge::rl::ReplayBuffer<float, 26, 4, 1000>;
  auto store = std::make_unique<Store>();
  auto batch = std::make_unique<Store::Sample<64> >();
  ccge::Rng rng(2);
  long allocations = 0;
  {
    CountAllocations counter;
    Store::Observation o{};
    Store::Action a{};
    for (int n = 0; n < 2500; ++n) {  // wraps twice
      o[0] = static_cast<float>(n);
      store->insert(o, a, a, 1.0f, o, n % 7 == 0, n % 11 == 0);
      if (n % 10 == 0) store->sample(rng, *batch);
    }
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(store->size(), 1000);
#endif
}

// SAC's whole training step on Pendulum (random warm-up, rollout, replay, update) and
// evaluation acting, in Release too.
TEST(NoAllocation, SacTrainingStepOnPendulum) {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  using L = ccge::rl::Learner<float, 3, 1, 64, 64>;
  using Loop = ccge::rl::TrainingLoop<ccge::sim::Pendulum, ccge::rl::NoOracle<1>, L, 10000>;
  ccge::sim::Pendulum env;
  ccge::rl::NoOracle<1> oracle;
  ccge::rl::LearnerConfig lc;
  lc.oracle = ccge::rl::OracleUse::Off;
  auto learner = std::make_unique<L>(lc);
  ccge::rl::TrainingConfig tc;
  tc.learning_starts = 200;
  tc.random_steps = 300;
  auto loop = std::make_unique<Loop>(env, oracle, *learner, tc);
  for (int i = 0; i < 250; ++i) loop->step();
  long allocations = 0;
  float sink = 0.0f;
  {
    CountAllocations counter;
    for (int i = 0; i < 1000; ++i) loop->step();
    const float obs[3] = {1.0f, 0.0f, 0.0f};
    for (int i = 0; i < 100; ++i) sink += learner->act_deterministic(obs)[0];
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_GE(learner->stats().critic_steps, 1000u);
  EXPECT_TRUE(std::isfinite(sink));
#endif
}

}  // namespace
