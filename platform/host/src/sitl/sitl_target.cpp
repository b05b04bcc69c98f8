#include "sitl_target.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

namespace ccge::host::sitl {

namespace {

std::string describe_status(int status) {
  if (status < 0) return "still running";
  if (status >= 128) return "killed by signal " + std::to_string(status - 128);
  switch (status) {
    case 0: return "exited with 0";
    case 20: return "exited with 20 (the image saw no frame for its timeout: host gone)";
    case 21: return "exited with 21 (the image's heap was asked for memory)";
    default: return "exited with " + std::to_string(status);
  }
}

std::string default_socket_path() {
  static std::atomic<int> n{0};
  return "/tmp/ccge-sitl-" + std::to_string(::getpid()) + "-" + std::to_string(n++) + ".sock";
}

}  // namespace

link::FrameView SitlTarget::Frame::view() const noexcept {
  link::FrameView v;
  v.type = type;
  v.payload = payload.data();
  v.length = payload.size();
  return v;
}

SitlTarget::SitlTarget(SitlOptions options)
    : options_(std::move(options)),
      decoder_(std::make_unique<proto::Decoder>()),
      tx_(proto::kMaxFrame) {
  socket_path_ = options_.socket_path.empty() ? default_socket_path() : options_.socket_path;
}

SitlTarget::~SitlTarget() { shutdown(); }

const link::DecoderCounts& SitlTarget::link_counts() const noexcept { return decoder_->counts(); }

double SitlTarget::now() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void SitlTarget::launch() {
  if (options_.firmware.empty()) throw SitlError("no firmware image given");
  if (::access(options_.firmware.c_str(), R_OK) != 0)
    throw SitlError("cannot read the firmware image '" + options_.firmware +
                    "': " + std::strerror(errno));
  if (socket_path_.size() >= sizeof(sockaddr_un::sun_path))
    throw SitlError("socket path too long: " + socket_path_);
  ::unlink(socket_path_.c_str());
  std::vector<std::string> args = {options_.qemu,
                                   "-M",
                                   options_.machine,
                                   "-nographic",
                                   "-monitor",
                                   "none",
                                   "-semihosting-config",
                                   "enable=on,target=native",
                                   "-icount",
                                   options_.icount,
                                   "-kernel",
                                   options_.firmware,
                                   "-chardev",
                                   "socket,id=link,path=" + socket_path_ + ",server=on,wait=on",
                                   "-serial",
                                   "chardev:link"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  int log_fd = -1;
  if (!options_.log_path.empty()) {
    log_fd = ::open(options_.log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (log_fd < 0)
      throw SitlError("cannot write '" + options_.log_path + "': " + std::strerror(errno));
  }
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) throw SitlError(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    // QEMU dies with the host (a host killed with -9 leaves no emulator behind).
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    if (log_fd >= 0) {
      ::dup2(log_fd, STDOUT_FILENO);
      ::dup2(log_fd, STDERR_FILENO);
    }
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, STDIN_FILENO);
    ::execvp(argv[0], argv.data());
    std::fprintf(stderr, "cannot run %s: %s\n", argv[0], std::strerror(errno));
    ::_exit(127);
  }
  if (log_fd >= 0) ::close(log_fd);
  pid_ = pid;
  running_ = true;
}

std::string SitlTarget::qemu_state() {
  if (pid_ > 0 && status_ < 0) {
    int st = 0;
    const pid_t r = ::waitpid(pid_, &st, WNOHANG);
    if (r == pid_) status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }
  std::string s = "QEMU (pid " + std::to_string(pid_) + ") " + describe_status(status_);
  if (!options_.log_path.empty()) s += "; its output: " + options_.log_path;
  return s;
}

void SitlTarget::fail(const std::string& message) {
  const std::string state = qemu_state();
  shutdown();
  throw SitlError(message + " [" + state + "]");
}

void SitlTarget::connect_socket(double deadline) {
  for (;;) {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) fail(std::string("socket: ") + std::strerror(errno));
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", socket_path_.c_str());
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0) {
      fd_ = fd;
      return;
    }
    ::close(fd);
    qemu_state();
    if (status_ >= 0) fail("QEMU stopped before listening on " + socket_path_);
    if (now() > deadline)
      fail("QEMU did not listen on " + socket_path_ + " within " +
           std::to_string(options_.start_timeout_s) + " s");
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

void SitlTarget::send(std::size_t n) {
  if (n == 0) fail("internal: a frame did not encode");
  const double t0 = now();
  std::size_t done = 0;
  while (done < n) {
    const ssize_t w = ::send(fd_, tx_.data() + done, n - done, MSG_NOSIGNAL);
    if (w < 0) {
      if (errno == EINTR) continue;
      fail(std::string("writing to the target: ") + std::strerror(errno));
    }
    done += static_cast<std::size_t>(w);
  }
  timing_.send_s += now() - t0;
  timing_.bytes_sent += n;
  ++timing_.frames_sent;
}

SitlTarget::Frame SitlTarget::receive(double deadline, const char* waiting_for) {
  std::uint8_t buf[4096];
  while (ready_.empty()) {
    const double left = deadline - now();
    if (left <= 0)
      fail(std::string("no ") + waiting_for + " from the target within " +
           std::to_string(options_.reply_timeout_s) + " s");
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left * 1000.0) + 1);
    if (r < 0) {
      if (errno == EINTR) continue;
      fail(std::string("poll: ") + std::strerror(errno));
    }
    if (r == 0) continue;
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(std::string("reading from the target: ") + std::strerror(errno));
    }
    if (n == 0)
      fail(std::string("the target closed the link while the host waited for ") + waiting_for);
    timing_.bytes_received += static_cast<std::uint64_t>(n);
    for (ssize_t i = 0; i < n; ++i) {
      bool more = decoder_->feed(buf[i]);
      while (more) {
        const link::FrameView f = decoder_->frame();
        ready_.push_back({f.type, std::vector<std::uint8_t>(f.payload, f.payload + f.length)});
        more = decoder_->next();
      }
    }
  }
  Frame f = std::move(ready_.front());
  ready_.erase(ready_.begin());
  return f;
}

