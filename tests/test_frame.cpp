// The link's frames (ccge/link/frame.hpp) and the SITL messages (ccge/link/sitl_protocol.hpp):
// encoding against bytes computed independently (Python's zlib.crc32), round trips, every
// single-bit flip refused and counted, resynchronisation after garbage and truncated frames,
// frames back to back, the largest payload, sequence numbers, and the message codecs.
#include "ccge/link/frame.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "ccge/link/sitl_protocol.hpp"
#include "ccge/rng.hpp"

namespace {

using namespace ccge::link;
namespace sitl = ccge::link::sitl;
using Bytes = std::vector<std::uint8_t>;
using Decoder = sitl::Decoder;

constexpr std::uint8_t kStep = static_cast<std::uint8_t>(sitl::MessageType::Step);
constexpr std::uint8_t kChunk = static_cast<std::uint8_t>(sitl::MessageType::PolicyChunk);
constexpr std::uint8_t kHello = static_cast<std::uint8_t>(sitl::MessageType::Hello);
constexpr std::uint8_t kStatsRequest = static_cast<std::uint8_t>(sitl::MessageType::StatsRequest);

Bytes frame(std::uint8_t type, std::uint16_t seq, const Bytes& payload,
            std::uint8_t version = sitl::kVersion) {
  Bytes out(frame_size(payload.size()));
  const std::size_t n =
      encode_frame(out.data(), out.size(), version, type, seq, payload.data(), payload.size());
  EXPECT_EQ(n, out.size());
  return out;
}

Bytes random_bytes(ccge::Rng& rng, std::size_t n) {
  Bytes b(n);
  for (auto& x : b) x = static_cast<std::uint8_t>(rng.below(256));
  return b;
}

// A valid Step payload for a 23-float observation.
Bytes step_payload(ccge::Rng& rng) { return random_bytes(rng, sitl::step_payload_bytes(23)); }

struct Received {
  std::uint8_t type;
  std::uint16_t seq;
  Bytes payload;
};

// Feeds bytes one at a time and collects every frame handed out.
std::vector<Received> feed_all(Decoder& d, const Bytes& bytes) {
  std::vector<Received> got;
  auto take = [&] {
    const FrameView f = d.frame();
    got.push_back({f.type, f.sequence, Bytes(f.payload, f.payload + f.length)});
  };
  for (std::uint8_t b : bytes) {
    if (d.feed(b)) {
      take();
      while (d.next()) take();
    }
  }
  return got;
}

TEST(Frame, EncodingMatchesIndependentlyComputedBytes) {
  // Computed with Python: header, zlib.crc32(header[:8]) & 0xFFFF, zlib.crc32(frame).
  const Bytes empty = {0xC5, 0x3A, 0x01, 0x06, 0x02, 0x01, 0x00,
                       0x00, 0x9F, 0xE8, 0x5F, 0xA6, 0xD9, 0x41};
  EXPECT_EQ(frame(kStatsRequest, 0x0102, {}), empty);
  const Bytes ccge = {0xC5, 0x3A, 0x01, 0x0B, 0xFF, 0xFF, 0x04, 0x00, 0x8A,
                      0x79, 0x63, 0x63, 0x67, 0x65, 0x1D, 0x6A, 0xBD, 0x01};
  EXPECT_EQ(frame(kChunk, 0xFFFF, {'c', 'c', 'g', 'e'}), ccge);
}

TEST(Frame, EncoderRefusesWhatDoesNotFit) {
  std::uint8_t out[64];
  const std::uint8_t payload[60] = {};
  EXPECT_EQ(encode_frame(out, sizeof out, 1, kStep, 0, payload, 50), 64u);
  EXPECT_EQ(encode_frame(out, sizeof out, 1, kStep, 0, payload, 51), 0u);
  std::vector<std::uint8_t> big(frame_size(70000));
  EXPECT_EQ(seal_frame(big.data(), big.size(), 1, kStep, 0, 70000), 0u);  // > 16-bit length
  FrameSender s(1);
  EXPECT_EQ(s.encode(out, sizeof out, kStep, payload, 51), 0u);
  EXPECT_EQ(s.next_sequence(), 0u);  // a refused frame takes no sequence number
  EXPECT_EQ(s.encode(out, sizeof out, kStep, payload, 10), frame_size(10));
  EXPECT_EQ(s.next_sequence(), 1u);
}

TEST(Frame, RoundTripsEveryLengthOfAVariableMessage) {
  auto d = std::make_unique<Decoder>();
  ccge::Rng rng(1);
  FrameSender sender(sitl::kVersion);
  Bytes stream;
  std::vector<Bytes> sent;
  for (std::size_t n = sitl::kChunkHeadBytes + 1; n <= sitl::kMaxPayload; n += 37) {
    sent.push_back(random_bytes(rng, n));
    Bytes f(frame_size(n));
    ASSERT_EQ(sender.encode(f.data(), f.size(), kChunk, sent.back().data(), n), f.size());
    stream.insert(stream.end(), f.begin(), f.end());
  }
  const auto got = feed_all(*d, stream);
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].type, kChunk);
    EXPECT_EQ(got[i].seq, i);
    EXPECT_EQ(got[i].payload, sent[i]);
  }
  EXPECT_EQ(d->counts().frames, sent.size());
  EXPECT_EQ(d->counts().bad_frames(), 0u);
  EXPECT_EQ(d->counts().skipped_bytes, 0u);
}

