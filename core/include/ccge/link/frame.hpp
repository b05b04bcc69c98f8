// Framed messages over a byte stream (a UART, a socket), and the byte-at-a-time decoder that
// finds them again after garbage.
//
//   offset  bytes  field
//   0       2      start marker 0xC5 0x3A
//   2       1      protocol version
//   3       1      message type
//   4       2      sequence number (little-endian; per direction, +1 per frame, wraps at 2^16)
//   6       2      payload length n (little-endian)
//   8       2      header check: the low 16 bits of CRC-32 over bytes 0-7
//   10      n      payload
//   10+n    4      CRC-32 (ccge/crc32.hpp) over bytes 0 .. 9+n
//
// Why a header check as well as the frame's CRC: a damaged length must not make the decoder
// swallow up to a maximum-length payload (and the good frames inside it) before the CRC can
// tell; with the check the decoder refuses a bad header after 10 bytes and looks for the next
// marker from the byte after the refused one.
//
// The decoder (FrameDecoder<Protocol>) takes one byte per call, so it can run in a UART
// receive interrupt: the per-byte work is a bounded number of operations plus one CRC table
// step, except when a candidate frame is refused, which costs a rescan of the bytes it holds
// (at most one maximum frame) for the next marker. It hands out only frames that passed every
// check, in this order: marker, header check, version, known type, payload length within the
// type's range, CRC-32, sequence number. Each refusal is counted by kind (DecoderCounts).
// Protocol supplies the version, the largest payload, each type's payload-length range (an
// empty range: unknown type) and which types start a session:
//
//   struct P {
//     static constexpr std::uint8_t kVersion = 1;
//     static constexpr std::size_t kMaxPayload = 1024;                 // <= 65535
//     static constexpr LengthRange payload_length(std::uint8_t type);  // {min, max}
//     static constexpr bool starts_session(std::uint8_t type);
//   };
//
// Sequence numbers: the first accepted frame, and every frame of a session-starting type,
// sets the expected number to its own plus one. Any other frame must carry exactly the
// expected number. One that does not is refused and counted; if it is ahead (frames were
// lost: 1 to 2^15 ahead in serial-number arithmetic) the decoder expects its successor next,
// so the stream recovers after one refused frame; if it is behind (a repeat, a replay) the
// expectation stays, so an old frame cannot disturb the stream.
//
// Freestanding: no allocation (the buffer is a member array of one maximum frame), no
// exceptions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ccge/crc32.hpp"

