// Fuzz target for the training loop's state loader (TrainingLoop::load, ccge/rl/training.hpp)
// and the replay store's inside it (ReplayBuffer::load, ccge/rl/replay.hpp): the loop state in
// checkpoint.bin, on a small loop (a 3-observation, 1-action counting task, the learner
// Learner<float, 3, 1, 16, 8>, a 16-transition store), once with a ring store and once with a
// reservoir.
//
// Contracts checked (the loop state carries no checksum of its own; the checkpoint's covers
// it):
//   - a refused state leaves the loop as it was, except that a replay store that failed to
//     read is left empty (its size, next slot and insertion count zero; the rest of the loop
//     state unchanged);
//   - a state that loads re-saves to exactly its bytes, and its store's counters are ones
//     insertions reach (not full: the next slot is the size; at least size inserted);
//   - a loaded loop steps through an episode with its learner updating on the loaded store,
//     without any sanitizer report and in bounded time, and every transition the store then
//     hands out is one insert() could have stored: finite values, flags 0 or 1.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "ccge/rl/training.hpp"
#include "fuzz_common.hpp"
#include "fuzz_sizes.hpp"

namespace {

using namespace ccge;
using L = fuzz::SmallLearner;
constexpr const char* kName = "fuzz_training_loop";
constexpr int kCapacity = fuzz::kSmallCapacity;

using Loop = fuzz::SmallLoop;
constexpr std::size_t kReplayAt = 8 + 4 * 8 + sizeof(Rng::State) + 4;  // the store's counters

struct Subject {
  fuzz::CountingTask task;
  rl::NoOracle<1> oracle;
  L learner;
  Loop loop;
  std::vector<std::uint8_t> baseline, learner_baseline;

  explicit Subject(rl::ReplayPolicy policy)
      : learner(fuzz::small_learner_config(1, rl::OracleUse::Off)),
        loop(task, oracle, learner, fuzz::small_training_config(), fuzz::small_schedule(policy)) {
    // Four episodes: the store full (20 transitions into 16 slots), the learner updated.
    while (loop.episodes() < 4) fuzz::loop_step(loop);
    baseline = save(true);
    learner_baseline.resize(L::kStateBytes);
    learner.save(learner_baseline.data(), learner_baseline.size());
  }

  std::vector<std::uint8_t> save(bool with_replay) const {
    std::vector<std::uint8_t> out(Loop::state_bytes(with_replay));
    if (loop.save(out.data(), out.size(), with_replay) != out.size())
      fuzz::fail(kName, "a loop at an episode boundary does not save");
    return out;
  }

  void restore() {
    if (!loop.load(baseline.data(), baseline.size()))
      fuzz::fail(kName, "the baseline state does not load");
    if (learner.load(learner_baseline.data(), learner_baseline.size()) != L::LoadError::Ok)
      fuzz::fail(kName, "the baseline learner does not load");
  }

  void check(const std::uint8_t* in, std::size_t size) {
    if (!loop.load(in, size)) {
      const std::vector<std::uint8_t> now = save(true);
      if (now == baseline) return;
      // The store emptied: size, next and inserted zero; everything before them unchanged,
      // the rejected count kept.
      std::uint8_t zeros[16] = {};
      if (std::memcmp(now.data(), baseline.data(), kReplayAt) != 0 ||
          std::memcmp(now.data() + kReplayAt, zeros, 16) != 0 ||
          std::memcmp(now.data() + kReplayAt + 16, baseline.data() + kReplayAt + 16, 8) != 0)
        fuzz::fail(kName, "a refused state changed the loop (beyond emptying the store)");
      restore();
      return;
    }
    const bool with_replay = fuzz::get_u32(in + kReplayAt - 4) != 0;
    if (!fuzz::same_bytes(save(with_replay), in, size))
      fuzz::fail(kName, "a loaded state does not re-save to the same bytes");
    if (with_replay) {
      // Counters a store reaches by insertions: not full, it holds slots 0 to size - 1 and
      // writes slot size next; it has inserted at least size.
      const auto at = [in](std::size_t i) {
        std::int32_t v;
        std::memcpy(&v, in + kReplayAt + 4 * i, 4);
        return v;
      };
      std::uint64_t inserted;
      std::memcpy(&inserted, in + kReplayAt + 8, 8);
      if ((at(0) < kCapacity && at(1) != at(0)) || inserted < static_cast<std::uint64_t>(at(0)))
        fuzz::fail(kName, "a store with inconsistent counters loaded");
    }
    exercise();
    restore();
  }

  void exercise() {
    const std::uint64_t episodes = loop.episodes();
    for (int i = 0; i < 12 && loop.episodes() == episodes; ++i) fuzz::loop_step(loop);
    const auto& replay = loop.replay();
    if (replay.size() < 0 || replay.size() > kCapacity)
      fuzz::fail(kName, "the store's size is out of range");
    if (replay.size() == 0) return;
    L::Sample s;
    Rng rng(11);
    if (!replay.sample(rng, s)) fuzz::fail(kName, "a non-empty store does not sample");
    for (int j = 0; j < L::kBatch; ++j) {
      if (!s.observation.col(j).allFinite() || !s.next_observation.col(j).allFinite() ||
          !s.action.col(j).allFinite() || !s.oracle_action.col(j).allFinite() ||
          !std::isfinite(s.reward(0, j)))
        fuzz::fail(kName, "the store holds a non-finite transition");
      for (float flag : {s.terminated(0, j), s.truncated(0, j)})
        if (flag != 0.0f && flag != 1.0f)
          fuzz::fail(kName, "the store holds a terminated or truncated flag other than 0 or 1");
    }
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Subject* ring = new Subject(rl::ReplayPolicy::Ring);
  static Subject* reservoir = new Subject(rl::ReplayPolicy::Reservoir);
  ring->check(data, size);
  reservoir->check(data, size);
  return 0;
}
