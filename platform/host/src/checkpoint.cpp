#include "checkpoint.hpp"

#include <algorithm>
#include <cstring>
#include <type_traits>

#include "ccge/bytes.hpp"
#include "ccge/crc32.hpp"
#include "ccge/fields.hpp"

namespace ccge::host::train {

namespace {

// Versions 1 and 2 stored this many settings fields and row columns, without counts.
constexpr int kSettingsFieldsV2 = 15;
constexpr int kRowColumnsV2 = 28;

constexpr int row_columns() {
  EvalRow r;
  int n = 0;
  for_each_field(r, [&n](const char*, const auto&) { ++n; });
  return n;
}
constexpr int kRowColumns = row_columns();
static_assert(kRowColumns >= kRowColumnsV2, "eval.csv columns are only appended");
static_assert(field_count<RunSettings>() >= kSettingsFieldsV2, "settings are only appended");

// Every EvalRow field is 8 bytes (u64 or double), so a row of c columns is 8 c bytes.
template <typename Row, typename F>
void for_each_value(Row& row, F&& f) {
  for_each_field(row, [&](const char*, auto& v) {
    static_assert(sizeof(v) == 8, "eval rows hold 8-byte values");
    f(v);
  });
}

// Where the run is, in file order.
template <typename St, typename F>
void for_each_position(St& st, F&& f) {
  f(st.next_eval_step);
  f(st.next_checkpoint_step);
  f(st.episodes_logged);
  f(st.train_time_s);
  f(st.wall_time_s);
  f(st.sessions);
}

constexpr std::size_t kPositionBytes = 8 + 8 + 8 + 8 + 8 + 4;

}  // namespace

std::vector<std::uint8_t> encode_run(const RunSettings& settings, const RunState& state) {
  // Version 4 only where its record is needed: a run without --bootstrap-oracle keeps the
  // version-3 layout.
  const bool oracle_record = settings.bootstrap_oracle;
  const std::size_t size = 4 + 4 + fields_bytes<RunSettings>() + kPositionBytes + 4 + 4 +
                           state.rows.size() * kRowColumns * 8 + 8 + 8 + 4 +
                           state.best_policy.size() +
                           (oracle_record ? 8 + 4 + state.oracle_policy.size() : 0);
  std::vector<std::uint8_t> out(size);
  ByteWriter w(out.data(), out.size());
  w.put(oracle_record ? kRunStateVersion : std::uint32_t{3});
  w.put(static_cast<std::uint32_t>(field_count<RunSettings>()));
  put_fields(w, settings);
  for_each_position(state, [&w](const auto& v) { w.put(v); });
  w.put(static_cast<std::uint32_t>(state.rows.size()));
  w.put(static_cast<std::uint32_t>(kRowColumns));
  for (const EvalRow& row : state.rows) for_each_value(row, [&w](const auto& v) { w.put(v); });
  w.put(state.best_tracked_from_step);
  w.put(state.best_step);
  w.put(static_cast<std::uint32_t>(state.best_policy.size()));
  if (!state.best_policy.empty()) w.put_bytes(state.best_policy.data(), state.best_policy.size());
  if (oracle_record) {
    w.put(state.oracle_step);
    w.put(static_cast<std::uint32_t>(state.oracle_policy.size()));
    if (!state.oracle_policy.empty())
      w.put_bytes(state.oracle_policy.data(), state.oracle_policy.size());
  }
  return out;
}

std::string decode_run(const std::uint8_t* data, std::size_t size, RunSettings& s, RunState& st) {
  ByteReader r(data, size);
  std::uint32_t version = 0;
  if (!r.get(version)) return "run state truncated";
  if (version < 1 || version > kRunStateVersion)
    return "run state version " + std::to_string(version) + " (this ccge reads 1 to " +
           std::to_string(kRunStateVersion) + ")";
  std::uint32_t settings_fields = kSettingsFieldsV2;
  if (version >= 3 && !r.get(settings_fields)) return "run state truncated";
  if (settings_fields < kSettingsFieldsV2 ||
      settings_fields > static_cast<std::uint32_t>(field_count<RunSettings>()))
    return "run state holds " + std::to_string(settings_fields) +
           " settings (a newer ccge's run?); this ccge knows " +
           std::to_string(field_count<RunSettings>());
  s = RunSettings{};
  st = RunState{};
  bool ok = get_fields(r, s, static_cast<int>(settings_fields));
  for_each_position(st, [&](auto& v) { ok = ok && r.get(v); });
  std::uint32_t rows = 0, columns = kRowColumnsV2;
  if (!ok || !r.get(rows)) return "run state truncated or malformed";
  if (version >= 3 && !r.get(columns)) return "run state truncated";
  if (columns < kRowColumnsV2 || columns > static_cast<std::uint32_t>(kRowColumns))
    return "run state rows have " + std::to_string(columns) + " columns; this ccge knows " +
           std::to_string(kRowColumns);
  if (const char* bad = first_invalid_field(s))
    return std::string("run state holds an invalid ") + bad;
  if (st.next_eval_step < 1 || st.next_checkpoint_step < 0 || st.sessions < 1)
    return "run state holds an invalid schedule";
  const std::size_t row_bytes = static_cast<std::size_t>(rows) * columns * 8;
  if (version == 1 ? r.remaining() != row_bytes : r.remaining() < row_bytes + 8 + 8 + 4)
    return "run state length does not match its " + std::to_string(rows) + " evaluation rows";
  st.rows.assign(rows, EvalRow{});
  for (EvalRow& row : st.rows) {
    std::uint32_t c = 0;
    for_each_value(row, [&](auto& v) {
      if (c++ < columns) r.get(v);
    });
  }
  for (std::size_t i = 1; i < st.rows.size(); ++i)
    if (st.rows[i].step <= st.rows[i - 1].step) return "run state rows are out of order";
  if (version == 1) {  // before best-policy tracking: the caller starts it at the resume
    st.best_tracked_from_step = -1;
    st.best_step = -1;
    return {};
  }
  std::uint32_t best_bytes = 0;
  r.get(st.best_tracked_from_step);
  r.get(st.best_step);
  r.get(best_bytes);
  if (version < 4 ? r.remaining() != best_bytes : r.remaining() < std::size_t{best_bytes} + 8 + 4)
    return "run state length does not match its best policy";
  if (st.best_tracked_from_step < 0 || (st.best_step < 0) != (best_bytes == 0))
    return "run state holds an invalid best policy record";
  if (st.best_step >= 0) {
    // The best policy's step is one of the evaluations considered.
    const bool names_a_row = st.best_step >= st.best_tracked_from_step &&
                             std::any_of(st.rows.begin(), st.rows.end(), [&](const EvalRow& row) {
                               return static_cast<std::int64_t>(row.step) == st.best_step;
                             });
    if (!names_a_row) return "run state's best policy names no evaluation it holds";
    st.best_policy.resize(best_bytes);
    r.get_bytes(st.best_policy.data(), best_bytes);
  }
  if (version < 4) return {};  // before the bootstrapped oracle: the task's oracle acts
  std::uint32_t oracle_bytes = 0;
  r.get(st.oracle_step);
  r.get(oracle_bytes);
  if (r.remaining() != oracle_bytes) return "run state length does not match its oracle policy";
  if ((st.oracle_step < 0) != (oracle_bytes == 0) || !s.bootstrap_oracle)
    return "run state holds an invalid bootstrapped-oracle record";
  if (st.oracle_step >= 0) {
    const bool names_a_row = std::any_of(st.rows.begin(), st.rows.end(), [&](const EvalRow& row) {
      return static_cast<std::int64_t>(row.step) == st.oracle_step;
    });
    if (!names_a_row) return "run state's oracle policy names no evaluation it holds";
    st.oracle_policy.resize(oracle_bytes);
    r.get_bytes(st.oracle_policy.data(), oracle_bytes);
  }
  return {};
}

CheckpointLayout checkpoint_layout(std::size_t learner_bytes, std::size_t loop_bytes,
                                   std::size_t run_bytes) noexcept {
  CheckpointLayout l;
  l.learner_offset = 8 + 4 + 4 + kDescriptorBytes + 8;
  l.loop_offset = l.learner_offset + learner_bytes + 8;
  l.run_offset = l.loop_offset + loop_bytes + 8;
  l.crc_offset = l.run_offset + run_bytes;
  l.total = l.crc_offset + 4;
  return l;
}

void write_checkpoint_frame(std::uint8_t* out, const CheckpointLayout& l,
                            const Descriptor& d) noexcept {
  ByteWriter w(out, l.learner_offset);
  w.put_bytes(kCheckpointMagic, 8);
  w.put(kCheckpointVersion);
  w.put(static_cast<std::uint32_t>(kDescriptorBytes));
  w.put(static_cast<std::uint8_t>(d.task));
  w.put(static_cast<std::uint8_t>(d.algo));
  w.put(static_cast<std::uint8_t>(d.oracle_use));
  w.put(static_cast<std::uint8_t>(d.uncertainty));
  for (std::uint32_t v : {d.obs, d.act, d.hidden, d.batch, d.critics, d.replay_capacity}) w.put(v);
  w.put(static_cast<std::uint32_t>(d.with_replay ? 1 : 0));
  w.put(d.env_steps);
  w.put(d.episodes);
  w.put(static_cast<std::uint64_t>(l.loop_offset - 8 - l.learner_offset));
  auto put_len = [out](std::size_t at, std::uint64_t n) { std::memcpy(out + at, &n, sizeof n); };
  put_len(l.loop_offset - 8, l.run_offset - 8 - l.loop_offset);
  put_len(l.run_offset - 8, l.crc_offset - l.run_offset);
}

void seal_checkpoint(std::uint8_t* out, const CheckpointLayout& l) noexcept {
  const std::uint32_t crc = crc32(out, l.crc_offset);
  std::memcpy(out + l.crc_offset, &crc, sizeof crc);
}

std::string parse_checkpoint(const std::vector<std::uint8_t>& file, CheckpointView& v) {
  const std::size_t size = file.size();
  const std::uint8_t* data = file.data();
  constexpr std::size_t kMin = 8 + 4 + 4 + kDescriptorBytes + 3 * 8 + 4;
  if (size < 8 || std::memcmp(data, kCheckpointMagic, 8) != 0)
    return "not a ccge checkpoint (bad magic)";
  if (size < kMin) return "truncated (" + std::to_string(size) + " bytes)";
  ByteReader r(data, size - 4);
  char magic[8];
  std::uint32_t version = 0, desc_bytes = 0;
  r.get_bytes(magic, 8);
  r.get(version);
  if (version != kCheckpointVersion)
    return "checkpoint format version " + std::to_string(version) + " (this ccge reads " +
           std::to_string(kCheckpointVersion) + ")";
  r.get(desc_bytes);
  if (desc_bytes != kDescriptorBytes) return "descriptor length differs (corrupt)";

  Descriptor& d = v.descriptor;
  std::uint8_t b[4];
  r.get_bytes(b, 4);
  if (b[0] > 2 || b[1] > 3 || b[2] > 3 || b[3] > 2) return "descriptor holds unknown values";
  d.task = static_cast<TaskId>(b[0]);
  d.algo = static_cast<Algo>(b[1]);
  d.oracle_use = static_cast<rl::OracleUse>(b[2]);
  d.uncertainty = static_cast<rl::Uncertainty>(b[3]);
  for (std::uint32_t* p : {&d.obs, &d.act, &d.hidden, &d.batch, &d.critics, &d.replay_capacity})
    r.get(*p);
  std::uint32_t with_replay = 0;
  r.get(with_replay);
  if (with_replay > 1) return "descriptor holds unknown values";
  d.with_replay = with_replay != 0;
  r.get(d.env_steps);
  r.get(d.episodes);
  // Only CCGE's learner uses the oracle (the baselines' roll-ins are the loop's).
  if ((d.algo == Algo::Ccge) != (d.oracle_use != rl::OracleUse::Off))
    return "descriptor is inconsistent (algorithm and oracle use)";

  // Three length-prefixed blobs that exactly fill the file before the CRC.
  std::uint64_t lengths[3] = {};
  std::size_t offsets[3] = {};
  std::size_t at = r.offset();
  const std::size_t end = size - 4;
  for (int i = 0; i < 3; ++i) {
    if (end - at < 8) return "truncated (a blob length is missing)";
    std::memcpy(&lengths[i], data + at, 8);
    at += 8;
    if (lengths[i] > end - at)
      return "truncated or corrupt (a blob length runs past the end of the file)";
    offsets[i] = at;
    at += static_cast<std::size_t>(lengths[i]);
  }
  if (at != end) return "length differs from what its blobs declare (corrupt)";

  std::uint32_t stored_crc = 0;
  std::memcpy(&stored_crc, data + size - 4, 4);
  if (crc32(data, size - 4) != stored_crc) return "corrupt (CRC-32 mismatch)";

  v.learner = data + offsets[0];
  v.learner_size = static_cast<std::size_t>(lengths[0]);
  v.loop = data + offsets[1];
  v.loop_size = static_cast<std::size_t>(lengths[1]);
  if (std::string e =
          decode_run(data + offsets[2], static_cast<std::size_t>(lengths[2]), v.settings, v.state);
      !e.empty())
    return e;
  const RunSettings& s = v.settings;
  if (s.task != d.task || s.algo != d.algo || s.hidden != static_cast<std::int32_t>(d.hidden) ||
      s.batch != static_cast<std::int32_t>(d.batch) || s.replay_in_checkpoint != d.with_replay)
    return "descriptor and run state disagree (corrupt)";
  if (v.state.episodes_logged != d.episodes)
    return "run state and descriptor disagree on the episode count (corrupt)";
  return {};
}

}  // namespace ccge::host::train
