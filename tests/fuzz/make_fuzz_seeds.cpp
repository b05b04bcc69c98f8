// Writes the fuzz targets' seed corpora: make_fuzz_seeds OUT_DIR writes OUT_DIR/<target>/*
// for every target but frame_decoder (whose seeds come with its own target). The committed
// corpora under tests/fuzz/corpus/ are this program's output (the ctest fuzz_seeds_current
// compares them); regenerate them with `cmake --build build/fuzz --target fuzz_seeds` after a
// format changes, so that the seeds stay valid blobs and the fuzzers start deep.
//
// Per target a few valid blobs (ok-*: every version a loader reads) and a few broken ones
// (bad-*: each refused by one specific check). Every ok-* is loaded here before it is written.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ccge/crc32.hpp"
#include "ccge/nn/serialize.hpp"
#include "ccge/rl/guard_file.hpp"
#include "checkpoint.hpp"
#include "fuzz_sizes.hpp"
#include "run_files.hpp"
#include "run_settings.hpp"

namespace {

using namespace ccge;
using namespace ccge::host::train;
using fuzz::SmallLearner;
using fuzz::SmallLoop;
using fuzz::SmallNet;
using fuzz::SmallPolicy;
using Bytes = std::vector<std::uint8_t>;

std::filesystem::path g_out;

void require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "make_fuzz_seeds: %s\n", what);
    std::exit(1);
  }
}