SitlTarget::Frame SitlTarget::expect(proto::MessageType type, double deadline,
                                     const char* waiting_for) {
  for (;;) {
    Frame f = receive(deadline, waiting_for);
    if (f.type == static_cast<std::uint8_t>(type)) return f;
    if (f.type == static_cast<std::uint8_t>(proto::MessageType::Error)) {
      proto::ErrorHead head;
      const char* text = nullptr;
      std::size_t len = 0;
      std::string why = "(undecodable)";
      if (proto::decode_error(f.view(), head, text, len)) why.assign(text, len);
      if (head.code == static_cast<std::uint8_t>(proto::ErrorCode::RefusedFrame) &&
          expected_refusals_ > 0) {
        --expected_refusals_;
        refusals_.push_back(why);
        continue;
      }
      fail(std::string("the target refused a ") + proto::message_name(head.refused_type) +
           " while the host waited for " + waiting_for + ": " + why);
    }
    if (f.type == static_cast<std::uint8_t>(proto::MessageType::LearnerDone)) {
      proto::LearnerDone d;
      if (proto::decode_message(f.view(), d)) transitions_done_ = d.transitions;
      continue;  // a report the host does not wait for now
    }
    fail(std::string("unexpected ") + proto::message_name(f.type) + " while waiting for " +
         waiting_for);
  }
}

const proto::HelloAck& SitlTarget::start(const proto::Hello& hello) {
  if (running_) throw SitlError("start: already started");
  hello_ = hello;
  launch();
  const double deadline = now() + options_.start_timeout_s;
  connect_socket(deadline);
  send(proto::encode_hello(sender_, hello, tx_.data(), tx_.size()));
  Frame f = receive(deadline, "HelloAck (an image that stays silent may not be a SITL image)");
  if (f.type == static_cast<std::uint8_t>(proto::MessageType::Error)) {
    proto::ErrorHead head;
    const char* text = nullptr;
    std::size_t len = 0;
    proto::decode_error(f.view(), head, text, len);
    fail("the target refused the Hello: " + std::string(text != nullptr ? text : "", len) +
         " (an image built from other sources than this host: rebuild both)");
  }
  if (f.type != static_cast<std::uint8_t>(proto::MessageType::HelloAck) ||
      !proto::decode_message(f.view(), ack_))
    fail(std::string("expected a HelloAck, got ") + proto::message_name(f.type));
  if (ack_.status != 0) {
    std::string why = proto::hello_status_name(static_cast<proto::HelloStatus>(ack_.status));
    // The image's Error frame after the refusal names the field.
    try {
      Frame e = receive(now() + 2.0, "the refusal's reason");
      proto::ErrorHead head;
      const char* text = nullptr;
      std::size_t len = 0;
      if (proto::decode_error(e.view(), head, text, len)) why += ": " + std::string(text, len);
    } catch (const SitlError&) {
    }
    char sizes[160];
    std::snprintf(sizes, sizeof sizes,
                  " (image: observation %u, action %u, hidden %u, batch %u, critics %u, "
                  "replay slots %u)",
                  ack_.observation_size, ack_.action_size, ack_.hidden, ack_.batch, ack_.critics,
                  ack_.replay_slots);
    fail("the target refused the Hello: " + why + sizes);
  }
  return ack_;
}