TEST(Frame, MaximumPayloadPassesAndOneMoreIsRefused) {
  auto d = std::make_unique<Decoder>();
  ccge::Rng rng(2);
  const Bytes payload = random_bytes(rng, sitl::kMaxPayload);
  auto got = feed_all(*d, frame(kChunk, 0, payload));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].payload, payload);
  // One byte longer: valid header check, but the length is outside PolicyChunk's range.
  const Bytes longer = random_bytes(rng, sitl::kMaxPayload + 1);
  got = feed_all(*d, frame(kChunk, 1, longer));
  EXPECT_TRUE(got.empty());
  EXPECT_EQ(d->counts().length, 1u);
  // A length below a type's range is refused the same way (Step with a 4-byte payload).
  got = feed_all(*d, frame(kStep, 1, {1, 2, 3, 4}));
  EXPECT_TRUE(got.empty());
  EXPECT_EQ(d->counts().length, 2u);
}

TEST(Frame, EverySingleBitFlipIsRefusedAndCounted) {
  ccge::Rng rng(3);
  const Bytes good = frame(kStep, 7, step_payload(rng));
  for (std::size_t bit = 0; bit < 8 * good.size(); ++bit) {
    auto d = std::make_unique<Decoder>();
    Bytes bad = good;
    bad[bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
    const auto got = feed_all(*d, bad);
    ASSERT_TRUE(got.empty()) << "bit " << bit << " accepted";
    const DecoderCounts& c = d->counts();
    // A damaged marker leaves no frame to refuse: the bytes are skipped (a resync).
    ASSERT_GE(c.bad_frames() + c.resyncs, 1u) << "bit " << bit << " not counted";
    if (bit >= 16) {
      ASSERT_EQ(c.bad_frames(), 1u) << "bit " << bit;
    }
    // The intact frame sent again is accepted: nothing of the damaged one lingers.
    const auto again = feed_all(*d, good);
    ASSERT_EQ(again.size(), 1u) << "bit " << bit;
    ASSERT_EQ(again[0].seq, 7u);
  }
}

TEST(Frame, RefusesOtherVersionsUnknownTypesAndBadCrcByKind) {
  auto d = std::make_unique<Decoder>();
  ccge::Rng rng(4);
  const Bytes p = step_payload(rng);
  EXPECT_TRUE(feed_all(*d, frame(kStep, 0, p, sitl::kVersion + 1)).empty());
  EXPECT_EQ(d->counts().version, 1u);
  // A refusal after a valid header is recorded with the header's fields, to report back.
  EXPECT_EQ(d->last_refused().reason, Refusal::Version);
  EXPECT_EQ(d->last_refused().version, sitl::kVersion + 1);
  EXPECT_EQ(d->last_refused().length, p.size());
  EXPECT_EQ(d->refused_with_valid_header(), 1u);
  const Bytes short_step = frame(kStep, 0, {1, 2, 3});
  EXPECT_TRUE(feed_all(*d, short_step).empty());
  char text[sitl::kMaxErrorText];
  sitl::describe_refusal(d->last_refused(), text, sizeof text);
  EXPECT_STREQ(text,
               "refused a Step frame (type 3, seq 0, version 1, length 3): payload length outside "
               "the type's range [13, 265]");
  EXPECT_EQ(d->counts().length, 1u);
  EXPECT_TRUE(feed_all(*d, frame(200, 0, p)).empty());
  EXPECT_EQ(d->counts().type, 1u);
  EXPECT_TRUE(feed_all(*d, frame(0, 0, p)).empty());
  EXPECT_EQ(d->counts().type, 2u);
  Bytes bad_crc = frame(kStep, 0, p);
  bad_crc.back() ^= 0x80;
  EXPECT_TRUE(feed_all(*d, bad_crc).empty());
  EXPECT_EQ(d->counts().crc, 1u);
  Bytes bad_header = frame(kStep, 0, p);
  bad_header[8] ^= 1;
  EXPECT_TRUE(feed_all(*d, bad_header).empty());
  EXPECT_EQ(d->counts().header_check, 1u);
  EXPECT_EQ(d->counts().bad_frames(), 6u);
  EXPECT_EQ(d->counts().frames, 0u);
  EXPECT_EQ(d->refused_with_valid_header(), 5u);  // all but the bad header check
}

TEST(Frame, ResynchronisesAfterRandomGarbage) {
  auto d = std::make_unique<Decoder>();
  ccge::Rng rng(5);
  FrameSender sender(sitl::kVersion);
  Bytes stream;
  std::vector<Bytes> sent;
  for (int k = 0; k < 200; ++k) {
    // Garbage, sometimes seeded with start markers and whole fake headers.
    Bytes junk = random_bytes(rng, rng.below(80));
    if (k % 3 == 0 && junk.size() > 12) {
      junk[4] = kStartMarker0;
      junk[5] = kStartMarker1;
    }
    stream.insert(stream.end(), junk.begin(), junk.end());
    sent.push_back(step_payload(rng));
    Bytes f(frame_size(sent.back().size()));
    sender.encode(f.data(), f.size(), kStep, sent.back().data(), sent.back().size());
    stream.insert(stream.end(), f.begin(), f.end());
  }
  const auto got = feed_all(*d, stream);
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].payload, sent[i]) << i;
  EXPECT_GT(d->counts().skipped_bytes, 0u);
  EXPECT_GT(d->counts().resyncs, 0u);
  EXPECT_EQ(d->counts().sequence, 0u);
}

