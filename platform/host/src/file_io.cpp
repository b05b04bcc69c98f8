#include "ccge_host/file_io.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace ccge::host {

namespace {

std::string failure(const std::string& what, const std::string& path) {
  return what + " '" + path + "': " + std::strerror(errno);
}

// The temporary file being written, for the signal handler: a fixed buffer and a flag.
char g_temporary[4096];
std::atomic<bool> g_writing{false};

void set_temporary(const std::string& tmp) noexcept {
  if (tmp.size() >= sizeof g_temporary) return;  // too long to register: not cleaned by signals
  std::memcpy(g_temporary, tmp.c_str(), tmp.size() + 1);
  g_writing.store(true, std::memory_order_release);
}
void clear_temporary() noexcept { g_writing.store(false, std::memory_order_release); }

// "NAME.tmp.<digits>": the pid, or -1.
long temporary_pid(const char* name) noexcept {
  const char* at = std::strstr(name, ".tmp.");
  if (at == nullptr) return -1;
  const char* digits = at + 5;
  while (const char* next = std::strstr(digits, ".tmp.")) digits = next + 5;
  if (*digits == '\0') return -1;
  long pid = 0;
  for (const char* p = digits; *p != '\0'; ++p) {
    if (*p < '0' || *p > '9' || pid > 100000000) return -1;
    pid = pid * 10 + (*p - '0');
  }
  return pid > 0 ? pid : -1;
}

}  // namespace

const char* temporary_being_written() noexcept {
  return g_writing.load(std::memory_order_acquire) ? g_temporary : "";
}

std::string write_file_atomic(const std::string& path, const std::uint8_t* data, std::size_t size) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  set_temporary(tmp);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    clear_temporary();
    return failure("cannot create", tmp);
  }
  auto give_up = [&](const char* what) {
    const std::string err = failure(what, tmp);
    ::close(fd);
    ::unlink(tmp.c_str());
    clear_temporary();
    return err;
  };
  std::size_t written = 0;
  while (written < size) {
    const ssize_t n = ::write(fd, data + written, size - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      return give_up("cannot write");
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) return give_up("cannot flush");
  if (::close(fd) != 0) {
    const std::string err = failure("cannot flush", tmp);
    ::unlink(tmp.c_str());
    clear_temporary();
    return err;
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = failure("cannot rename into", path);
    ::unlink(tmp.c_str());
    clear_temporary();
    return err;
  }
  clear_temporary();
  return {};
}

std::string read_file(const std::string& path, std::vector<std::uint8_t>& out,
                      std::uint64_t max_bytes) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer; it is refused below.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return failure("cannot open", path);
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const std::string err = failure("cannot stat", path);
    ::close(fd);
    return err;
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    return "refusing '" + path + "': not a regular file";
  }
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes) {
    ::close(fd);
    return "refusing '" + path + "': " + std::to_string(st.st_size) +
           " bytes, more than such a file can be (" + std::to_string(max_bytes) + ")";
  }
  out.assign(static_cast<std::size_t>(st.st_size), 0);
  std::size_t got = 0;
  while (got < out.size()) {
    const ssize_t n = ::read(fd, out.data() + got, out.size() - got);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n <= 0) break;
    got += static_cast<std::size_t>(n);
  }
  std::uint8_t extra = 0;
  const bool grew = got == out.size() && ::read(fd, &extra, 1) > 0;
  ::close(fd);
  if (got != out.size() || grew) return "cannot read '" + path + "': it changed while read";
  return {};
}

int remove_stale_temporaries(const std::string& dir, std::uint64_t* bytes) {
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) return 0;
  int removed = 0;
  while (const dirent* e = ::readdir(d)) {
    const long pid = temporary_pid(e->d_name);
    if (pid < 0 || pid == ::getpid()) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;  // still running
    const std::string path = dir + "/" + e->d_name;
    struct stat st {};
    if (::lstat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
    if (::unlink(path.c_str()) == 0) {
      ++removed;
      if (bytes != nullptr) *bytes += static_cast<std::uint64_t>(st.st_size);
    }
  }
  ::closedir(d);
  return removed;
}

}  // namespace ccge::host
