// A replay store that keeps each observation once: the next observation of a transition is
// the observation of the slot after it, stored again only where the chain breaks (an episode
// end, or any transition whose observation is not the previous one's next observation).
//
//   CompactReplay<T, Obs, Act, Slots>
//
// Why: a transition (s, a, a_o, r, s', terminated, truncated) of the full ReplayBuffer
// (replay.hpp) stores two observations, and on a flight controller the observation is most
// of a transition (QuadX: 23 of 32 floats besides s'). Consecutive transitions of an episode
// share s'_t = s_{t+1}, so storing s' apart doubles the largest part for nothing. Here a slot
// holds one observation and, when it starts a transition, the action, oracle action, reward
// and flags; the ring always ends with an observation-only slot holding the newest s'.
//
// What it holds: the newest transitions that fit Slots slots, where each transition takes
// one slot, each break in the chain one more, and the newest s' one: with episodes of length
// L, about Slots * L / (L + 1) transitions. insert() decides sharing by comparing the new s
// with the stored newest s' bit for bit, so it is exact (a shared observation is the same
// bits the full store would have held).
//
// Sampling is uniform with replacement over the transitions held, drawn exactly as
// ReplayBuffer::sample draws (one rng.below(size()) per sample), into the same ReplaySample
// the learner takes: sample j of batch is the transition of insertion rank below(size()) among
// those held, oldest first. Before the store first drops a transition that is the very
// transition ReplayBuffer would return for the same draws. Transitions in insertion order sit
// in an index ring (16-bit when Slots <= 65536), so a draw is O(1).
//
// A transition with a non-finite value is refused and counted, never stored (as
// ReplayBuffer). Nothing allocates; the store is Slots x (4 (Obs + 2 Act + 1) + 1 + index)
// bytes for float, in static storage.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "ccge/optim/vector_ops.hpp"
#include "ccge/rl/replay.hpp"
#include "ccge/rng.hpp"

namespace ccge::rl {

template <typename T, int ObsSize, int ActSize, int Slots>
class CompactReplay {
  static_assert(ObsSize > 0 && ActSize > 0, "observation and action sizes must be positive");
  static_assert(Slots >= 2 && Slots < (1 << 30), "slots must be in [2, 2^30)");

 public:
  static constexpr int kSlots = Slots;
  using Observation = std::array<T, ObsSize>;
  using Action = std::array<T, ActSize>;
  using Index = std::conditional_t<(Slots <= 65536), std::uint16_t, std::uint32_t>;
  template <int Batch>
  using Sample = ReplaySample<T, ObsSize, ActSize, Batch>;

  // Bytes per slot (observation, action, oracle action, reward, flags, index entry).
  static constexpr std::size_t kSlotBytes =
      sizeof(T) * (ObsSize + 2 * ActSize + 1) + 1 + sizeof(Index);

  // One stored transition, as inserted.
  struct Transition {
    Observation observation;
    Action action;
    Action oracle_action;
    T reward;
    Observation next_observation;
    bool terminated;
    bool truncated;
  };

  // Stores a transition; false (nothing stored, rejected() counts it) if a value is non-finite.
  bool insert(const Observation& observation, const Action& action, const Action& oracle_action,
              T reward, const Observation& next_observation, bool terminated,
              bool truncated) noexcept {
    if (!finite(observation) || !finite(action) || !finite(oracle_action) ||
        !std::isfinite(reward) || !finite(next_observation)) {
      ++rejected_;
      return false;
    }
    int slot;
    if (used_ > 0 && same_bits(obs_[newest()], observation)) {
      slot = newest();  // the previous s' is this s: that slot starts the transition
      ++shared_;
    } else {
      slot = append(observation);
    }
    action_[slot] = action;
    oracle_[slot] = oracle_action;
    reward_[slot] = reward;
    flags_[slot] = static_cast<std::uint8_t>(kIsTransition | (terminated ? kTerminated : 0) |
                                             (truncated ? kTruncated : 0));
    const int pos = wrap(index_head_ + transitions_);
    index_[pos] = static_cast<Index>(slot);
    ++transitions_;
    append(next_observation);
    ++inserted_;
    return true;
  }

