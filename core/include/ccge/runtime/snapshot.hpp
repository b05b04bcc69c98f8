// Parameter snapshots from the learner to the control side: a triple buffer.
//
//   Snapshot<Floats, Check = WordChecksum>
//
// Writer (the learner's thread, one):  publish(version, stamp, fill) or publish(version, stamp,
//                                      src): fills the back buffer, stamps it with the version
//                                      (the learner's update count), a caller-defined time stamp
//                                      and a checksum, and swaps it into the middle.
// Reader (the control thread, one):    poll(sink) at a step boundary: when a newer publication
//                                      is waiting, swaps it out of the middle, verifies it and
//                                      hands it to sink(const float* data, std::size_t floats),
//                                      which copies it where the control side wants it (its
//                                      networks). Otherwise does nothing.
//
// Why a triple buffer and not a seqlock. Three slots: one the writer owns (back), one the
// reader owns (front), one in the middle, whose index and a "fresh" bit sit in one 32-bit atomic.
// Each side swaps its slot with the middle by a single atomic exchange, so
//   - neither side ever waits, retries or fails: publish is one exchange, poll is one relaxed
//     load when nothing is new and one exchange when something is (wait-free, bounded);
//   - a slot is only ever accessed by its owner, so it can never be read torn, and the copies
//     are plain memcpy (vectorised; no per-word atomics, clean under ThreadSanitizer without
//     any fence, which GCC's TSan does not model);
//   - the reader always gets the newest complete publication, never an older one.
// A seqlock needs one shared buffer instead of three, but its reader copies word by word
// through atomics, has to retry when the writer overlapped the copy (the pick-up time is then
// a multiple of a copy, and with a long payload and a busy writer it can fail and keep stale
// parameters) and needs a second buffer of its own so that a failed copy does not clobber the
// parameters in use. For the control step a bounded pick-up time matters more than memory; on
// a part short of RAM a seqlock can be added behind the same interface.
//
// Memory orders: the writer's exchange is acq_rel: release publishes its plain writes to the
// slot it hands over; acquire orders the reader's earlier reads of the slot it takes back
// (handed over by the reader's release) before its next writes. The reader's exchange is the
// mirror image. RMW operations continue release sequences, so publications the reader skipped
// cause no trouble.
//
// Integrity and staleness. Every slot carries the version, the stamp and a checksum over the
// floats' bit patterns seeded with the version. The reader recomputes it before handing the
// data out; a mismatch (memory corruption, a bug) or a version that does not increase is
// refused and counted, and the control side keeps the parameters it has. The checksum is a
// word-wise Fletcher-style sum by default (about one cycle a word; CRC-32 from ccge/crc32.hpp
// costs several cycles a byte, Crc32Checksum selects it), or NoChecksum.
//
// Memory: 3 x (Floats x 4 + 64) bytes, in the object (static storage for large payloads).
// Cortex-M: one 32-bit exchange (LDREX/STREX: Cortex-M3 and up); 64-bit fields are plain data.
#pragma once

#include <atomic>
#include <bit>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ccge/crc32.hpp"
#include "ccge/runtime/spsc_queue.hpp"  // kCacheLine

namespace ccge::runtime {

// --- checksums ------------------------------------------------------------------------------

// Fletcher-style over 32-bit words modulo 2^32 in four interleaved lanes (so it vectorises):
// per lane a += w, b += a; position-sensitive through b. Seeded with the version, so a slot's
// contents and its label are bound together.
struct WordChecksum {
  static std::uint32_t compute(const float* data, std::size_t n, std::uint64_t version) noexcept {
    std::uint32_t a[4] = {static_cast<std::uint32_t>(version),
                          static_cast<std::uint32_t>(version >> 32), 0x9E3779B9u, 0x7F4A7C15u};
    std::uint32_t b[4] = {1u, 2u, 3u, 4u};
    std::size_t i = 0;
    for (; i + 4 <= n; i += 4) {
      for (int l = 0; l < 4; ++l) {
        a[l] += std::bit_cast<std::uint32_t>(data[i + static_cast<std::size_t>(l)]);
        b[l] += a[l];
      }
    }
    for (int l = 0; i < n; ++i, ++l) {
      a[l] += std::bit_cast<std::uint32_t>(data[i]);
      b[l] += a[l];
    }
    std::uint32_t h = static_cast<std::uint32_t>(n);
    for (int l = 0; l < 4; ++l) {
      h = (h ^ a[l]) * 0x01000193u;
      h = (h ^ b[l]) * 0x01000193u;
    }
    return h;
  }
};

// CRC-32 (zlib's) over the version's 8 bytes then the floats' bytes (host byte order).
struct Crc32Checksum {
  static std::uint32_t compute(const float* data, std::size_t n, std::uint64_t version) noexcept {
    std::uint8_t v[8];
    for (int k = 0; k < 8; ++k) v[k] = static_cast<std::uint8_t>(version >> (8 * k));
    const std::uint32_t c = crc32(v, 8);
    return crc32(reinterpret_cast<const std::uint8_t*>(data), n * sizeof(float), c);
  }
};

// No verification (the triple buffer cannot tear; this only gives up the corruption check).
struct NoChecksum {
  static std::uint32_t compute(const float*, std::size_t, std::uint64_t) noexcept { return 0; }
};

// --- the snapshot ---------------------------------------------------------------------------

enum class PollStatus : std::uint8_t {
  Unchanged,  // nothing newer was published since the last poll
  Updated,    // a newer, verified publication was handed to the sink
  Corrupt,    // a newer publication failed its checksum: refused, previous parameters kept
  NotNewer,   // a publication whose version did not increase: refused (writer misuse)
};

struct PollResult {
  PollStatus status = PollStatus::Unchanged;
  std::uint64_t version = 0;  // the version the reader holds after the poll (0: none yet)
  std::uint64_t stamp = 0;    // its time stamp, as given to publish
};

// What the reader has seen (read by the reader's thread; copy it out to report elsewhere).
struct ReaderStats {
  std::uint64_t polls = 0;
  std::uint64_t updates = 0;    // publications picked up and handed out
  std::uint64_t corrupt = 0;    // refused: checksum mismatch
  std::uint64_t not_newer = 0;  // refused: version did not increase
};

template <std::size_t Floats, typename Check = WordChecksum>
class Snapshot {
  static_assert(Floats >= 1, "an empty payload");
  static_assert(std::atomic<std::uint32_t>::is_always_lock_free, "needs lock-free 32-bit atomics");

