// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), as zlib's crc32(): the check value of
// "123456789" is 0xCBF43926. The 1 KB table is built at compile time.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace ccge {

namespace detail {
constexpr std::array<std::uint32_t, 256> make_crc32_table() noexcept {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}
inline constexpr std::array<std::uint32_t, 256> kCrc32Table = make_crc32_table();
}  // namespace detail

// Continue a CRC over more bytes: crc32(b, crc32(a)) == crc32(a followed by b).
constexpr std::uint32_t crc32(const std::uint8_t* data, std::size_t size,
                              std::uint32_t previous = 0) noexcept {
  std::uint32_t c = ~previous;
  for (std::size_t i = 0; i < size; ++i) c = detail::kCrc32Table[(c ^ data[i]) & 0xffu] ^ (c >> 8);
  return ~c;
}

}  // namespace ccge