void write(const char* target, const char* name, const Bytes& b) {
  const std::filesystem::path dir = g_out / target;
  std::filesystem::create_directories(dir);
  std::ofstream f(dir / name, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  require(f.good(), "cannot write a seed");
}
void write(const char* target, const char* name, const std::string& s) {
  write(target, name, Bytes(s.begin(), s.end()));
}

void put_u32(Bytes& b, std::size_t at, std::uint32_t v) { std::memcpy(b.data() + at, &v, 4); }
Bytes prefix(const Bytes& b, std::size_t n) { return Bytes(b.begin(), b.begin() + n); }

template <typename N>
Bytes net_blob(std::uint64_t seed) {
  N net;
  Rng rng(seed);
  net.init(rng);
  Bytes b(nn::serialized_size<N>());
  require(nn::save(net, b.data(), b.size()) == b.size(), "a network does not save");
  return b;
}

// --- network -------------------------------------------------------------------------------
void network() {
  const Bytes ok = net_blob<SmallNet>(1);
  SmallNet check;
  require(nn::load(check, ok.data(), ok.size()) == nn::LoadError::Ok, "network seed refused");
  write("network", "ok-3-16-16-2.bin", ok);
  write("network", "ok-3-16-16-2-double.bin", net_blob<nn::Mlp<double, 3, 16, 16, 2, nn::ReLU>>(2));
  write("network", "bad-shape-3-8-2.bin", net_blob<nn::Mlp<float, 3, 8, 2, nn::ReLU>>(3));
  write("network", "bad-output-tanh.bin",
        net_blob<nn::Mlp<float, 3, 16, 16, 2, nn::ReLU, nn::Tanh>>(4));
  // A NaN parameter under correct checksums.
  Bytes nan = ok;
  const std::size_t header = nn::detail::net_header_size(SmallNet::kLayers);
  const float q = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(nan.data() + header + 40, &q, 4);
  put_u32(nan, header - 8, crc32(nan.data() + header, nan.size() - header));
  put_u32(nan, header - 4, crc32(nan.data(), header - 4));
  write("network", "bad-nonfinite.bin", nan);
  write("network", "bad-truncated.bin", prefix(ok, 300));
}

// --- learner -------------------------------------------------------------------------------
// A learner after two updates on a fixed batch (its optimizers hold moments).
void trained(SmallLearner& l, std::uint64_t seed, rl::OracleUse oracle) {
  l.reset(fuzz::small_learner_config(seed, oracle));
  SmallLearner::Sample batch;
  Rng rng(seed + 100);
  for (int j = 0; j < SmallLearner::kBatch; ++j) {
    for (int i = 0; i < SmallLearner::kObs; ++i) {
      batch.observation(i, j) = rng.uniform(-1.0f, 1.0f);
      batch.next_observation(i, j) = rng.uniform(-1.0f, 1.0f);
    }
    batch.action(0, j) = rng.uniform(-1.0f, 1.0f);
    batch.oracle_action(0, j) = rng.uniform(-1.0f, 1.0f);
    batch.reward(0, j) = rng.uniform(-1.0f, 1.0f);
    batch.terminated(0, j) = j % 4 == 0 ? 1.0f : 0.0f;
    batch.truncated(0, j) = 0.0f;
  }
  fuzz::learner_update(l, batch);
  fuzz::learner_update(l, batch);
}

Bytes learner_blob(const SmallLearner& l) {
  Bytes b(SmallLearner::kStateBytes);
  require(l.save(b.data(), b.size()) == b.size(), "a learner does not save");
  return b;
}

// The same state in an older layout: version 1 (no field count, 17 fields) or version 2
// storing only the first `fields` configuration fields.
Bytes older_learner(const Bytes& v2, std::uint32_t version, int fields) {
  using L = SmallLearner;
  Bytes out(v2.begin(), v2.begin() + 8);
  const std::uint32_t v = version;
  out.insert(out.end(), reinterpret_cast<const std::uint8_t*>(&v),
             reinterpret_cast<const std::uint8_t*>(&v) + 4);
  out.insert(out.end(), v2.begin() + 12, v2.begin() + 36);  // shape words
  if (version >= 2) {
    const std::uint32_t n = static_cast<std::uint32_t>(fields);
    out.insert(out.end(), reinterpret_cast<const std::uint8_t*>(&n),
               reinterpret_cast<const std::uint8_t*>(&n) + 4);
  }
  const std::size_t body = L::kStateBodyBytes + fields_bytes<rl::LearnerConfig>(fields);
  out.insert(out.end(), v2.begin() + L::kHeaderBytes, v2.begin() + L::kHeaderBytes + body);
  out.resize(out.size() + 4);
  put_u32(out, out.size() - 4, crc32(out.data(), out.size() - 4));
  return out;
}

void learner() {
  static SmallLearner l, check;
  trained(l, 7, rl::OracleUse::Both);
  const Bytes v2 = learner_blob(l);
  const Bytes v1 = older_learner(v2, 1, SmallLearner::kConfigFieldsV1);
  const Bytes v2_few = older_learner(v2, 2, SmallLearner::kConfigFieldsV1);
  for (const Bytes* b : {&v2, &v1, &v2_few})
    require(check.load(b->data(), b->size()) == SmallLearner::LoadError::Ok,
            "learner seed refused");
  write("learner", "ok-v2.bin", v2);
  write("learner", "ok-v1.bin", v1);
  write("learner", "ok-v2-17-fields.bin", v2_few);
  write("learner", "bad-truncated.bin", prefix(v2, 600));
  using Other = rl::Learner<float, 3, 1, 8, 4>;
  static Other other;
  Bytes o(Other::kStateBytes);
  require(other.save(o.data(), o.size()) == o.size(), "a learner does not save");
  write("learner", "bad-shape-hidden-8.bin", prefix(o, 600));
}

// --- training loop -------------------------------------------------------------------------
Bytes loop_blob(rl::ReplayPolicy policy, int episodes, bool with_replay) {
  static SmallLearner l;
  l.reset(fuzz::small_learner_config(1, rl::OracleUse::Off));
  fuzz::CountingTask task;
  rl::NoOracle<1> oracle;
  static SmallLoop* loop = nullptr;
  delete loop;
  loop =
      new SmallLoop(task, oracle, l, fuzz::small_training_config(), fuzz::small_schedule(policy));
  while (loop->episodes() < static_cast<std::uint64_t>(episodes)) fuzz::loop_step(*loop);
  Bytes b(SmallLoop::state_bytes(with_replay));
  require(loop->save(b.data(), b.size(), with_replay) == b.size(), "a loop does not save");
  require(loop->load(b.data(), b.size()), "loop seed refused");
  return b;
}

void training_loop() {
  const Bytes ring = loop_blob(rl::ReplayPolicy::Ring, 2, true);  // 10 of 16 slots
  write("training_loop", "ok-ring-partial.bin", ring);
  write("training_loop", "ok-reservoir-full.bin", loop_blob(rl::ReplayPolicy::Reservoir, 6, true));
  write("training_loop", "ok-without-replay.bin", loop_blob(rl::ReplayPolicy::Ring, 3, false));
  write("training_loop", "bad-truncated.bin", prefix(ring, ring.size() - 1));
  Bytes counters = ring;
  put_u32(counters, 8 + 4 * 8 + sizeof(Rng::State) + 4, 17);  // size above the capacity
  write("training_loop", "bad-size-above-capacity.bin", counters);
}

// --- guard file ----------------------------------------------------------------------------
template <typename P>
Bytes guard_blob(std::uint64_t seed, rl::Uncertainty u) {
  static P p;
  Rng rng(seed);
  p.actor().init(rng);
  for (int c = 0; c < P::kCritics; ++c) {
    p.critic(c).init(rng);
    p.set_offset(c, 100.0f * rng.uniform());
  }
  rl::GuardFileInfo info;
  info.task = 1;
  info.uncertainty = u;
  info.training_lambda = 0.03f;
  info.training_q_epsilon = 2e-3f;
  Bytes b(rl::guard_file_size<P>());
  require(rl::save_guard_file(p, info, b.data(), b.size()) == b.size(), "a guard does not save");
  return b;
}

void guard_file() {
  const Bytes ok = guard_blob<SmallPolicy>(1, rl::Uncertainty::Explicit);
  require(rl::check_guard_file<SmallPolicy>(ok.data(), ok.size()) == rl::GuardFileError::Ok,
          "guard seed refused");
  write("guard_file", "ok-explicit.bin", ok);
  write("guard_file", "ok-implicit.bin", guard_blob<SmallPolicy>(2, rl::Uncertainty::Implicit));
  write("guard_file", "bad-shape-hidden-8.bin",
        guard_blob<rl::RolloutPolicy<float, 3, 1, 8, 2>>(3, rl::Uncertainty::Explicit));
  Bytes inf = ok;
  constexpr std::size_t h = rl::kGuardHeaderBytes;
  const float v = std::numeric_limits<float>::infinity();
  std::memcpy(inf.data() + inf.size() - 4, &v, 4);  // the last critic's offset
  put_u32(inf, h - 8, crc32(inf.data() + h, inf.size() - h));
  put_u32(inf, h - 4, crc32(inf.data(), h - 4));
  write("guard_file", "bad-nonfinite-offset.bin", inf);
}

// --- run state -----------------------------------------------------------------------------
EvalRow row(std::uint64_t step, double ret) {
  EvalRow r;
  r.step = step;
  r.episodes = step / 200;
  r.mean_return = ret;
  r.mean_length = 200;
  r.alpha = 0.5;
  r.updates = step;
  r.decisions = step;
  r.steps_per_second = 1000;
  r.train_time_s = static_cast<double>(step) / 1000.0;
  r.wall_time_s = static_cast<double>(step) / 900.0;
  return r;
}

void sample_run(RunSettings& s, RunState& st, bool bootstrap) {
  s = RunSettings{};
  s.task = bootstrap ? TaskId::Hover : TaskId::Pendulum;
  s.algo = bootstrap ? Algo::Ccge : Algo::Sac;
  s.hidden = 16;
  s.batch = 8;
  s.total_steps = 3000;
  s.eval_every = 1000;
  s.eval_episodes = 2;
  s.checkpoint_every = 1000;
  s.bootstrap_oracle = bootstrap;
  st = RunState{};
  st.next_eval_step = 3000;
  st.next_checkpoint_step = 3000;
  st.episodes_logged = 10;
  st.train_time_s = 2.0;
  st.wall_time_s = 2.5;
  st.rows = {row(1000, -900.5), row(2000, -400.25)};
  st.best_tracked_from_step = 0;
  st.best_step = 2000;
  st.best_policy = net_blob<SmallNet>(11);
  if (bootstrap) {
    st.oracle_step = 2000;
    st.oracle_policy = net_blob<SmallNet>(12);
  }
}

// The layouts of versions 1 and 2: the first 15 settings fields and 28 columns, no counts;
// version 1 ends after the rows.
Bytes old_run_state(const RunSettings& s, const RunState& st, std::uint32_t version) {
  Bytes head(4 + fields_bytes<RunSettings>());
  ByteWriter w(head.data(), head.size());
  w.put(version);
  put_fields(w, s);
  head.resize(4 + fields_bytes<RunSettings>(15));  // the first 15 fields
  Bytes out(1 << 16);
  ByteWriter rest(out.data(), out.size());
  rest.put(st.next_eval_step);
  rest.put(st.next_checkpoint_step);
  rest.put(st.episodes_logged);
  rest.put(st.train_time_s);
  rest.put(st.wall_time_s);
  rest.put(st.sessions);
  rest.put(static_cast<std::uint32_t>(st.rows.size()));
  for (const EvalRow& r : st.rows) {
    int c = 0;
    for_each_field(r, [&](const char*, const auto& v) {
      if (c++ < 28) rest.put(v);
    });
  }
  if (version >= 2) {
    rest.put(st.best_tracked_from_step);
    rest.put(st.best_step);
    rest.put(static_cast<std::uint32_t>(st.best_policy.size()));
    rest.put_bytes(st.best_policy.data(), st.best_policy.size());
  }
  require(!rest.overflow(), "an old run state overflows");
  head.insert(head.end(), out.begin(), out.begin() + static_cast<std::ptrdiff_t>(rest.size()));
  return head;
}

void run_state() {
  RunSettings s, s2;
  RunState st, st2;
  sample_run(s, st, false);
  const Bytes v3 = encode_run(s, st);
  sample_run(s, st, true);
  const Bytes v4 = encode_run(s, st);
  sample_run(s, st, false);
  const Bytes v2 = old_run_state(s, st, 2);
  RunState no_best = st;
  no_best.best_step = -1;
  no_best.best_policy.clear();
  const Bytes v1 = old_run_state(s, no_best, 1);
  for (const Bytes* b : {&v3, &v4, &v2, &v1})
    require(decode_run(b->data(), b->size(), s2, st2).empty(), "run state seed refused");
  write("run_state", "ok-v3.bin", v3);
  write("run_state", "ok-v4-bootstrap-oracle.bin", v4);
  write("run_state", "ok-v2.bin", v2);
  write("run_state", "ok-v1.bin", v1);
  RunState unordered = st;
  std::swap(unordered.rows[0], unordered.rows[1]);
  write("run_state", "bad-rows-out-of-order.bin", encode_run(s, unordered));
  RunState stray = st;
  stray.best_step = 1500;
  write("run_state", "bad-best-names-no-row.bin", encode_run(s, stray));
  write("run_state", "bad-truncated.bin", prefix(v3, v3.size() - 7));
}

// --- checkpoint ----------------------------------------------------------------------------
Bytes checkpoint(const Descriptor& d, const Bytes& learner, const Bytes& loop, const Bytes& run) {
  const CheckpointLayout l = checkpoint_layout(learner.size(), loop.size(), run.size());
  Bytes out(l.total);
  write_checkpoint_frame(out.data(), l, d);
  std::memcpy(out.data() + l.learner_offset, learner.data(), learner.size());
  std::memcpy(out.data() + l.loop_offset, loop.data(), loop.size());
  std::memcpy(out.data() + l.run_offset, run.data(), run.size());
  seal_checkpoint(out.data(), l);
  return out;
}

Descriptor descriptor_of(const RunSettings& s, const RunState& st) {
  Descriptor d;
  d.task = s.task;
  d.algo = s.algo;
  d.oracle_use = s.algo == Algo::Ccge ? rl::OracleUse::Both : rl::OracleUse::Off;
  d.obs = 3;
  d.act = 1;
  d.hidden = static_cast<std::uint32_t>(s.hidden);
  d.batch = static_cast<std::uint32_t>(s.batch);
  d.critics = 2;
  d.replay_capacity = fuzz::kSmallCapacity;
  d.with_replay = s.replay_in_checkpoint;
  d.env_steps = 3000;
  d.episodes = st.episodes_logged;
  return d;
}

void checkpoints() {
  RunSettings s;
  RunState st;
  CheckpointView view;
  // A whole small run: the learner's and the loop's real states.
  static SmallLearner l;
  trained(l, 8, rl::OracleUse::Off);
  sample_run(s, st, false);
  const Bytes full = checkpoint(descriptor_of(s, st), learner_blob(l),
                                loop_blob(rl::ReplayPolicy::Ring, 2, true), encode_run(s, st));
  require(parse_checkpoint(full, view).empty(), "checkpoint seed refused");
  write("checkpoint", "ok-sac-small-run.bin", full);
  // The container around short stand-in blobs (parse_checkpoint does not read them).
  const Bytes learner_head = prefix(learner_blob(l), 40), loop_head = {'C', 'C', 'G', 'E'};
  sample_run(s, st, true);
  const Bytes boot = checkpoint(descriptor_of(s, st), learner_head, loop_head, encode_run(s, st));
  require(parse_checkpoint(boot, view).empty(), "checkpoint seed refused");
  write("checkpoint", "ok-ccge-bootstrap-oracle.bin", boot);
  sample_run(s, st, false);
  st.best_step = -1;
  st.best_policy.clear();
  const Bytes v1 =
      checkpoint(descriptor_of(s, st), learner_head, loop_head, old_run_state(s, st, 1));
  require(parse_checkpoint(v1, view).empty(), "checkpoint seed refused");
  write("checkpoint", "ok-run-state-v1.bin", v1);
  Bytes flipped = boot;
  flipped[flipped.size() / 2] ^= 0x10;
  write("checkpoint", "bad-crc.bin", flipped);
  sample_run(s, st, false);
  Descriptor other = descriptor_of(s, st);
  other.hidden = 32;
  write("checkpoint", "bad-descriptor-disagrees.bin",
        checkpoint(other, learner_head, loop_head, encode_run(s, st)));
}

// --- summary.json --------------------------------------------------------------------------
void summary_json() {
  RunSettings s;
  RunState st;
  sample_run(s, st, false);
  const rl::LearnerConfig learner = fuzz::small_learner_config(1, rl::OracleUse::Off);
  nlohmann::json j;
  j["tool"] = "ccge train";
  j["finished"] = true;
  j["config"] = config_json(s, learner, -1.0f, fuzz::kSmallCapacity, 3);
  j["evaluations"] = nlohmann::json::array({row_json(st.rows[0]), row_json(st.rows[1])});
  const std::string ok = j.dump(2) + "\n";
  RecordedRun r;
  require(parse_recorded_run(ok, "'seed'", r).empty() && r.found, "summary seed refused");
  write("summary_json", "ok-summary.json", ok);
  write("summary_json", "ok-minimal.json", std::string(R"({"config":{"task":"hover"}})"));
  nlohmann::json bad = j;
  bad["config"]["task"] = "hoover";
  write("summary_json", "bad-unknown-task.json", bad.dump(2) + "\n");
  bad = j;
  bad["config"]["observation_size"] = "3";
  write("summary_json", "bad-observation-size.json", bad.dump(2) + "\n");
  write("summary_json", "bad-truncated.json", ok.substr(0, ok.size() / 2));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_fuzz_seeds OUT_DIR\n");
    return 2;
  }
  g_out = argv[1];
  network();
  learner();
  training_loop();
  guard_file();
  run_state();
  checkpoints();
  summary_json();
  std::printf("make_fuzz_seeds: wrote the seeds under %s\n", argv[1]);
  return 0;
}