 public:
  static constexpr std::size_t kFloats = Floats;

  Snapshot() noexcept = default;
  Snapshot(const Snapshot&) = delete;
  Snapshot& operator=(const Snapshot&) = delete;

  // --- writer -----------------------------------------------------------------------------

  // fill(float* dst) writes all Floats values of the new publication. version must increase
  // from one publication to the next (0 is reserved for "nothing published").
  template <typename Fill>
  requires std::invocable<Fill&, float*>
  void publish(std::uint64_t version, std::uint64_t stamp, Fill&& fill) noexcept {
    Slot& s = slots_[back_];
    fill(s.data);
    s.version = version;
    s.stamp = stamp;
    s.checksum = Check::compute(s.data, Floats, version);
    const std::uint32_t old = middle_.exchange(back_ | kFresh, std::memory_order_acq_rel);
    back_ = old & kIndexMask;
    published_.store(static_cast<std::uint32_t>(version), std::memory_order_relaxed);
  }
  void publish(std::uint64_t version, std::uint64_t stamp, const float* src) noexcept {
    publish(version, stamp, [src](float* dst) { std::memcpy(dst, src, sizeof(float) * Floats); });
  }

  // The low 32 bits of the newest published version (any thread; relaxed: a hint for reports
  // such as "the reader is k publications behind", not a synchronisation point).
  std::uint32_t latest_version_hint() const noexcept {
    return published_.load(std::memory_order_relaxed);
  }

  // --- reader -----------------------------------------------------------------------------

  // At a step boundary: if a newer publication is waiting, takes it, verifies it and calls
  // sink(const float* data, std::size_t floats) to copy it out. Never waits or allocates.
  template <typename Sink>
  requires std::invocable<Sink&, const float*, std::size_t> PollResult poll(Sink&& sink)
  noexcept {
    ++stats_.polls;
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return current();
    const std::uint32_t old = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = old & kIndexMask;
    const Slot& s = slots_[front_];
    if (s.version <= version_) {
      ++stats_.not_newer;
      return result(PollStatus::NotNewer);
    }
    if (Check::compute(s.data, Floats, s.version) != s.checksum) {
      ++stats_.corrupt;
      return result(PollStatus::Corrupt);
    }
    sink(static_cast<const float*>(s.data), Floats);
    version_ = s.version;
    stamp_ = s.stamp;
    ++stats_.updates;
    return result(PollStatus::Updated);
  }
  // Copies a newer publication into dst (Floats values); dst is left alone otherwise.
  PollResult poll_into(float* dst) noexcept {
    return poll(
        [dst](const float* src, std::size_t n) { std::memcpy(dst, src, sizeof(float) * n); });
  }

  // The version and stamp the reader holds (reader's thread).
  PollResult current() const noexcept { return result(PollStatus::Unchanged); }
  const ReaderStats& reader_stats() const noexcept { return stats_; }

  // For tests: a slot's floats and checksum (to damage a publication on purpose). Only while
  // neither side runs.
  float* slot_data_for_testing(int slot) noexcept { return slots_[slot].data; }

 private:
  static constexpr std::uint32_t kIndexMask = 3u;
  static constexpr std::uint32_t kFresh = 4u;

  struct alignas(kCacheLine) Slot {
    std::uint64_t version = 0;
    std::uint64_t stamp = 0;
    std::uint32_t checksum = 0;
    alignas(kCacheLine) float data[Floats] = {};
  };

  PollResult result(PollStatus status) const noexcept {
    PollResult r;
    r.status = status;
    r.version = version_;
    r.stamp = stamp_;
    return r;
  }

  Slot slots_[3];
  // The shared word: middle slot index | kFresh when it holds a publication not yet taken.
  alignas(kCacheLine) std::atomic<std::uint32_t> middle_{1};
  std::atomic<std::uint32_t> published_{0};
  // Writer's own.
  alignas(kCacheLine) std::uint32_t back_ = 0;
  // Reader's own.
  alignas(kCacheLine) std::uint32_t front_ = 2;
  std::uint64_t version_ = 0;
  std::uint64_t stamp_ = 0;
  ReaderStats stats_{};
};

}  // namespace ccge::runtime