namespace ccge::link {

inline constexpr std::uint8_t kStartMarker0 = 0xC5;
inline constexpr std::uint8_t kStartMarker1 = 0x3A;
inline constexpr std::size_t kHeaderBytes = 10;
inline constexpr std::size_t kTrailerBytes = 4;
inline constexpr std::size_t kFrameOverhead = kHeaderBytes + kTrailerBytes;
inline constexpr std::size_t kMaxPayloadLimit = 65535;  // the length field's range

constexpr std::size_t frame_size(std::size_t payload_bytes) noexcept {
  return kFrameOverhead + payload_bytes;
}

// A type's allowed payload lengths; min > max marks an unknown type.
struct LengthRange {
  std::uint16_t min = 1;
  std::uint16_t max = 0;
  constexpr bool known() const noexcept { return min <= max; }
  constexpr bool contains(std::size_t n) const noexcept { return n >= min && n <= max; }
};

namespace detail {
constexpr void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
constexpr std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
constexpr std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
constexpr std::uint16_t header_check(const std::uint8_t* header) noexcept {
  return static_cast<std::uint16_t>(crc32(header, 8) & 0xFFFFu);
}
}  // namespace detail

// Writes the header and the CRC around a payload that is already at out + kHeaderBytes (so a
// message can be built in place). Returns the frame's size, or 0 (nothing written) when
// payload_bytes exceeds the length field or the frame does not fit capacity.
inline std::size_t seal_frame(std::uint8_t* out, std::size_t capacity, std::uint8_t version,
                              std::uint8_t type, std::uint16_t sequence,
                              std::size_t payload_bytes) noexcept {
  if (payload_bytes > kMaxPayloadLimit || capacity < frame_size(payload_bytes)) return 0;
  out[0] = kStartMarker0;
  out[1] = kStartMarker1;
  out[2] = version;
  out[3] = type;
  detail::put_u16(out + 4, sequence);
  detail::put_u16(out + 6, static_cast<std::uint16_t>(payload_bytes));
  detail::put_u16(out + 8, detail::header_check(out));
  const std::uint32_t crc = crc32(out, kHeaderBytes + payload_bytes);
  std::uint8_t* t = out + kHeaderBytes + payload_bytes;
  for (int k = 0; k < 4; ++k) t[k] = static_cast<std::uint8_t>(crc >> (8 * k));
  return frame_size(payload_bytes);
}

// Copies payload into out and seals it (payload may be null when payload_bytes is 0).
inline std::size_t encode_frame(std::uint8_t* out, std::size_t capacity, std::uint8_t version,
                                std::uint8_t type, std::uint16_t sequence,
                                const std::uint8_t* payload, std::size_t payload_bytes) noexcept {
  if (payload_bytes > kMaxPayloadLimit || capacity < frame_size(payload_bytes)) return 0;
  if (payload_bytes != 0) std::memmove(out + kHeaderBytes, payload, payload_bytes);
  return seal_frame(out, capacity, version, type, sequence, payload_bytes);
}

// One direction's sender: numbers its frames 0, 1, 2, ... (a new session starts again at 0).
class FrameSender {
 public:
  explicit FrameSender(std::uint8_t version) noexcept : version_(version) {}
  std::size_t seal(std::uint8_t* out, std::size_t capacity, std::uint8_t type,
                   std::size_t payload_bytes) noexcept {
    const std::size_t n = seal_frame(out, capacity, version_, type, next_, payload_bytes);
    if (n != 0) ++next_;
    return n;
  }
  std::size_t encode(std::uint8_t* out, std::size_t capacity, std::uint8_t type,
                     const std::uint8_t* payload, std::size_t payload_bytes) noexcept {
    const std::size_t n =
        encode_frame(out, capacity, version_, type, next_, payload, payload_bytes);
    if (n != 0) ++next_;
    return n;
  }
  std::uint16_t next_sequence() const noexcept { return next_; }
  void restart(std::uint16_t next = 0) noexcept { next_ = next; }

 private:
  std::uint8_t version_;
  std::uint16_t next_ = 0;
};

// An accepted frame: valid until the decoder is next fed, advanced or flushed.
struct FrameView {
  std::uint8_t type = 0;
  std::uint16_t sequence = 0;
  const std::uint8_t* payload = nullptr;
  std::size_t length = 0;
  const std::uint8_t* bytes = nullptr;  // the whole frame as received (frame_size(length))
};

struct DecoderCounts {
  std::uint32_t frames = 0;         // accepted
  std::uint32_t header_check = 0;   // refused: header check mismatch
  std::uint32_t version = 0;        // refused: another protocol version
  std::uint32_t type = 0;           // refused: unknown message type
  std::uint32_t length = 0;         // refused: payload length outside the type's range
  std::uint32_t crc = 0;            // refused: CRC-32 mismatch
  std::uint32_t sequence = 0;       // refused: not the expected sequence number
  std::uint32_t skipped_bytes = 0;  // bytes dropped while looking for a start marker
  std::uint32_t resyncs = 0;        // runs of dropped bytes (each ends at a valid header)

