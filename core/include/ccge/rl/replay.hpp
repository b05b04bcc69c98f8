// Ring-buffer replay store with compile-time capacity (paper Algorithm 1's D).
//
// Each entry: observation, executed action, oracle action, reward, next observation, and the
// terminated and truncated flags kept apart (a truncated step still bootstraps). Insertion
// overwrites the oldest entry once full. Sampling draws a compile-time batch uniformly, with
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

  // Stores a transition; false (nothing stored, rejected() counts it) if a value is non-finite.
  bool insert(const Observation& observation, const Action& action, const Action& oracle_action,
              T reward, const Observation& next_observation, bool terminated,
              bool truncated) noexcept {
    if (!finite(observation) || !finite(action) || !finite(oracle_action) ||
        !std::isfinite(reward) || !finite(next_observation)) {
      ++rejected_;
      return false;
    }
    Entry& e = entries_[next_];
    e.observation = observation;
    e.action = action;
    e.oracle_action = oracle_action;
    e.reward = reward;
    e.next_observation = next_observation;
    e.terminated = terminated ? 1 : 0;
    e.truncated = truncated ? 1 : 0;
    next_ = next_ + 1 == Capacity ? 0 : next_ + 1;
    if (size_ < Capacity) ++size_;
    ++inserted_;
    return true;
  }

  int size() const noexcept { return size_; }
  bool full() const noexcept { return size_ == Capacity; }
  std::uint64_t inserted() const noexcept { return inserted_; }
  std::uint64_t rejected() const noexcept { return rejected_; }
  void clear() noexcept { size_ = next_ = 0; }

  // Entry i in insertion order: 0 is the oldest still held, size() - 1 the newest.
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
  // Reads what save() wrote; false (store cleared) on a short read or inconsistent counters.
  bool load(ByteReader& r) noexcept {
    std::int32_t size = 0, next = 0;
    std::uint64_t inserted = 0, rejected = 0;
    if (!(r.get(size) && r.get(next) && r.get(inserted) && r.get(rejected)) || size < 0 ||
        size > Capacity || next < 0 || next >= Capacity || r.remaining() < kStateBytes - 24) {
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
    }
    size_ = size;
    next_ = next;
    inserted_ = inserted;
    rejected_ = rejected;
    return true;
  }

 private:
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
};

}  // namespace ccge::rl
