// Bounds-checked little-endian byte writing and reading for the binary formats (network
// blobs, checkpoints). Both targets (x86-64, Cortex-M) are little-endian; the static_assert
// stops a build on anything else rather than writing incompatible files.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace ccge {

static_assert(std::endian::native == std::endian::little,
              "ccge's binary formats are little-endian; add byte swapping for this target");

class ByteWriter {
 public:
  ByteWriter(std::uint8_t* data, std::size_t capacity) noexcept
      : data_(data), capacity_(capacity) {}

  // Appends the raw bytes of a trivially copyable value (or array of them).
  template <typename V>
  void put(const V& value) noexcept {
    put_bytes(&value, sizeof(V));
  }
  void put_bytes(const void* bytes, std::size_t n) noexcept {
    if (overflow_ || n > capacity_ - size_) {
      overflow_ = true;
      return;
    }
    std::memcpy(data_ + size_, bytes, n);
    size_ += n;
  }

  std::size_t size() const noexcept { return size_; }
  bool overflow() const noexcept { return overflow_; }
  std::uint8_t* data() const noexcept { return data_; }

 private:
  std::uint8_t* data_;
  std::size_t capacity_;
  std::size_t size_ = 0;
  bool overflow_ = false;
};

class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size) noexcept : data_(data), size_(size) {}

  // Reads a value; returns false (value untouched) when fewer than sizeof(V) bytes remain.
  template <typename V>
  bool get(V& value) noexcept {
    return get_bytes(&value, sizeof(V));
  }
  bool get_bytes(void* out, std::size_t n) noexcept {
    if (n > size_ - offset_) return false;
    std::memcpy(out, data_ + offset_, n);
    offset_ += n;
    return true;
  }

  std::size_t offset() const noexcept { return offset_; }
  std::size_t remaining() const noexcept { return size_ - offset_; }
  const std::uint8_t* data() const noexcept { return data_; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t offset_ = 0;
};

}  // namespace ccge