TEST(Frame, FindsFramesInsideATruncatedOne) {
  // A frame cut short (its sender restarted) whose header claims a long payload swallows the
  // frames after it until its length is reached; its CRC then fails and the rescan finds them.
  auto d = std::make_unique<Decoder>();
  ccge::Rng rng(6);
  Bytes cut = frame(kChunk, 0, random_bytes(rng, 900));
  cut.resize(40);
  Bytes stream = cut;
  FrameSender sender(sitl::kVersion);
  std::vector<Bytes> sent;
  while (stream.size() < 2000) {
    sent.push_back(step_payload(rng));
    Bytes f(frame_size(sent.back().size()));
    sender.encode(f.data(), f.size(), kStep, sent.back().data(), sent.back().size());
    stream.insert(stream.end(), f.begin(), f.end());
  }
  const auto got = feed_all(*d, stream);
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].payload, sent[i]);
  EXPECT_EQ(d->counts().crc, 1u);

  // flush_partial() gives up on such a candidate at once: the frame behind it is found.
  auto d2 = std::make_unique<Decoder>();
  Bytes one = frame(kStep, 0, sent[0]);
  Bytes s2 = cut;
  s2.insert(s2.end(), one.begin(), one.end());
  EXPECT_TRUE(feed_all(*d2, s2).empty());
  EXPECT_GT(d2->pending_bytes(), 0u);
  ASSERT_TRUE(d2->flush_partial());
  EXPECT_EQ(Bytes(d2->frame().payload, d2->frame().payload + d2->frame().length), sent[0]);
  EXPECT_FALSE(d2->next());
  EXPECT_EQ(d2->pending_bytes(), 0u);
}

