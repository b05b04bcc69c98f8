// Fuzz target for the learner's state loader (Learner::load, ccge/rl/learner.hpp: the learner
// state inside checkpoint.bin, versions 1 and 2), on a small learner:
// Learner<float, 3, 1, 16, 8> (3 observations, 1 action, hidden 16, batch 8, two critics).
//
// Contracts checked, for the input as it is and with its CRC recomputed:
//   - a refused state leaves the learner as it was (its whole saved state compared);
//   - a state that loads re-saves to exactly its bytes when it is the current layout
//     (version 2 storing every configuration field); an older one (version 1, or fewer
//     fields) re-saves to the canonical form: the version-2 header, the same body bytes, the
//     stored configuration fields followed by the defaults of the rest; that form loads and
//     re-saves to itself;
//   - a state that loads has the CRC it claims (independent CRC-32);
//   - a loaded learner acts (sampled and deterministic) and runs an update on a fixed batch
//     without any sanitizer report and in bounded time (a degenerate random stream would
//     never return from a draw).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include "ccge/rl/learner.hpp"
#include "fuzz_common.hpp"
#include "fuzz_sizes.hpp"

namespace {

using namespace ccge;
using L = fuzz::SmallLearner;
constexpr const char* kName = "fuzz_learner";

std::vector<std::uint8_t> save(const L& l) {
  std::vector<std::uint8_t> out(L::kStateBytes);
  if (l.save(out.data(), out.size()) != out.size()) fuzz::fail(kName, "a learner does not save");
  return out;
}

struct Fixture {
  L learner, reloaded;
  L::Sample batch;
  std::vector<std::uint8_t> baseline;

  Fixture() {
    rl::LearnerConfig c;
    c.seed = 99;
    learner.reset(c);
    // A batch of finite transitions, and two updates so that the optimizers hold moments.
    Rng rng(3);
    for (int j = 0; j < L::kBatch; ++j) {
      for (int i = 0; i < L::kObs; ++i) {
        batch.observation(i, j) = rng.uniform(-1.0f, 1.0f);
        batch.next_observation(i, j) = rng.uniform(-1.0f, 1.0f);
      }
      batch.action(0, j) = rng.uniform(-1.0f, 1.0f);
      batch.oracle_action(0, j) = rng.uniform(-1.0f, 1.0f);
      batch.reward(0, j) = rng.uniform(-1.0f, 1.0f);
      batch.terminated(0, j) = j == 3 ? 1.0f : 0.0f;
      batch.truncated(0, j) = 0.0f;
    }
    fuzz::learner_update(learner, batch);
    fuzz::learner_update(learner, batch);
    baseline = save(learner);
  }

  void restore() {
    if (learner.load(baseline.data(), baseline.size()) != L::LoadError::Ok)
      fuzz::fail(kName, "the baseline state does not load");
  }

  void check(const std::uint8_t* in, std::size_t size) {
    const L::LoadError e = learner.load(in, size);
    if (e != L::LoadError::Ok) {
      if (!fuzz::same_bytes(save(learner), baseline.data(), baseline.size()))
        fuzz::fail(kName, "a refused state changed the learner");
      return;
    }
    if (fuzz::bitwise_crc32(in, size - 4) != fuzz::get_u32(in + size - 4))
      fuzz::fail(kName, "a state with a wrong CRC loaded");
    const std::vector<std::uint8_t> again = save(learner);
    const std::uint32_t version = fuzz::get_u32(in + 8);
    const std::uint32_t fields =
        version == 1 ? static_cast<std::uint32_t>(L::kConfigFieldsV1) : fuzz::get_u32(in + 36);
    if (version == L::kVersion && fields == static_cast<std::uint32_t>(L::kConfigFields)) {
      if (!fuzz::same_bytes(again, in, size))
        fuzz::fail(kName, "a loaded state does not re-save to the same bytes");
    } else {
      // Canonical form: the same body and stored fields, after the current header.
      const std::size_t header = version == 1 ? L::kHeaderBytesV1 : L::kHeaderBytes;
      const std::size_t kept = size - 4 - header;
      if (std::memcmp(again.data() + L::kHeaderBytes, in + header, kept) != 0)
        fuzz::fail(kName, "an older state re-saves with other body or configuration bytes");
      if (reloaded.load(again.data(), again.size()) != L::LoadError::Ok ||
          !fuzz::same_bytes(save(reloaded), again.data(), again.size()))
        fuzz::fail(kName, "the canonical form of an older state does not reload to itself");
    }
    exercise();
    restore();
  }

  void exercise() {
    const float obs[3] = {0.1f, -0.2f, 0.3f};
    const float oracle[1] = {0.5f};
    fuzz::learner_act(learner, obs, oracle);
    fuzz::learner_update(learner, batch);
    fuzz::learner_act(learner, obs, oracle);
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Fixture* f = new Fixture();
  f->check(data, size);
  if (size >= 4) {
    std::vector<std::uint8_t> repaired = fuzz::bytes_of(data, size);
    fuzz::put_u32(repaired.data() + size - 4, fuzz::bitwise_crc32(repaired.data(), size - 4));
    f->check(repaired.data(), repaired.size());
  }
  return 0;
}