  // Frames refused for any reason (a damaged start marker shows in resyncs instead: without
  // it there is no frame to refuse).
  constexpr std::uint32_t bad_frames() const noexcept {
    return header_check + version + type + length + crc + sequence;
  }
};

// Why a frame whose header check passed was refused: its header fields are then what the
// sender wrote, so a receiver can tell the sender (a frame failing the header check, or a
// damaged marker, says nothing reliable about itself and is only counted).
enum class Refusal : std::uint8_t { None = 0, Version, Type, Length, Crc, Sequence };

constexpr const char* refusal_name(Refusal r) noexcept {
  switch (r) {
    case Refusal::None: return "none";
    case Refusal::Version: return "another protocol version";
    case Refusal::Type: return "unknown message type";
    case Refusal::Length: return "payload length outside the type's range";
    case Refusal::Crc: return "CRC-32 mismatch";
    case Refusal::Sequence: return "out of sequence";
  }
  return "unknown";
}

struct RefusedFrame {
  Refusal reason = Refusal::None;
  std::uint8_t version = 0;
  std::uint8_t type = 0;
  std::uint16_t sequence = 0;
  std::uint16_t length = 0;
};

template <typename Protocol>
class FrameDecoder {
 public:
  static constexpr std::size_t kMaxPayload = Protocol::kMaxPayload;
  static_assert(kMaxPayload <= kMaxPayloadLimit, "the length field holds 16 bits");
  static constexpr std::size_t kMaxFrame = frame_size(kMaxPayload);

  // Takes one received byte. Returns true when a frame has passed every check: frame()
  // describes it until the next feed(), next() or flush_partial(). Feeding again without
  // calling next() first drops that frame (it has been handed out).
  bool feed(std::uint8_t byte) noexcept {
    if (ready_) release_frame();
    buf_[n_++] = byte;
    return parse();
  }

  // After frame() has been handled: goes on with bytes buffered behind it (left from a
  // refused candidate). True when they complete another valid frame.
  bool next() noexcept {
    if (ready_) release_frame();
    return parse();
  }

  // Gives up on a partial candidate (call it when the line has been idle for longer than a
  // frame takes): drops its first byte and rescans the rest. True if that yields a frame.
  bool flush_partial() noexcept {
    if (ready_) release_frame();
    if (n_ == 0) return false;
    drop_front(1);
    return parse();
  }

  bool ready() const noexcept { return ready_; }
  FrameView frame() const noexcept {
    FrameView v;
    if (!ready_) return v;
    v.type = buf_[3];
    v.sequence = detail::get_u16(buf_ + 4);
    v.length = detail::get_u16(buf_ + 6);
    v.payload = buf_ + kHeaderBytes;
    v.bytes = buf_;
    return v;
  }
  const DecoderCounts& counts() const noexcept { return counts_; }
  // The latest frame refused after a valid header, and how many such refusals so far.
  const RefusedFrame& last_refused() const noexcept { return last_refused_; }
  std::uint32_t refused_with_valid_header() const noexcept { return refused_valid_header_; }
  // Bytes held for a candidate not yet complete (0 when idle between frames).
  std::size_t pending_bytes() const noexcept { return ready_ ? 0 : n_; }

  // Forget the expected sequence number (the next accepted frame sets it).
  void reset_sequence() noexcept { have_sequence_ = false; }

 private:
  // Examines buffered bytes from parsed_ on until a frame is complete or bytes run out.
  bool parse() noexcept {
    while (parsed_ < n_) {
      const std::size_t i = parsed_;
      const std::uint8_t b = buf_[i];
      if (i == 0) {
        if (b != kStartMarker0) {
          drop_front(1);
          continue;
        }
        crc_ = ~0u;
      } else if (i == 1) {
        if (b != kStartMarker1) {
          drop_front(1);
          continue;
        }
      }
      if (i < kHeaderBytes + payload_length_) crc_ = crc_step(crc_, b);
      parsed_ = i + 1;
      if (parsed_ == kHeaderBytes) {
        if (!check_header()) {
          drop_front(1);
          continue;
        }
        skipping_ = false;
      } else if (parsed_ > kHeaderBytes && parsed_ == frame_size(payload_length_)) {
        if (!check_frame()) {
          drop_front(1);
          continue;
        }
        ready_ = true;
        ++counts_.frames;
        return true;
      }
    }
    return false;
  }

