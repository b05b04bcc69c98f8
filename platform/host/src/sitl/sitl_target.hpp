// The host's end of the SITL link: starts qemu-system-arm with a learning firmware image
// (platform/cortex-m/sitl/fw_sitl.elf), connects to its UART0 through a QEMU socket chardev,
// and speaks the protocol of ccge/link/sitl_protocol.hpp.
//
//   SitlTarget target(options);                 // nothing runs yet
//   const HelloAck& t = target.start(hello);    // QEMU, connection, handshake (sizes checked)
//   auto a = target.step(k, flags, reward, obs);  // Step -> Action (locked mode: and the
//                                                 // step's LearnerDone)
//   target.stats(); target.finish(); target.fetch_policy();  // ccge::nn::save blob
//   int code = target.bye();                    // ByeAck, then QEMU's exit status
//
// Every wait has a deadline (options.reply_timeout_s); when it passes, or the target refuses
// a message (Error), or QEMU exits, the call throws SitlError naming what it waited for and
// what QEMU did. The destructor (and any error) kills a QEMU still running, collects its exit
// status and removes the socket file; QEMU also dies with this process (PR_SET_PDEATHSIG).
// Plain compiled-once C++: the sizes are run-time values from the handshake.
#pragma once

#include <sys/types.h>

#include <array>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "ccge/link/sitl_protocol.hpp"

namespace ccge::host::sitl {

namespace proto = ccge::link::sitl;

class SitlError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SitlOptions {
  std::string firmware;  // the image (.elf)
  std::string qemu = "qemu-system-arm";
  std::string machine = "mps2-an500";  // mps2-an386 for the Cortex-M4 image
  std::string socket_path;             // empty: /tmp/ccge-sitl-<pid>-<n>.sock
  std::string log_path;                // QEMU's stdout and stderr (semihosting); empty: inherit
  double start_timeout_s = 30.0;       // QEMU listening, connected, HelloAck received
  double reply_timeout_s = 60.0;       // any reply (a locked step's updates included)
  // -icount shift=0 (one emulated instruction per ns: the image's instruction counts are
  // exact); sleep=on so that idle guest time follows the host's clock (the image's host-gone
  // watchdog then measures the host's silence, not a jump to its own deadline).
  std::string icount = "shift=0,align=off,sleep=on";
};

// Where the host's wall time went (seconds), and the link's counters.
struct LinkTiming {
  double send_s = 0;          // writing frames to the socket
  double action_wait_s = 0;   // Step sent -> Action received (link + the control step)
  double learner_wait_s = 0;  // Action -> LearnerDone (locked: the step's updates)
  double other_wait_s = 0;    // the other replies (Stats, Finished, policy, ...)
  std::uint64_t steps = 0;
  std::uint64_t bytes_sent = 0, bytes_received = 0;
  std::uint64_t frames_sent = 0;
};

struct StepReply {
  proto::ActionHead head;
  std::array<float, proto::kMaxAction> action{};
  bool acted() const noexcept { return (head.flags & proto::kNoAction) == 0; }
  bool followed_oracle() const noexcept { return (head.flags & proto::kOracleExecuted) != 0; }
};

class SitlTarget {
 public:
  explicit SitlTarget(SitlOptions options);
  ~SitlTarget();
  SitlTarget(const SitlTarget&) = delete;
  SitlTarget& operator=(const SitlTarget&) = delete;

  // Starts QEMU, connects and sends hello; returns the target's HelloAck. Throws SitlError
  // when QEMU does not start, the target refuses (with its reason) or sizes differ.
  const proto::HelloAck& start(const proto::Hello& hello);

  // One step (observation of hello.observation_size floats). Training steps in locked mode
  // also wait for the LearnerDone of the transition the step completed.
  StepReply step(std::uint32_t step, std::uint8_t flags, float reward, const float* observation);

  proto::Stats stats();
  proto::Finished finish();                  // stop learning; the final parameters are in use
  std::vector<std::uint8_t> fetch_policy();  // after finish(): the actor (ccge::nn::save blob)
  // Bye, ByeAck, then waits for QEMU to exit; returns its exit status (the image's code).
  int bye();

  // For tests of the link. send_raw writes bytes as they are (garbage, damaged frames);
  // next_sequence is the number the next frame from here carries (a damaged copy of a frame
  // should carry it too, so that the frames after it stay in sequence). wait_for_exit lets the
  // host go silent and waits up to timeout_s for QEMU to stop on its own: its exit status, or
  // -1 if it is still running.
  void send_raw(const std::uint8_t* bytes, std::size_t n);
  // The target reports frames it refused after a valid header (ErrorCode::RefusedFrame); such
  // a report fails the call that receives it, except for the next `n` after this call.
  void expect_refusals(int n) noexcept { expected_refusals_ += n; }
  const std::vector<std::string>& refusals() const noexcept { return refusals_; }
  std::uint16_t next_sequence() const noexcept { return sender_.next_sequence(); }
  int wait_for_exit(double timeout_s);

  const proto::HelloAck& target_info() const noexcept { return ack_; }
  const LinkTiming& timing() const noexcept { return timing_; }
  const link::DecoderCounts& link_counts() const noexcept;
  pid_t qemu_pid() const noexcept { return pid_; }
  const std::string& socket_path() const noexcept { return socket_path_; }
  // QEMU's exit status once it has exited (-1 before; 128 + signal when killed).
  int qemu_status() const noexcept { return status_; }

 private:
  struct Frame {
    std::uint8_t type = 0;
    std::vector<std::uint8_t> payload;
    link::FrameView view() const noexcept;
  };

  void launch();
  void connect_socket(double deadline);
  void send(std::size_t n);
  Frame receive(double deadline, const char* waiting_for);
  Frame expect(proto::MessageType type, double deadline, const char* waiting_for);
  [[noreturn]] void fail(const std::string& message);
  std::string qemu_state();
  void shutdown();
  double now() const;

  SitlOptions options_;
  std::string socket_path_;
  pid_t pid_ = -1;
  int status_ = -1;
  int fd_ = -1;
  proto::Hello hello_{};
  proto::HelloAck ack_{};
  link::FrameSender sender_{proto::kVersion};
  std::unique_ptr<proto::Decoder> decoder_;
  std::vector<std::uint8_t> tx_;
  std::vector<Frame> ready_;  // frames decoded but not yet taken
  std::uint32_t transitions_sent_ = 0, transitions_done_ = 0;
  LinkTiming timing_{};
  int expected_refusals_ = 0;
  std::vector<std::string> refusals_;
  bool running_ = false;
};

}  // namespace ccge::host::sitl
