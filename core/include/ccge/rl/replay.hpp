// Replay store with compile-time capacity (paper Algorithm 1's D).
//
// Each entry: observation, executed action, oracle action, reward, next observation, and the
// terminated and truncated flags kept apart (a truncated step still bootstraps). What a full
// store keeps is its policy:
//   ring (the default)  insertion overwrites the oldest entry: the newest Capacity transitions
//   reservoir           a uniform random sample of every transition inserted so far (Vitter's
//                       algorithm R; the CCGE paper's appendix "global distribution matching",
//                       after Isele and Cosgun 2018): the n-th insertion (n counted from 0)
//                       into a full store draws j uniform in [0, n] and replaces slot j when
//                       j < Capacity, else is dropped. Each of the n + 1 transitions seen is
//                       then held with probability Capacity / (n + 1).
// The reservoir's draw is reservoir_draw(seed, n): a pure function of the seed and the count,
// so the store carries no random stream of its own and its checkpoint is the ring's.
// Sampling draws a compile-time batch uniformly, with
// replacement, from the valid entries into caller-owned fixed-size matrices (one sample per
// column, the layout the networks take). Nothing allocates; the store itself is
// Capacity x (2 obs + 2 actions + 3) scalars, so large ones belong in static storage. A
// transition with any non-finite value is refused and counted, never stored.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "ccge/bytes.hpp"
#include "ccge/eigen.hpp"
#include "ccge/optim/vector_ops.hpp"
#include "ccge/rng.hpp"

