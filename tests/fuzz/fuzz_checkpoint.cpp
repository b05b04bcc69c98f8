// Fuzz target for the checkpoint container (parse_checkpoint, platform/host/src/checkpoint.cpp:
// checkpoint.bin as `ccge train --resume`, `ccge export` and `ccge eval` read it). The parser
// is not templated: this is the tool's own code, at the tool's sizes; the regression run also
// feeds it a real checkpoint of the tool (tests/data/checkpoint-format-1/checkpoint.bin).
//
// Contracts checked, for the input as it is and with its CRC recomputed:
//   - a file whose CRC-32 (independently computed) does not fit is never accepted;
//   - an accepted file's view points into the file exactly where checkpoint_layout puts the
//     blobs, the descriptor and the run state agree, and the run state satisfies
//     fuzz_run_state's contracts;
//   - an accepted file is the file ccge writes for what it holds: rebuilt from the view
//     (write_checkpoint_frame, the blobs, encode_run, seal_checkpoint) it is byte for byte the
//     input when its run state is in the current layout, and otherwise a file that parses to
//     the same run state.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "checkpoint.hpp"
#include "fuzz_common.hpp"
#include "run_state_checks.hpp"

namespace {

using namespace ccge;
using namespace ccge::host::train;
constexpr const char* kName = "fuzz_checkpoint";

std::vector<std::uint8_t> rebuild(const CheckpointView& v, const std::vector<std::uint8_t>& run) {
  const CheckpointLayout l = checkpoint_layout(v.learner_size, v.loop_size, run.size());
  std::vector<std::uint8_t> out(l.total);
  write_checkpoint_frame(out.data(), l, v.descriptor);
  if (v.learner_size > 0) std::memcpy(out.data() + l.learner_offset, v.learner, v.learner_size);
  if (v.loop_size > 0) std::memcpy(out.data() + l.loop_offset, v.loop, v.loop_size);
  if (!run.empty()) std::memcpy(out.data() + l.run_offset, run.data(), run.size());
  seal_checkpoint(out.data(), l);
  return out;
}

void check(const std::vector<std::uint8_t>& file) {
  CheckpointView v;
  if (!parse_checkpoint(file, v).empty()) return;
  const std::size_t size = file.size();
  const std::uint8_t* data = file.data();
  if (size < 4 || fuzz::bitwise_crc32(data, size - 4) != fuzz::get_u32(data + size - 4))
    fuzz::fail(kName, "a checkpoint whose CRC does not fit was accepted");

  const CheckpointLayout frame = checkpoint_layout(0, 0, 0);
  if (size < frame.total + v.learner_size + v.loop_size)
    fuzz::fail(kName, "an accepted checkpoint's blobs are longer than the file");
  const std::size_t run_size = size - frame.total - v.learner_size - v.loop_size;
  const CheckpointLayout l = checkpoint_layout(v.learner_size, v.loop_size, run_size);
  if (l.total != size || v.learner != data + l.learner_offset || v.loop != data + l.loop_offset)
    fuzz::fail(kName, "an accepted checkpoint's view is not where its layout puts the blobs");
  const Descriptor& d = v.descriptor;
  const RunSettings& s = v.settings;
  if (s.task != d.task || s.algo != d.algo || s.hidden != static_cast<std::int32_t>(d.hidden) ||
      s.batch != static_cast<std::int32_t>(d.batch) || s.replay_in_checkpoint != d.with_replay ||
      v.state.episodes_logged != d.episodes)
    fuzz::fail(kName, "an accepted checkpoint's descriptor and run state disagree");
  const std::uint8_t* run = data + l.run_offset;
  fuzz::check_decoded_run(kName, run, run_size, s, v.state);

  const std::vector<std::uint8_t> run_bytes = encode_run(s, fuzz::completed_run(v.state));
  const std::vector<std::uint8_t> rebuilt = rebuild(v, run_bytes);
  if (fuzz::run_state_is_canonical(run, run_size, s)) {
    if (rebuilt != file) fuzz::fail(kName, "an accepted checkpoint does not rebuild to its bytes");
    return;
  }
  CheckpointView again;
  if (!parse_checkpoint(rebuilt, again).empty() ||
      encode_run(again.settings, again.state) != run_bytes)
    fuzz::fail(kName, "the rebuilt form of an accepted checkpoint does not parse to the same run");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> file = fuzz::bytes_of(data, size);
  check(file);
  if (size >= 4) {
    fuzz::put_u32(file.data() + size - 4, fuzz::bitwise_crc32(file.data(), size - 4));
    check(file);
  }
  return 0;
}
