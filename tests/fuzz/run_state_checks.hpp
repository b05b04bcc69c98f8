// What a decoded run state must satisfy (platform/host/src/checkpoint.hpp, the run state),
// shared by fuzz_run_state and fuzz_checkpoint: the documented invariants, and the round trip
// through encode_run.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "checkpoint.hpp"
#include "fuzz_common.hpp"
#include "run_settings.hpp"

namespace ccge::fuzz {

inline int eval_row_columns() {
  host::train::EvalRow r;
  int n = 0;
  for_each_field(r, [&n](const char*, const auto&) { ++n; });
  return n;
}

// Whether a run state's bytes are in the layout encode_run writes for what they hold (the
// current version for its bootstrapped-oracle flag, every settings field, every column): then
// encode_run must give back exactly these bytes.
inline bool run_state_is_canonical(const std::uint8_t* in, std::size_t size,
                                   const host::train::RunSettings& s) {
  if (size < 8) return false;
  const std::uint32_t version = get_u32(in);
  if (version != (s.bootstrap_oracle ? host::train::kRunStateVersion : 3u)) return false;
  if (get_u32(in + 4) != static_cast<std::uint32_t>(field_count<host::train::RunSettings>()))
    return false;
  const std::size_t columns_at = 8 + fields_bytes<host::train::RunSettings>() + 44 + 4;
  return size >= columns_at + 4 &&
         get_u32(in + columns_at) == static_cast<std::uint32_t>(eval_row_columns());
}

// Version 1 holds no best-policy record: it decodes with best_tracked_from_step -1, which the
// resuming session replaces by the checkpoint's step (training_run.cpp) before it writes one.
inline host::train::RunState completed_run(const host::train::RunState& st) {
  host::train::RunState c = st;
  if (c.best_tracked_from_step < 0) c.best_tracked_from_step = 0;
  return c;
}

// A run state that decoded: its invariants, and encode_run's round trip (exact for the
// canonical layout; otherwise to a form that decodes to the same and re-encodes to itself).
inline void check_decoded_run(const char* target, const std::uint8_t* in, std::size_t size,
                              const host::train::RunSettings& s, const host::train::RunState& st) {
  using namespace host::train;
  if (first_invalid_field(s) != nullptr) fail(target, "a decoded run holds an invalid setting");
  if (st.next_eval_step < 1 || st.next_checkpoint_step < 0 || st.sessions < 1)
    fail(target, "a decoded run holds an invalid schedule");
  for (std::size_t i = 1; i < st.rows.size(); ++i)
    if (st.rows[i].step <= st.rows[i - 1].step) fail(target, "decoded rows are out of order");
  const auto names_row = [&st](std::int64_t step) {
    return std::any_of(st.rows.begin(), st.rows.end(), [step](const EvalRow& r) {
      return static_cast<std::int64_t>(r.step) == step;
    });
  };
  if ((st.best_step >= 0) == st.best_policy.empty())
    fail(target, "a decoded best-policy record has a step without bytes or the reverse");
  if (st.best_step >= 0 && (st.best_step < st.best_tracked_from_step || !names_row(st.best_step)))
    fail(target, "a decoded best policy names no evaluation it holds");
  if ((st.oracle_step >= 0) == st.oracle_policy.empty())
    fail(target, "a decoded oracle record has a step without bytes or the reverse");
  if (st.oracle_step >= 0 && (!s.bootstrap_oracle || !names_row(st.oracle_step)))
    fail(target, "a decoded oracle policy names no evaluation it holds");

  const bool version_1 = size >= 4 && get_u32(in) == 1;
  if ((st.best_tracked_from_step < 0) != version_1 || (version_1 && st.best_step != -1))
    fail(target, "a decoded run's best-policy record does not fit its version");

  const std::vector<std::uint8_t> encoded = encode_run(s, completed_run(st));
  if (run_state_is_canonical(in, size, s)) {
    if (!same_bytes(encoded, in, size))
      fail(target, "a run state in the current layout does not re-encode to the same bytes");
    return;
  }
  RunSettings s2;
  RunState st2;
  if (!decode_run(encoded.data(), encoded.size(), s2, st2).empty())
    fail(target, "the re-encoding of a decoded run state does not decode");
  if (encode_run(s2, st2) != encoded)
    fail(target, "the re-encoding of a decoded run state does not re-encode to itself");
}

}  // namespace ccge::fuzz
