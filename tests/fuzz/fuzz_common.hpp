// What the fuzz targets share: a failed check that stops the program (libFuzzer then writes
// the input that caused it), an independent CRC-32 to check the loaders' own against, and
// little-endian field access for repairing checksums in a copy of an input.
//
// Checksums stop almost every mutated input at the first check, so each target runs an input
// twice: as it is (the checksum and everything before it), and with its checksums recomputed
// (everything after them). The second pass is where the structure of a blob is fuzzed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

namespace ccge::fuzz {

// Prints what a loader broke and stops; libFuzzer reports the input as a crash.
[[noreturn]] inline void fail(const char* target, const char* what) {
  std::fprintf(stderr, "\n%s: contract broken: %s\n", target, what);
  std::fflush(stderr);
  __builtin_trap();
}

// CRC-32 (zlib's), bit by bit: not the core's table, so a wrong table would be caught too.
inline std::uint32_t bitwise_crc32(const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

inline std::uint32_t get_u32(const std::uint8_t* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}
inline void put_u32(std::uint8_t* p, std::uint32_t v) { std::memcpy(p, &v, 4); }

// The bytes of an input, owned (a repaired copy is edited in place).
inline std::vector<std::uint8_t> bytes_of(const std::uint8_t* data, std::size_t size) {
  return std::vector<std::uint8_t>(data, data + size);
}

inline bool same_bytes(const std::vector<std::uint8_t>& a, const std::uint8_t* b, std::size_t n) {
  return a.size() == n && (n == 0 || std::memcmp(a.data(), b, n) == 0);
}

}  // namespace ccge::fuzz