  static constexpr std::uint32_t crc_step(std::uint32_t c, std::uint8_t b) noexcept {
    return ccge::detail::kCrc32Table[(c ^ b) & 0xFFu] ^ (c >> 8);
  }

  bool check_header() noexcept {
    if (detail::get_u16(buf_ + 8) != detail::header_check(buf_)) {
      ++counts_.header_check;
      return false;
    }
    if (buf_[2] != Protocol::kVersion) {
      ++counts_.version;
      return refuse(Refusal::Version);
    }
    const LengthRange range = Protocol::payload_length(buf_[3]);
    if (!range.known()) {
      ++counts_.type;
      return refuse(Refusal::Type);
    }
    const std::size_t n = detail::get_u16(buf_ + 6);
    if (!range.contains(n) || n > kMaxPayload) {
      ++counts_.length;
      return refuse(Refusal::Length);
    }
    payload_length_ = n;
    return true;
  }

  bool check_frame() noexcept {
    const std::uint32_t crc = ~crc_;
    if (detail::get_u32(buf_ + kHeaderBytes + payload_length_) != crc) {
      ++counts_.crc;
      return refuse(Refusal::Crc);
    }
    const std::uint8_t type = buf_[3];
    const std::uint16_t seq = detail::get_u16(buf_ + 4);
    if (Protocol::starts_session(type) || !have_sequence_) {
      have_sequence_ = true;
      expected_ = static_cast<std::uint16_t>(seq + 1);
      return true;
    }
    const std::uint16_t ahead = static_cast<std::uint16_t>(seq - expected_);
    if (ahead == 0) {
      expected_ = static_cast<std::uint16_t>(seq + 1);
      return true;
    }
    ++counts_.sequence;
    if (ahead < 0x8000u) expected_ = static_cast<std::uint16_t>(seq + 1);
    return refuse(Refusal::Sequence);
  }

  bool refuse(Refusal reason) noexcept {
    last_refused_.reason = reason;
    last_refused_.version = buf_[2];
    last_refused_.type = buf_[3];
    last_refused_.sequence = detail::get_u16(buf_ + 4);
    last_refused_.length = detail::get_u16(buf_ + 6);
    ++refused_valid_header_;
    return false;
  }

  // Drops k bytes at the front (counted as skipped) and restarts the candidate at the next
  // start marker among the rest.
  void drop_front(std::size_t k) noexcept {
    if (!skipping_) {
      skipping_ = true;
      ++counts_.resyncs;
    }
    std::size_t p = k;
    while (p < n_ && buf_[p] != kStartMarker0) ++p;
    counts_.skipped_bytes += static_cast<std::uint32_t>(p);
    remove_front(p);
  }

  void release_frame() noexcept {
    ready_ = false;
    remove_front(frame_size(payload_length_));
  }

  void remove_front(std::size_t k) noexcept {
    if (k >= n_) {
      n_ = 0;
    } else {
      std::memmove(buf_, buf_ + k, n_ - k);
      n_ -= k;
    }
    parsed_ = 0;
    payload_length_ = 0;
  }

  std::uint8_t buf_[kMaxFrame] = {};
  std::size_t n_ = 0;       // bytes buffered
  std::size_t parsed_ = 0;  // of which examined as the current candidate
  std::size_t payload_length_ = 0;
  std::uint32_t crc_ = ~0u;
  bool ready_ = false;
  bool skipping_ = false;
  bool have_sequence_ = false;
  std::uint16_t expected_ = 0;
  DecoderCounts counts_{};
  RefusedFrame last_refused_{};
  std::uint32_t refused_valid_header_ = 0;
};

}  // namespace ccge::link
