// After construction, forward, backward, optimizer steps, clipping, Polyak averaging,
// serialisation and RNG draws perform no heap allocation. This binary replaces the global
// operator new/delete and malloc family to count every allocation made while counting is on.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "ccge/nn/mlp.hpp"
#include "ccge/nn/serialize.hpp"
#include "ccge/optim/adam.hpp"
#include "ccge/optim/vector_ops.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define CCGE_COUNTING_ALLOCATOR 0  // ASan owns malloc; the Release and Debug builds count
#else
#define CCGE_COUNTING_ALLOCATOR 1
#endif

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
inline void note_allocation() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
}
}  // namespace

#if CCGE_COUNTING_ALLOCATOR
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) {
  note_allocation();
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t s) {
  note_allocation();
  return __libc_calloc(n, s);
}
void* realloc(void* p, std::size_t n) {
  note_allocation();
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t a, std::size_t n) {
  note_allocation();
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, std::size_t a, std::size_t n) {
  note_allocation();
  *out = __libc_memalign(a, n);
  return *out ? 0 : 12;
}
void free(void* p) { __libc_free(p); }
}

void* operator new(std::size_t n) {
  note_allocation();
  if (void* p = __libc_malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  note_allocation();
  if (void* p = __libc_memalign(static_cast<std::size_t>(a), n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
#endif

namespace {

class CountAllocations {
 public:
  CountAllocations() {
    g_allocations = 0;
    g_counting = true;
  }
  ~CountAllocations() { g_counting = false; }
  long count() const { return g_allocations.load(); }
};

TEST(AllocationCounter, SeesAllocations) {
#if !CCGE_COUNTING_ALLOCATOR
  GTEST_SKIP() << "allocation counting is off under AddressSanitizer";
#else
  CountAllocations counter;
  auto* p = new int(3);
  void* q = std::malloc(16);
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

}  // namespace