  // Transitions held.
  int size() const noexcept { return transitions_; }
  // Slots in use (transitions, chain breaks and the newest next observation).
  int slots_used() const noexcept { return used_; }
  std::uint64_t inserted() const noexcept { return inserted_; }
  std::uint64_t rejected() const noexcept { return rejected_; }
  // Insertions whose observation was the previous next observation (stored once).
  std::uint64_t shared_observations() const noexcept { return shared_; }
  void clear() noexcept { used_ = head_ = transitions_ = index_head_ = 0; }

  // The transition of insertion rank i among those held (0: the oldest).
  Transition at(int i) const noexcept {
    const int slot = index_[wrap(index_head_ + i)];
    Transition t;
    t.observation = obs_[slot];
    t.action = action_[slot];
    t.oracle_action = oracle_[slot];
    t.reward = reward_[slot];
    t.next_observation = obs_[wrap(slot + 1)];
    t.terminated = (flags_[slot] & kTerminated) != 0;
    t.truncated = (flags_[slot] & kTruncated) != 0;
    return t;
  }

  // Uniform draws with replacement over the transitions held. Returns false (out untouched)
  // when the store is empty.
  template <int Batch>
  bool sample(Rng& rng, Sample<Batch>& out) const noexcept {
    if (transitions_ == 0) return false;
    for (int j = 0; j < Batch; ++j) {
      const auto rank = static_cast<int>(rng.below(static_cast<std::uint32_t>(transitions_)));
      const int slot = index_[wrap(index_head_ + rank)];
      const int next = wrap(slot + 1);
      out.index[static_cast<std::size_t>(j)] = slot;
      for (int i = 0; i < ObsSize; ++i) {
        out.observation(i, j) = obs_[slot][static_cast<std::size_t>(i)];
        out.next_observation(i, j) = obs_[next][static_cast<std::size_t>(i)];
      }
      for (int i = 0; i < ActSize; ++i) {
        out.action(i, j) = action_[slot][static_cast<std::size_t>(i)];
        out.oracle_action(i, j) = oracle_[slot][static_cast<std::size_t>(i)];
      }
      out.reward(0, j) = reward_[slot];
      out.terminated(0, j) = (flags_[slot] & kTerminated) != 0 ? T(1) : T(0);
      out.truncated(0, j) = (flags_[slot] & kTruncated) != 0 ? T(1) : T(0);
    }
    return true;
  }

 private:
  static constexpr std::uint8_t kIsTransition = 1;
  static constexpr std::uint8_t kTerminated = 2;
  static constexpr std::uint8_t kTruncated = 4;

  static constexpr int wrap(int i) noexcept { return i >= Slots ? i - Slots : i; }
  int newest() const noexcept { return wrap(head_ + used_ - 1); }

  // Appends an observation-only slot, dropping the oldest slot (and the transition it
  // starts, always the oldest one held) when the ring is full. Returns the new slot.
  int append(const Observation& observation) noexcept {
    if (used_ == Slots) {
      if ((flags_[head_] & kIsTransition) != 0) {
        index_head_ = wrap(index_head_ + 1);
        --transitions_;
      }
      head_ = wrap(head_ + 1);
      --used_;
    }
    const int slot = wrap(head_ + used_);
    obs_[slot] = observation;
    flags_[slot] = 0;
    ++used_;
    return slot;
  }

  static bool same_bits(const Observation& a, const Observation& b) noexcept {
    return std::memcmp(a.data(), b.data(), sizeof(T) * ObsSize) == 0;
  }
  template <std::size_t N>
  static bool finite(const std::array<T, N>& v) noexcept {
    return optim::all_finite<static_cast<int>(N)>(v.data());
  }

  Observation obs_[Slots] = {};
  Action action_[Slots] = {};
  Action oracle_[Slots] = {};
  T reward_[Slots] = {};
  std::uint8_t flags_[Slots] = {};
  Index index_[Slots] = {};  // slots of the transitions held, oldest first from index_head_
  int used_ = 0;
  int head_ = 0;  // oldest slot
  int transitions_ = 0;
  int index_head_ = 0;
  std::uint64_t inserted_ = 0;
  std::uint64_t rejected_ = 0;
  std::uint64_t shared_ = 0;
};

}  // namespace ccge::rl
