// Whole-file I/O for the host tools. Writes are atomic: the bytes go to a temporary file in
// the same directory, are flushed to disk, and only then renamed over the target, so a crash
// or a full disk never leaves a half-written file where a good one was.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ccge::host {

// Returns an empty string on success, otherwise a message naming the path and the cause.
std::string write_file_atomic(const std::string& path, const std::uint8_t* data, std::size_t size);
inline std::string write_file_atomic(const std::string& path, const std::string& text) {
  return write_file_atomic(path, reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
}
std::string read_file(const std::string& path, std::vector<std::uint8_t>& out);

}  // namespace ccge::host