namespace ccge::rl {

enum class ReplayPolicy : std::uint8_t { Ring, Reservoir };
inline constexpr const char* kReplayPolicyNames[] = {"ring", "reservoir"};

// The n-th output (n from 0) of SplitMix64 started at `seed`: a counter-based stream, so a
// draw is a function of (seed, n) and needs no state.
constexpr std::uint64_t counter_draw(std::uint64_t seed, std::uint64_t n) noexcept {
  std::uint64_t z = seed + (n + 1) * 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// The slot draw of the n-th insertion into a full reservoir: uniform in [0, n], as
// counter_draw(seed, n) modulo n + 1 (a bias below (n + 1) / 2^64); for n = 2^64 - 1 (a
// loaded count: n + 1 wraps to 0) the draw itself.
constexpr std::uint64_t reservoir_draw(std::uint64_t seed, std::uint64_t n) noexcept {
  const std::uint64_t d = counter_draw(seed, n);
  return n + 1 == 0 ? d : d % (n + 1);
}

// One sampled batch, one transition per column (the layout the networks take).
template <typename T, int ObsSize, int ActSize, int Batch>
struct ReplaySample {
  Eigen::Matrix<T, ObsSize, Batch> observation;
  Eigen::Matrix<T, ActSize, Batch> action;
  Eigen::Matrix<T, ActSize, Batch> oracle_action;
  Eigen::Matrix<T, 1, Batch> reward;
  Eigen::Matrix<T, ObsSize, Batch> next_observation;
  Eigen::Matrix<T, 1, Batch> terminated;    // 1 or 0
  Eigen::Matrix<T, 1, Batch> truncated;     // 1 or 0
  std::array<std::int32_t, Batch> index{};  // which entries were drawn
};

template <typename T, int ObsSize, int ActSize, int Capacity>
class ReplayBuffer {
  static_assert(ObsSize > 0 && ActSize > 0, "observation and action sizes must be positive");
  static_assert(Capacity > 0 && Capacity < (1 << 30), "capacity must be in [1, 2^30)");

 public:
  static constexpr int kCapacity = Capacity;
  using Observation = std::array<T, ObsSize>;
  using Action = std::array<T, ActSize>;

  template <int Batch>
  using Sample = ReplaySample<T, ObsSize, ActSize, Batch>;

  // The store's policy (ring unless set; a reservoir draws with `seed`). Set it before the
  // first insertion, and again after load() (a checkpoint holds the entries, not the policy).
  void set_policy(ReplayPolicy policy, std::uint64_t seed = 0) noexcept {
    policy_ = policy;
    reservoir_seed_ = seed;
  }
  ReplayPolicy policy() const noexcept { return policy_; }

  // Takes a transition in; false (nothing stored, rejected() counts it) if a value is
  // non-finite. A full reservoir may drop a finite one (inserted() counts it, size() stays).
  bool insert(const Observation& observation, const Action& action, const Action& oracle_action,
              T reward, const Observation& next_observation, bool terminated,
              bool truncated) noexcept {
    if (!finite(observation) || !finite(action) || !finite(oracle_action) ||
        !std::isfinite(reward) || !finite(next_observation)) {
      ++rejected_;
      return false;
    }
    if (policy_ == ReplayPolicy::Reservoir && size_ == Capacity) {
      const std::uint64_t j = reservoir_draw(reservoir_seed_, inserted_);
      ++inserted_;
      if (j < static_cast<std::uint64_t>(Capacity))
        write(entries_[j], observation, action, oracle_action, reward, next_observation, terminated,
              truncated);
      return true;
    }
    write(entries_[next_], observation, action, oracle_action, reward, next_observation, terminated,
          truncated);
    next_ = next_ + 1 == Capacity ? 0 : next_ + 1;
    if (size_ < Capacity) ++size_;
    ++inserted_;
    return true;
  }

  int size() const noexcept { return size_; }
  bool full() const noexcept { return size_ == Capacity; }
  std::uint64_t inserted() const noexcept { return inserted_; }  // finite ones taken in
  std::uint64_t rejected() const noexcept { return rejected_; }
  // Empties the store (size and the count inserted; rejected() keeps counting).
  void clear() noexcept {
    size_ = next_ = 0;
    inserted_ = 0;
  }

  // Entry i in insertion order: 0 is the oldest still held, size() - 1 the newest (ring; a
  // full reservoir has no such order: slot i).
  int slot_of(int i) const noexcept {
    const int oldest = size_ < Capacity ? 0 : next_;
    const int s = oldest + i;
    return s >= Capacity ? s - Capacity : s;
  }
  const Observation& observation_at(int slot) const noexcept { return entries_[slot].observation; }
  T reward_at(int slot) const noexcept { return entries_[slot].reward; }

  // Uniform draws with replacement over the valid entries. Returns false (out untouched) when
  // the store is empty.
  template <int Batch>
  bool sample(Rng& rng, Sample<Batch>& out) const noexcept {
    if (size_ == 0) return false;
    for (int j = 0; j < Batch; ++j) {
      const auto slot = static_cast<std::int32_t>(rng.below(static_cast<std::uint32_t>(size_)));
      const Entry& e = entries_[slot];
      out.index[static_cast<std::size_t>(j)] = slot;
      for (int i = 0; i < ObsSize; ++i) {
        out.observation(i, j) = e.observation[static_cast<std::size_t>(i)];
        out.next_observation(i, j) = e.next_observation[static_cast<std::size_t>(i)];
      }
      for (int i = 0; i < ActSize; ++i) {
        out.action(i, j) = e.action[static_cast<std::size_t>(i)];
        out.oracle_action(i, j) = e.oracle_action[static_cast<std::size_t>(i)];
      }
      out.reward(0, j) = e.reward;
      out.terminated(0, j) = static_cast<T>(e.terminated);
      out.truncated(0, j) = static_cast<T>(e.truncated);
    }
    return true;
  }

  // Checkpointing: counters and every slot, field by field (no padding bytes in the file).
  static constexpr std::size_t kEntryBytes = sizeof(T) * (2 * ObsSize + 2 * ActSize + 1) + 2;
  static constexpr std::size_t kStateBytes = 2 * sizeof(std::int32_t) + 2 * sizeof(std::uint64_t) +
                                             static_cast<std::size_t>(Capacity) * kEntryBytes;
  void save(ByteWriter& w) const noexcept {
    w.put(static_cast<std::int32_t>(size_));
    w.put(static_cast<std::int32_t>(next_));
    w.put(inserted_);
    w.put(rejected_);
    for (const Entry& e : entries_) {
      w.put(e.observation);
      w.put(e.action);
      w.put(e.oracle_action);
      w.put(e.reward);
      w.put(e.next_observation);
      w.put(e.terminated);
      w.put(e.truncated);
    }
  }
  // Reads what save() wrote; false (store cleared) on a short read, inconsistent counters (a
  // store that is not full holds slots 0 to size - 1 and writes slot size next; it has
  // inserted at least size), or an entry insert() would have refused (a non-finite value, a
  // flag other than 0 or 1).
  bool load(ByteReader& r) noexcept {
    std::int32_t size = 0, next = 0;
    std::uint64_t inserted = 0, rejected = 0;
    if (!(r.get(size) && r.get(next) && r.get(inserted) && r.get(rejected)) || size < 0 ||
        size > Capacity || next < 0 || next >= Capacity || (size < Capacity && next != size) ||
        inserted < static_cast<std::uint64_t>(size) || r.remaining() < kStateBytes - 24) {
      clear();
      return false;
    }
    for (Entry& e : entries_) {
      r.get(e.observation);
      r.get(e.action);
      r.get(e.oracle_action);
      r.get(e.reward);
      r.get(e.next_observation);
      r.get(e.terminated);
      r.get(e.truncated);
      if (!finite(e.observation) || !finite(e.action) || !finite(e.oracle_action) ||
          !std::isfinite(e.reward) || !finite(e.next_observation) || e.terminated > 1 ||
          e.truncated > 1) {
        clear();
        return false;
      }
    }
    size_ = size;
    next_ = next;
    inserted_ = inserted;
    rejected_ = rejected;
    return true;
  }

 private:
  struct Entry;
  static void write(Entry& e, const Observation& observation, const Action& action,
                    const Action& oracle_action, T reward, const Observation& next_observation,
                    bool terminated, bool truncated) noexcept {
    e.observation = observation;
    e.action = action;
    e.oracle_action = oracle_action;
    e.reward = reward;
    e.next_observation = next_observation;
    e.terminated = terminated ? 1 : 0;
    e.truncated = truncated ? 1 : 0;
  }

  struct Entry {
    Observation observation;
    Action action;
    Action oracle_action;
    T reward;
    Observation next_observation;
    std::uint8_t terminated;
    std::uint8_t truncated;
  };

  template <std::size_t N>
  static bool finite(const std::array<T, N>& v) noexcept {
    return optim::all_finite<static_cast<int>(N)>(v.data());
  }

  Entry entries_[Capacity] = {};
  int size_ = 0;
  int next_ = 0;  // slot the next insertion writes
  std::uint64_t inserted_ = 0;
  std::uint64_t rejected_ = 0;
  ReplayPolicy policy_ = ReplayPolicy::Ring;
  std::uint64_t reservoir_seed_ = 0;
};

}  // namespace ccge::rl
