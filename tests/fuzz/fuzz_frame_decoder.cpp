// Fuzz target for the link's frame decoder (ccge/link/frame.hpp with the SITL protocol):
// libFuzzer calls LLVMFuzzerTestOneInput with random and mutated inputs (the seeds in
// corpus/frame_decoder/ are valid frames, frames back to back, and frames in garbage).
//
// Each input is decoded twice: as a raw byte stream, and as a stream of valid frames built
// from the input's bytes and then damaged at positions the input chooses (so mutated frames
// are reached without relying on the fuzzer to find the CRC). Every frame the decoder hands
// out is checked again here, independently (a bitwise CRC-32, not the decoder's table; the
// protocol's length ranges; the sequence rule), and the program traps on the first frame that
// fails, or on a decoder holding more bytes than one maximum frame.
//
// Built with -DCCGE_FUZZ_STANDALONE, a main() replays the files named on the command line
// (or every file of a directory) through the same entry point, without libFuzzer.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ccge/link/frame.hpp"
#include "ccge/link/sitl_protocol.hpp"

namespace {

namespace link = ccge::link;
namespace sitl = ccge::link::sitl;

std::uint32_t bitwise_crc32(const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

std::uint16_t le16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }

[[noreturn]] void fail() { __builtin_trap(); }

// What an accepted frame must satisfy, checked from its raw bytes.
struct Checker {
  bool have_previous = false;
  std::uint16_t previous = 0;

  void check(const link::FrameView& f) {
    const std::uint8_t* b = f.bytes;
    if (b == nullptr || f.payload != b + link::kHeaderBytes) fail();
    if (b[0] != link::kStartMarker0 || b[1] != link::kStartMarker1) fail();
    if (b[2] != sitl::kVersion || b[3] != f.type) fail();
    if (le16(b + 4) != f.sequence || le16(b + 6) != f.length) fail();
    if (le16(b + 8) != static_cast<std::uint16_t>(bitwise_crc32(b, 8) & 0xFFFFu)) fail();
    const link::LengthRange range = sitl::Protocol::payload_length(f.type);
    if (!range.known() || !range.contains(f.length) || f.length > sitl::kMaxPayload) fail();
    const std::size_t body = link::kHeaderBytes + f.length;
    const std::uint32_t crc = static_cast<std::uint32_t>(b[body]) |
                              (static_cast<std::uint32_t>(b[body + 1]) << 8) |
                              (static_cast<std::uint32_t>(b[body + 2]) << 16) |
                              (static_cast<std::uint32_t>(b[body + 3]) << 24);
    if (crc != bitwise_crc32(b, body)) fail();
    // Sequence: a session start may carry any number; otherwise the frame follows the last
    // accepted one, possibly after refused frames, but never repeats or goes back.
    if (have_previous && !sitl::Protocol::starts_session(f.type)) {
      const std::uint16_t ahead = static_cast<std::uint16_t>(f.sequence - previous);
      if (ahead == 0 || ahead > 0x8000u) fail();
    }
    have_previous = true;
    previous = f.sequence;
  }
};

void run(sitl::Decoder& d, Checker& checker, const std::uint8_t* data, std::size_t size) {
  for (std::size_t i = 0; i < size; ++i) {
    bool ready = d.feed(data[i]);
    while (ready) {
      checker.check(d.frame());
      ready = d.next();
    }
    if (d.pending_bytes() > sitl::Decoder::kMaxFrame) fail();
  }
  if (d.flush_partial()) {
    do checker.check(d.frame());
    while (d.next());
  }
}

// Valid frames from the input's bytes (type, sequence step and payload length chosen by the
// input), each damaged at up to three positions the input chooses.
std::size_t build_mutated(const std::uint8_t* data, std::size_t size, std::uint8_t* out,
                          std::size_t capacity) {
  static const std::uint8_t kTypes[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14};
  std::size_t pos = 0, used = 0;
  std::uint16_t seq = 0;
  while (pos + 4 <= size && used + sitl::kMaxFrame <= capacity) {
    const std::uint8_t type = kTypes[data[pos] % sizeof kTypes];
    const link::LengthRange range = sitl::Protocol::payload_length(type);
    const std::size_t span = static_cast<std::size_t>(range.max - range.min) + 1;
    const std::size_t length = range.min + (data[pos + 1] % span);
    seq = static_cast<std::uint16_t>(seq + 1 + (data[pos + 2] % 3 == 0 ? data[pos + 2] : 0));
    const std::uint8_t damage = data[pos + 3];
    pos += 4;
    std::uint8_t* f = out + used;
    for (std::size_t k = 0; k < length; ++k)
      f[link::kHeaderBytes + k] = pos + k < size ? data[pos + k] : static_cast<std::uint8_t>(k);
    const std::size_t n = link::seal_frame(f, capacity - used, sitl::kVersion, type, seq, length);
    if (n == 0) break;
    for (int j = 0; j < (damage & 3); ++j) {
      const std::size_t at = pos + static_cast<std::size_t>(j) < size
                                 ? data[pos + static_cast<std::size_t>(j)] % n
                                 : static_cast<std::size_t>(j);
      f[at] ^= static_cast<std::uint8_t>(1u << ((damage >> 2) & 7));
    }
    pos += (damage >> 5) + 1;
    used += n;
  }
  return used;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static sitl::Decoder decoder;  // large: static, reset per input below
  static std::uint8_t frames[16 * sitl::kMaxFrame];
  decoder = sitl::Decoder{};
  Checker raw;
  run(decoder, raw, data, size);

  decoder = sitl::Decoder{};
  Checker mutated;
  const std::size_t n = build_mutated(data, size, frames, sizeof frames);
  run(decoder, mutated, frames, n);
  return 0;
}

#ifdef CCGE_FUZZ_STANDALONE
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

int main(int argc, char** argv) {
  std::vector<std::filesystem::path> files;
  for (int i = 1; i < argc; ++i) {
    const std::filesystem::path p(argv[i]);
    if (std::filesystem::is_directory(p)) {
      for (const auto& e : std::filesystem::directory_iterator(p))
        if (e.is_regular_file()) files.push_back(e.path());
    } else {
      files.push_back(p);
    }
  }
  for (const auto& p : files) {
    std::ifstream in(p, std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                          std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
  }
  std::printf("fuzz_frame_decoder: %zu inputs ran clean\n", files.size());
  return 0;
}
#endif
