// Whole-file I/O for the host tools.
//
// Writes are atomic: the bytes go to a temporary file next to the target (NAME.tmp.<pid>), are
// flushed to disk, and only then renamed over the target, so a crash or a full disk never
// leaves a half-written file where a good one was. The temporary file being written is known
// to the process's signal handler (signals.hpp), which removes it when a signal ends the
// process mid-write; what a kill -9 leaves, remove_stale_temporaries() clears on the next run.
//
// Reads refuse anything that is not a regular file (a FIFO, a device, a directory) and
// anything larger than the caller's bound before reading a byte.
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

// Reads a regular file of at most max_bytes. Returns "" or a message naming the path.
std::string read_file(const std::string& path, std::vector<std::uint8_t>& out,
                      std::uint64_t max_bytes);

// The temporary file write_file_atomic() is writing now ("" when none): for signal handlers,
// which must not allocate. Async-signal-safe.
const char* temporary_being_written() noexcept;

// Removes the temporary files (NAME.tmp.<pid>) that processes no longer running left in dir.
// Returns how many were removed and adds their bytes to *bytes when given.
int remove_stale_temporaries(const std::string& dir, std::uint64_t* bytes = nullptr);

}  // namespace ccge::host