TEST(Frame, SplitAndConcatenatedFramesComeOutWhole) {
  auto d = std::make_unique<Decoder>();
  ccge::Rng rng(7);
  FrameSender sender(sitl::kVersion);
  Bytes stream;
  std::vector<Bytes> sent;
  for (int k = 0; k < 50; ++k) {
    sent.push_back(random_bytes(rng, sitl::kChunkHeadBytes + 1 + rng.below(200)));
    Bytes f(frame_size(sent.back().size()));
    sender.encode(f.data(), f.size(), kChunk, sent.back().data(), sent.back().size());
    stream.insert(stream.end(), f.begin(), f.end());
  }
  // Delivered in random pieces, as reads from a socket come: the pieces do not matter.
  std::vector<Received> got;
  std::size_t pos = 0;
  while (pos < stream.size()) {
    const std::size_t piece = std::min<std::size_t>(1 + rng.below(300), stream.size() - pos);
    const Bytes part(stream.begin() + static_cast<long>(pos),
                     stream.begin() + static_cast<long>(pos + piece));
    const auto g = feed_all(*d, part);
    got.insert(got.end(), g.begin(), g.end());
    pos += piece;
  }
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].payload, sent[i]);
}

TEST(Frame, SequenceNumbersRefuseRepeatsAndRecoverFromGaps) {
  auto d = std::make_unique<Decoder>();
  ccge::Rng rng(8);
  const Bytes p = step_payload(rng);
  auto accepted = [&](std::uint16_t seq) { return feed_all(*d, frame(kStep, seq, p)).size(); };
  EXPECT_EQ(accepted(10), 1u);  // the first frame sets the sequence
  EXPECT_EQ(accepted(11), 1u);
  EXPECT_EQ(accepted(11), 0u);  // a repeat
  EXPECT_EQ(accepted(5), 0u);   // an old frame: the expectation stays at 12
  EXPECT_EQ(accepted(12), 1u);
  EXPECT_EQ(d->counts().sequence, 2u);
  EXPECT_EQ(accepted(15), 0u);  // 13 and 14 were lost: refused, 16 expected next
  EXPECT_EQ(accepted(16), 1u);
  EXPECT_EQ(d->counts().sequence, 3u);
  // Wrap-around at 2^16.
  EXPECT_EQ(accepted(17), 1u);
  const Bytes hello(sitl::kHelloBytes, 0);
  EXPECT_EQ(feed_all(*d, frame(kHello, 65534, hello)).size(), 1u);  // a session start resets
  EXPECT_EQ(accepted(65535), 1u);
  EXPECT_EQ(accepted(0), 1u);
  EXPECT_EQ(accepted(1), 1u);
  EXPECT_EQ(d->counts().sequence, 3u);
  // After reset_sequence() any number is taken again.
  d->reset_sequence();
  EXPECT_EQ(accepted(40000), 1u);
}

TEST(Frame, DecoderNeverHandsOutAFrameFailingItsChecks) {
  // Random frames with random damage: whatever comes out must be a frame that was sent.
  auto d = std::make_unique<Decoder>();
  ccge::Rng rng(9);
  FrameSender sender(sitl::kVersion);
  std::vector<Bytes> sent;
  Bytes stream;
  for (int k = 0; k < 2000; ++k) {
    sent.push_back(step_payload(rng));
    Bytes f(frame_size(sent.back().size()));
    sender.encode(f.data(), f.size(), kStep, sent.back().data(), sent.back().size());
    const int damage = rng.below(2) == 0 ? 0 : 1 + static_cast<int>(rng.below(3));
    for (int j = 0; j < damage; ++j)
      f[rng.below(static_cast<std::uint32_t>(f.size()))] ^=
          static_cast<std::uint8_t>(1 + rng.below(255));
    stream.insert(stream.end(), f.begin(), f.end());
  }
  const auto got = feed_all(*d, stream);
  ASSERT_GT(got.size(), 100u);
  for (const Received& r : got) ASSERT_EQ(r.payload, sent[r.seq]) << r.seq;
  EXPECT_EQ(d->counts().frames, got.size());
  EXPECT_GT(d->counts().bad_frames(), 500u);
}

// --- messages ----------------------------------------------------------------------------