StepReply SitlTarget::step(std::uint32_t step, std::uint8_t flags, float reward,
                           const float* observation) {
  const proto::StepHead head{step, flags, reward};
  send(proto::encode_with_floats(sender_, proto::MessageType::Step, head, observation,
                                 hello_.head.observation_size, tx_.data(), tx_.size()));
  const double t0 = now();
  Frame f = expect(proto::MessageType::Action, t0 + options_.reply_timeout_s, "Action");
  StepReply r;
  if (!proto::decode_with_floats(f.view(), r.head, r.action.data(), hello_.head.action_size))
    fail("an Action of the wrong size for step " + std::to_string(step));
  if (r.head.step != step)
    fail("the Action answers step " + std::to_string(r.head.step) + ", not " +
         std::to_string(step));
  const double t1 = now();
  timing_.action_wait_s += t1 - t0;
  ++timing_.steps;
  transitions_sent_ = r.head.transitions_sent;
  if (hello_.head.mode == static_cast<std::uint8_t>(proto::LearnerMode::Locked)) {
    while (transitions_done_ < transitions_sent_) {
      Frame d = receive(t1 + options_.reply_timeout_s, "LearnerDone");
      proto::LearnerDone done;
      if (d.type != static_cast<std::uint8_t>(proto::MessageType::LearnerDone) ||
          !proto::decode_message(d.view(), done))
        fail(std::string("expected LearnerDone, got ") + proto::message_name(d.type));
      transitions_done_ = done.transitions;
    }
    timing_.learner_wait_s += now() - t1;
  }
  return r;
}

proto::Stats SitlTarget::stats() {
  send(proto::encode_empty(sender_, proto::MessageType::StatsRequest, tx_.data(), tx_.size()));
  const double t0 = now();
  Frame f = expect(proto::MessageType::Stats, t0 + options_.reply_timeout_s, "Stats");
  timing_.other_wait_s += now() - t0;
  proto::Stats s;
  if (!proto::decode_message(f.view(), s)) fail("a Stats of the wrong size");
  return s;
}

proto::Finished SitlTarget::finish() {
  send(proto::encode_empty(sender_, proto::MessageType::Finish, tx_.data(), tx_.size()));
  const double t0 = now();
  Frame f = expect(proto::MessageType::Finished, t0 + options_.reply_timeout_s, "Finished");
  timing_.other_wait_s += now() - t0;
  proto::Finished done;
  if (!proto::decode_message(f.view(), done)) fail("a Finished of the wrong size");
  return done;
}

std::vector<std::uint8_t> SitlTarget::fetch_policy() {
  send(proto::encode_empty(sender_, proto::MessageType::PolicyRequest, tx_.data(), tx_.size()));
  const double t0 = now();
  std::vector<std::uint8_t> blob;
  std::uint32_t total = 0, crc = 0;
  do {
    Frame f = expect(proto::MessageType::PolicyChunk, t0 + options_.reply_timeout_s, "PolicyChunk");
    proto::PolicyChunkHead head;
    const std::uint8_t* data = nullptr;
    std::size_t n = 0;
    if (!proto::decode_policy_chunk(f.view(), head, data, n)) fail("a malformed PolicyChunk");
    if (blob.empty()) {
      total = head.total_bytes;
      crc = head.blob_crc;
      if (total == 0 || total > (1u << 26))
        fail("a PolicyChunk announcing " + std::to_string(total) + " bytes");
    }
    if (head.total_bytes != total || head.blob_crc != crc || head.offset != blob.size() ||
        blob.size() + n > total)
      fail("PolicyChunks out of order or inconsistent");
    blob.insert(blob.end(), data, data + n);
  } while (blob.size() < total);
  timing_.other_wait_s += now() - t0;
  if (ccge::crc32(blob.data(), blob.size()) != crc) fail("the policy blob fails its CRC-32");
  return blob;
}

int SitlTarget::bye() {
  send(proto::encode_empty(sender_, proto::MessageType::Bye, tx_.data(), tx_.size()));
  const double t0 = now();
  Frame f = expect(proto::MessageType::ByeAck, t0 + options_.reply_timeout_s, "ByeAck");
  proto::ByeAck ack;
  if (!proto::decode_message(f.view(), ack)) fail("a ByeAck of the wrong size");
  // QEMU exits with the image's code right after the ByeAck.
  while (status_ < 0) {
    qemu_state();
    if (status_ >= 0) break;
    if (now() > t0 + options_.reply_timeout_s) fail("QEMU did not exit after the ByeAck");
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  timing_.other_wait_s += now() - t0;
  const int code = status_;
  shutdown();
  if (code != ack.exit_code)
    throw SitlError("QEMU exited with " + std::to_string(code) + ", the ByeAck announced " +
                    std::to_string(ack.exit_code));
  return code;
}

void SitlTarget::send_raw(const std::uint8_t* bytes, std::size_t n) {
  if (n > tx_.size()) tx_.resize(n);
  std::memcpy(tx_.data(), bytes, n);
  send(n);
  --timing_.frames_sent;
}

int SitlTarget::wait_for_exit(double timeout_s) {
  const double deadline = now() + timeout_s;
  while (status_ < 0 && now() < deadline) {
    qemu_state();
    if (status_ < 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const int code = status_;
  if (code >= 0) shutdown();
  return code;
}

void SitlTarget::shutdown() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (pid_ > 0 && status_ < 0) {
    qemu_state();
    if (status_ < 0) {
      ::kill(pid_, SIGKILL);
      int st = 0;
      if (::waitpid(pid_, &st, 0) == pid_)
        status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
  }
  if (running_) ::unlink(socket_path_.c_str());
  running_ = false;
}

}  // namespace ccge::host::sitl
