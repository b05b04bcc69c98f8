// A bounded single-producer single-consumer queue for the two-core runtime: the
// control side pushes transitions, the learner side pops them into its replay store.
//
//   SpscQueue<T, Capacity>   T trivially copyable, Capacity a power of two (2 .. 2^31)
//
// Producer (one thread):  try_push(item)  -> false when full; the item is dropped and counted
// Consumer (one thread):  try_pop(out)    -> false when empty
//                         consume(f, max) -> up to max items handed to f(const T&), one release
// Anyone:                 size_approx(), empty_approx(), drops(), capacity()
//
// Both sides are wait-free: every call is a bounded number of instructions, never spins, never
// blocks, never allocates (the ring is a member array; put a large queue in static storage).
//
// How it works. head_ (next slot to read, written only by the consumer) and tail_ (next slot to
// write, written only by the producer) are free-running 32-bit counters; the slot is the index
// masked by Capacity - 1, the fill level is tail - head modulo 2^32 (correct across wrap-around
// because Capacity divides 2^32). Memory orders:
//   producer: write slot (plain) -> tail_.store(release)   pairs with   consumer
//   tail_.load(acquire)
//             so the consumer sees the whole item once it sees the new tail;
//   consumer: read slot (plain)  -> head_.store(release)   pairs with   producer
//   head_.load(acquire)
//             so the producer never overwrites a slot before the consumer's read of it is done.
// Each side also keeps a private copy of the other side's index and reloads it (acquire) only
// when its copy says full (producer) or empty (consumer): in the steady state a push or pop
// touches one shared cache line. head_ and tail_ live on separate cache lines (false sharing
// would make every push and pop bounce one line between the cores).
//
// Cortex-M: only 32-bit atomic loads and stores are used (no read-modify-write; the drop count
// is written by the producer alone), so it also builds for cores without LDREX/STREX. On a
// single core with the control step in an interrupt, the same protocol holds between the ISR
// (producer) and the main loop (consumer).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace ccge::runtime {

// Destructive-interference distance assumed for the layout: 64 bytes on x86-64 and most
// application cores (Cortex-M7's D-cache lines are 32 bytes, so 64 is safe there as well).
inline constexpr std::size_t kCacheLine = 64;

template <typename T, std::size_t Capacity>
class SpscQueue {
  static_assert(std::is_trivially_copyable_v<T>, "items are copied as plain bytes");
  static_assert(Capacity >= 2 && Capacity <= (std::size_t{1} << 31),
                "capacity in [2, 2^31] (32-bit indices)");
  static_assert((Capacity & (Capacity - 1)) == 0, "capacity must be a power of two");
  static_assert(std::atomic<std::uint32_t>::is_always_lock_free, "needs lock-free 32-bit atomics");

 public:
  using Item = T;
  using Index = std::uint32_t;
  static constexpr std::size_t kCapacity = Capacity;

  SpscQueue() noexcept = default;
  // For tests: start the free-running indices at `start` (e.g. just below 2^32, to exercise
  // the wrap-around). Only before the queue is shared.
  explicit SpscQueue(Index start) noexcept
      : head_(start), consumer_tail_(start), tail_(start), producer_head_(start), start_(start) {}
  SpscQueue(const SpscQueue&) = delete;
  SpscQueue& operator=(const SpscQueue&) = delete;

  static constexpr std::size_t capacity() noexcept { return Capacity; }

  // --- producer ---------------------------------------------------------------------------

  // Appends item, or drops it (counted) when the queue is full. Never waits.
  bool try_push(const T& item) noexcept {
    const Index tail = tail_.load(std::memory_order_relaxed);  // our own index
    if (tail - producer_head_ >= kCap) {
      producer_head_ = head_.load(std::memory_order_acquire);
      if (tail - producer_head_ >= kCap) {
        // Producer-only counter: load + store, no read-modify-write needed.
        drops_.store(drops_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        return false;
      }
    }
    slots_[tail & kMask] = item;
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  // Items dropped by try_push because the queue was full (modulo 2^32). Any thread may read
  // it; it is exact once the producer has stopped (or from the producer itself).
  std::uint32_t drops() const noexcept { return drops_.load(std::memory_order_relaxed); }

  // --- consumer ---------------------------------------------------------------------------

  // Takes the oldest item into out. Never waits.
  bool try_pop(T& out) noexcept {
    const Index head = head_.load(std::memory_order_relaxed);  // our own index
    if (head == consumer_tail_) {
      consumer_tail_ = tail_.load(std::memory_order_acquire);
      if (head == consumer_tail_) return false;
    }
    out = slots_[head & kMask];
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Hands up to max_items of the oldest items to f(const T&) in order, in place (no copy out),
  // and releases their slots together afterwards. Returns how many. f must not touch the queue.
  template <typename F>
  std::size_t consume(F&& f, std::size_t max_items = Capacity) noexcept {
    const Index head = head_.load(std::memory_order_relaxed);
    consumer_tail_ = tail_.load(std::memory_order_acquire);
    const Index available = consumer_tail_ - head;
    const Index n = available < max_items ? available : static_cast<Index>(max_items);
    for (Index i = 0; i < n; ++i) f(static_cast<const T&>(slots_[(head + i) & kMask]));
    if (n != 0) head_.store(head + n, std::memory_order_release);
    return n;
  }

  // --- either side (approximate while the other side runs) -------------------------------

  // Items held: exact from either side when the other is idle; otherwise a value the queue
  // held at some moment during the call (clamped to [0, Capacity]).
  std::size_t size_approx() const noexcept {
    // Head first: head <= tail at every moment and both only grow, so tail read later minus
    // head read earlier is never negative; it can overcount (both moved), hence the clamp.
    const Index head = head_.load(std::memory_order_acquire);
    const Index tail = tail_.load(std::memory_order_acquire);
    const Index n = tail - head;
    return n > kCap ? Capacity : n;
  }
  bool empty_approx() const noexcept { return size_approx() == 0; }
  bool full_approx() const noexcept { return size_approx() == Capacity; }

  // Items ever pushed / popped (modulo 2^32, relative to the start index).
  Index pushed() const noexcept { return tail_.load(std::memory_order_acquire) - start_; }
  Index popped() const noexcept { return head_.load(std::memory_order_acquire) - start_; }

 private:
  static constexpr Index kCap = static_cast<Index>(Capacity);
  static constexpr Index kMask = kCap - 1;

  // Consumer's line: its index and its private copy of the producer's.
  alignas(kCacheLine) std::atomic<Index> head_{0};
  Index consumer_tail_ = 0;
  // Producer's line: its index, its private copy of the consumer's, the drop count.
  alignas(kCacheLine) std::atomic<Index> tail_{0};
  Index producer_head_ = 0;
  std::atomic<std::uint32_t> drops_{0};
  Index start_ = 0;  // read-only after construction
  alignas(kCacheLine) T slots_[Capacity];
};

}  // namespace ccge::runtime