TEST(SitlProtocol, HelloCarriesTheLearnerConfigurationExactly) {
  ccge::rl::LearnerConfig c;
  c.gamma = 0.97f;
  c.tau = 0.03f;
  c.actor_lr = 1e-4f;
  c.critic_lr = 2e-4f;
  c.weight_decay = 0.02f;
  c.max_grad_norm = 5.0f;
  c.alpha_lr = 3e-3f;
  c.initial_log_alpha = -1.5f;
  c.target_entropy = -2.0f;
  c.target_entropy_is_default = false;
  c.learn_alpha = false;
  c.oracle = ccge::rl::OracleUse::GuidanceOnly;
  c.uncertainty = ccge::rl::Uncertainty::Implicit;
  c.lambda = 0.05f;
  c.q_epsilon = 2e-3f;
  c.uncertainty_offset_scale = 50.0f;
  c.seed = 0x123456789ABCDEFull;
  sitl::Hello h;
  h.head.observation_size = 23;
  h.head.action_size = 4;
  h.head.hidden = 32;
  h.head.batch = 32;
  h.head.critics = 2;
  h.head.replay_capacity = 2000;
  h.head.mode = 1;
  h.head.acting_seed = 11;
  h.learner = c;
  h.training.updates_per_step = 3;
  h.training.learning_starts = 500;
  h.training.random_steps = 7;
  h.training.sample_seed = 12;
  FrameSender sender(sitl::kVersion);
  std::uint8_t buf[sitl::kMaxFrame];
  const std::size_t n = sitl::encode_hello(sender, h, buf, sizeof buf);
  ASSERT_EQ(n, frame_size(sitl::kHelloBytes));
  auto d = std::make_unique<Decoder>();
  const auto got = feed_all(*d, Bytes(buf, buf + n));
  ASSERT_EQ(got.size(), 1u);
  FrameView v;
  v.type = got[0].type;
  v.payload = got[0].payload.data();
  v.length = got[0].payload.size();
  sitl::Hello back;
  ASSERT_TRUE(sitl::decode_hello(v, back));
  // The configuration comes back field for field (compared as the field list writes it).
  std::uint8_t sent_bytes[256], back_bytes[256];
  ccge::ByteWriter ws(sent_bytes, sizeof sent_bytes), wb(back_bytes, sizeof back_bytes);
  ccge::put_fields(ws, c);
  ccge::put_fields(wb, back.learner);
  ASSERT_EQ(ws.size(), ccge::fields_bytes<ccge::rl::LearnerConfig>());
  EXPECT_EQ(std::memcmp(sent_bytes, back_bytes, ws.size()), 0);
  EXPECT_EQ(back.learner.seed, c.seed);
  EXPECT_EQ(back.learner.oracle, ccge::rl::OracleUse::GuidanceOnly);
  EXPECT_EQ(back.training.updates_per_step, 3);
  EXPECT_EQ(back.training.learning_starts, 500);
  EXPECT_EQ(back.training.random_steps, 7);
  EXPECT_EQ(back.training.sample_seed, 12u);
  EXPECT_EQ(back.head.acting_seed, 11u);
  EXPECT_EQ(back.head.replay_capacity, 2000u);
  // An out-of-range choice byte (the oracle use: after the head, 12 floats and 2 flags) is
  // refused, not cast.
  Bytes damaged = got[0].payload;
  damaged[sitl::record_bytes<sitl::HelloHead>() + 12 * 4 + 2] = 4;
  v.payload = damaged.data();
  EXPECT_FALSE(sitl::decode_hello(v, back));
  v.payload = got[0].payload.data();
  // A payload one byte short does not decode.
  v.length -= 1;
  EXPECT_FALSE(sitl::decode_hello(v, back));
}

TEST(SitlProtocol, StepAndActionCarryTheirFloatsAndRefuseOtherSizes) {
  FrameSender sender(sitl::kVersion);
  std::uint8_t buf[sitl::kMaxFrame];
  sitl::StepHead head{42, sitl::kEpisodeStart | sitl::kEvaluate, -0.25f};
  float obs[23];
  for (int i = 0; i < 23; ++i) obs[i] = 0.1f * static_cast<float>(i) - 1.0f;
  const std::size_t n =
      sitl::encode_with_floats(sender, sitl::MessageType::Step, head, obs, 23, buf, sizeof buf);
  ASSERT_EQ(n, frame_size(sitl::step_payload_bytes(23)));
  FrameView v{kStep, 0, buf + kHeaderBytes, n - kFrameOverhead, buf};
  sitl::StepHead h2;
  float o2[23];
  ASSERT_TRUE(sitl::decode_with_floats(v, h2, o2, 23));
  EXPECT_EQ(h2.step, 42u);
  EXPECT_EQ(h2.flags, sitl::kEpisodeStart | sitl::kEvaluate);
  EXPECT_EQ(h2.reward, -0.25f);
  EXPECT_EQ(std::memcmp(obs, o2, sizeof obs), 0);
  float o3[24];
  EXPECT_FALSE(sitl::decode_with_floats(v, h2, o3, 24));  // another observation size
  EXPECT_FALSE(sitl::decode_with_floats(v, h2, o3, 22));
}

TEST(SitlProtocol, StatsFieldsAreDistinctAndRoundTrip) {
  sitl::Stats s;
  // Give every field a distinct value through the field list itself.
  int k = 1;
  for_each_field(
      s, [&](const char*, auto& f) { f = static_cast<std::remove_reference_t<decltype(f)>>(k++); });
  std::vector<std::string> names;
  for_each_field(s, [&](const char* name, auto&) { names.push_back(name); });
  for (std::size_t i = 0; i < names.size(); ++i)
    for (std::size_t j = i + 1; j < names.size(); ++j) EXPECT_NE(names[i], names[j]);
  FrameSender sender(sitl::kVersion);
  std::uint8_t buf[sitl::kMaxFrame];
  const std::size_t n = sitl::encode_message(sender, sitl::MessageType::Stats, s, buf, sizeof buf);
  ASSERT_GT(n, 0u);
  FrameView v{static_cast<std::uint8_t>(sitl::MessageType::Stats), 0, buf + kHeaderBytes,
              n - kFrameOverhead, buf};
  sitl::Stats back;
  ASSERT_TRUE(sitl::decode_message(v, back));
  int expected = 1;
  for_each_field(back, [&](const char* name, auto& f) {
    EXPECT_EQ(f, static_cast<std::remove_reference_t<decltype(f)>>(expected)) << name;
    ++expected;
  });
}

TEST(SitlProtocol, EveryTypeHasARangeAndOnlyHelloStartsSessions) {
  int known = 0;
  for (int t = 0; t < 256; ++t) {
    const LengthRange r = sitl::Protocol::payload_length(static_cast<std::uint8_t>(t));
    if (!r.known()) continue;
    ++known;
    EXPECT_LE(r.max, sitl::kMaxPayload) << t;
    EXPECT_STRNE(sitl::message_name(static_cast<std::uint8_t>(t)), "unknown") << t;
  }
  EXPECT_EQ(known, 14);
  EXPECT_TRUE(sitl::Protocol::starts_session(kHello));
  EXPECT_FALSE(sitl::Protocol::starts_session(kStep));
}

TEST(SitlProtocol, ErrorTextIsBoundedAndPolicyChunksCarryTheirData) {
  FrameSender sender(sitl::kVersion);
  std::uint8_t buf[sitl::kMaxFrame];
  std::string long_text(500, 'x');
  std::size_t n = sitl::encode_error(sender, sitl::ErrorCode::BadPayload, kStep, long_text.c_str(),
                                     buf, sizeof buf);
  FrameView v{static_cast<std::uint8_t>(sitl::MessageType::Error), 0, buf + kHeaderBytes,
              n - kFrameOverhead, buf};
  sitl::ErrorHead eh;
  const char* text = nullptr;
  std::size_t len = 0;
  ASSERT_TRUE(sitl::decode_error(v, eh, text, len));
  EXPECT_EQ(len, sitl::kMaxErrorText);
  EXPECT_EQ(eh.refused_type, kStep);
  std::uint8_t data[sitl::kMaxChunkData];
  for (std::size_t i = 0; i < sizeof data; ++i) data[i] = static_cast<std::uint8_t>(i * 7);
  sitl::PolicyChunkHead ph{5000, 1000, 0xDEADBEEF};
  n = sitl::encode_policy_chunk(sender, ph, data, sizeof data, buf, sizeof buf);
  ASSERT_EQ(n, sitl::kMaxFrame);
  EXPECT_EQ(sitl::encode_policy_chunk(sender, ph, data, sizeof data + 1, buf, sizeof buf), 0u);
  v = {kChunk, 0, buf + kHeaderBytes, n - kFrameOverhead, buf};
  sitl::PolicyChunkHead ph2;
  const std::uint8_t* d2 = nullptr;
  ASSERT_TRUE(sitl::decode_policy_chunk(v, ph2, d2, len));
  EXPECT_EQ(ph2.offset, 1000u);
  EXPECT_EQ(ph2.blob_crc, 0xDEADBEEFu);
  ASSERT_EQ(len, sizeof data);
  EXPECT_EQ(std::memcmp(d2, data, len), 0);
}

}  // namespace
