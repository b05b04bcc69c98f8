// The guard's file (ccge/rl/guard_file.hpp): a round trip is bit for bit, the payload is in
// PyTorch's order, and every corruption (any single-byte change, any truncation, another
// shape, scalar, task, field range, a non-finite value) is refused with its own error, leaving
// the target untouched.
#include "ccge/rl/guard_file.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "ccge/crc32.hpp"
#include "ccge/rl/rollout_policy.hpp"

namespace {

using ccge::Rng;
using ccge::rl::GuardFileError;
using ccge::rl::GuardFileInfo;
using ccge::rl::Uncertainty;

using SmallPolicy = ccge::rl::RolloutPolicy<float, 5, 2, 8, 2>;
using Blob = std::array<std::uint8_t, ccge::rl::guard_file_size<SmallPolicy>()>;

template <typename Policy>
std::unique_ptr<Policy> random_policy(std::uint64_t seed) {
  auto p = std::make_unique<Policy>();
  Rng rng(seed);
  p->actor().init(rng);
  for (int c = 0; c < Policy::kCritics; ++c) {
    p->critic(c).init(rng);
    p->set_offset(c, static_cast<typename Policy::Actor::Scalar>(100.0f * rng.uniform()));
  }
  return p;
}

template <typename Policy>
std::vector<typename Policy::Actor::Scalar> flat(const Policy& p) {
  std::vector<typename Policy::Actor::Scalar> v(Policy::kParams);
  p.export_parameters(v.data());
  return v;
}

GuardFileInfo sample_info() {
  GuardFileInfo info;
  info.task = 0x57415950u;  // any caller-defined tag
  info.uncertainty = Uncertainty::Implicit;
  info.training_lambda = 0.03f;
  info.training_q_epsilon = 2e-3f;
  return info;
}

Blob save(const SmallPolicy& p, const GuardFileInfo& info = sample_info()) {
  Blob b{};
  EXPECT_EQ(ccge::rl::save_guard_file(p, info, b.data(), b.size()), b.size());
  return b;
}

// Rewrites the checksums after a deliberate edit, so that the edit itself is what load sees.
void refresh_checksums(Blob& b, bool payload) {
  constexpr std::size_t h = ccge::rl::kGuardHeaderBytes;
  if (payload) {
    const std::uint32_t crc = ccge::crc32(b.data() + h, b.size() - h);
    std::memcpy(b.data() + h - 8, &crc, 4);
  }
  const std::uint32_t crc = ccge::crc32(b.data(), h - 4);
  std::memcpy(b.data() + h - 4, &crc, 4);
}

TEST(GuardFile, RoundTripIsBitForBit) {
  const auto p = random_policy<SmallPolicy>(1);
  const Blob b = save(*p);
  EXPECT_EQ(b.size(), 60u + 4u * ccge::rl::guard_file_parameters<SmallPolicy>());
  auto q = std::make_unique<SmallPolicy>();
  GuardFileInfo info;
  ASSERT_EQ(ccge::rl::load_guard_file(*q, b.data(), b.size(), &info), GuardFileError::Ok);
  const auto a = flat(*p), c = flat(*q);
  EXPECT_EQ(std::memcmp(a.data(), c.data(), a.size() * sizeof(float)), 0);
  EXPECT_EQ(info.task, sample_info().task);
  EXPECT_EQ(info.uncertainty, Uncertainty::Implicit);
  EXPECT_EQ(info.training_lambda, 0.03f);
  EXPECT_EQ(info.training_q_epsilon, 2e-3f);
  EXPECT_EQ(save(*q), b);  // and back to the same bytes
  const auto s = ccge::rl::guard_settings(info, 3);
  EXPECT_EQ(s.uncertainty, Uncertainty::Implicit);
  EXPECT_EQ(s.lambda, 0.03f);
  EXPECT_EQ(s.q_epsilon, 2e-3f);
  EXPECT_EQ(s.hold_steps, 3);
}

TEST(GuardFile, LayoutIsTheDocumentedOne) {
  const auto p = random_policy<SmallPolicy>(2);
  const Blob b = save(*p);
  auto u32 = [&b](std::size_t off) {
    std::uint32_t v;
    std::memcpy(&v, b.data() + off, 4);
    return v;
  };
  auto f32 = [&b](std::size_t off) {
    float v;
    std::memcpy(&v, b.data() + off, 4);
    return v;
  };
  EXPECT_EQ(std::memcmp(b.data(), "CCGE-GRD", 8), 0);
  EXPECT_EQ(u32(8), 1u);   // version
  EXPECT_EQ(u32(12), 4u);  // float
  EXPECT_EQ(u32(16), 5u);
  EXPECT_EQ(u32(20), 2u);
  EXPECT_EQ(u32(24), 8u);
  EXPECT_EQ(u32(28), 2u);
  EXPECT_EQ(u32(32), sample_info().task);
  EXPECT_EQ(u32(36), 1u);  // implicit
  EXPECT_EQ(f32(40), 0.03f);
  EXPECT_EQ(f32(44), 2e-3f);
  // Actor 5-8-8-4: 48 + 72 + 36 = 156; critics 7-8-8-2: 64 + 72 + 18 = 154 each; 2 offsets.
  EXPECT_EQ(u32(48), 156u + 2u * 154u + 2u);
  EXPECT_EQ(u32(52), ccge::crc32(b.data() + 60, b.size() - 60));
  EXPECT_EQ(u32(56), ccge::crc32(b.data(), 56));
  // The payload in PyTorch's order: the actor's first weight matrix row by row (out x in),
  // whatever Mlp's column-major memory; the offsets last.
  const auto w = p->actor().weight<0>();
  EXPECT_EQ(f32(60 + 4 * 0), w(0, 0));
  EXPECT_EQ(f32(60 + 4 * 1), w(0, 1));
  EXPECT_EQ(f32(60 + 4 * 5), w(1, 0));
  EXPECT_EQ(f32(60 + 4 * 40), p->actor().bias<0>()(0));
  EXPECT_EQ(f32(60 + 4 * 156), p->critic(0).weight<0>()(0, 0));
  EXPECT_EQ(f32(b.size() - 8), p->offset(0));
  EXPECT_EQ(f32(b.size() - 4), p->offset(1));
}

TEST(GuardFile, EverySingleByteChangeIsRefused) {
  const auto p = random_policy<SmallPolicy>(3);
  const Blob b = save(*p);
  auto target = random_policy<SmallPolicy>(4);
  const auto before = flat(*target);
  int refused = 0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    for (const std::uint8_t x : {0x01, 0x80, 0xFF}) {
      Blob c = b;
      c[i] ^= x;
      const GuardFileError e = ccge::rl::load_guard_file(*target, c.data(), c.size());
      ASSERT_NE(e, GuardFileError::Ok) << "byte " << i << " ^ " << int(x);
      ++refused;
    }
  }
  EXPECT_EQ(refused, static_cast<int>(3 * b.size()));
  const auto after = flat(*target);
  EXPECT_EQ(std::memcmp(before.data(), after.data(), before.size() * sizeof(float)), 0);
}

TEST(GuardFile, TruncationsAndExtraBytesAreRefused) {
  const auto p = random_policy<SmallPolicy>(5);
  const Blob b = save(*p);
  auto target = std::make_unique<SmallPolicy>();
  for (std::size_t n = 0; n < b.size(); ++n)
    ASSERT_EQ(ccge::rl::load_guard_file(*target, b.data(), n), GuardFileError::Truncated) << n;
  std::array<std::uint8_t, sizeof(Blob) + 1> longer{};
  std::memcpy(longer.data(), b.data(), b.size());
  EXPECT_EQ(ccge::rl::load_guard_file(*target, longer.data(), longer.size()),
            GuardFileError::LengthMismatch);
  EXPECT_EQ(ccge::rl::load_guard_file(*target, nullptr, 0), GuardFileError::Truncated);
  for (const float v : flat(*target)) ASSERT_EQ(v, 0.0f);
}

TEST(GuardFile, AnotherShapeIsRefusedAsSuch) {
  const auto p = random_policy<SmallPolicy>(6);
  const Blob b = save(*p);
  auto obs = std::make_unique<ccge::rl::RolloutPolicy<float, 6, 2, 8, 2>>();
  auto act = std::make_unique<ccge::rl::RolloutPolicy<float, 5, 3, 8, 2>>();
  auto hidden = std::make_unique<ccge::rl::RolloutPolicy<float, 5, 2, 16, 2>>();
  auto critics = std::make_unique<ccge::rl::RolloutPolicy<float, 5, 2, 8, 3>>();
  auto scalar = std::make_unique<ccge::rl::RolloutPolicy<double, 5, 2, 8, 2>>();
  EXPECT_EQ(ccge::rl::load_guard_file(*obs, b.data(), b.size()), GuardFileError::ShapeMismatch);
  EXPECT_EQ(ccge::rl::load_guard_file(*act, b.data(), b.size()), GuardFileError::ShapeMismatch);
  EXPECT_EQ(ccge::rl::load_guard_file(*hidden, b.data(), b.size()), GuardFileError::ShapeMismatch);
  EXPECT_EQ(ccge::rl::load_guard_file(*critics, b.data(), b.size()), GuardFileError::ShapeMismatch);
  EXPECT_EQ(ccge::rl::load_guard_file(*scalar, b.data(), b.size()), GuardFileError::ScalarMismatch);
  // A parameter count that disagrees with the shapes (header otherwise intact).
  Blob c = b;
  c[48] ^= 1;
  refresh_checksums(c, false);
  EXPECT_EQ(ccge::rl::check_guard_file<SmallPolicy>(c.data(), c.size()),
            GuardFileError::ShapeMismatch);
}

TEST(GuardFile, TaskFieldsAndValuesAreChecked) {
  const auto p = random_policy<SmallPolicy>(7);
  const Blob b = save(*p);
  auto target = std::make_unique<SmallPolicy>();
  EXPECT_EQ(ccge::rl::load_guard_file(*target, b.data(), b.size(), nullptr, 1234u),
            GuardFileError::TaskMismatch);
  EXPECT_EQ(flat(*target)[0], 0.0f);  // refused before anything was written
  EXPECT_EQ(ccge::rl::load_guard_file(*target, b.data(), b.size(), nullptr, sample_info().task),
            GuardFileError::Ok);

  auto with_u32 = [&b](std::size_t off, std::uint32_t v) {
    Blob c = b;
    std::memcpy(c.data() + off, &v, 4);
    refresh_checksums(c, false);
    return c;
  };
  auto with_f32 = [&b](std::size_t off, float v) {
    Blob c = b;
    std::memcpy(c.data() + off, &v, 4);
    refresh_checksums(c, false);
    return c;
  };
  // The wildcard kAnyGuardTask is no task: a file storing it would load for every task asked.
  const Blob any = with_u32(32, ccge::rl::kAnyGuardTask);
  EXPECT_EQ(ccge::rl::check_guard_file<SmallPolicy>(any.data(), any.size(), nullptr, 1234u),
            GuardFileError::InvalidField);
  const Blob bad_u = with_u32(36, 3);  // no fourth uncertainty estimate
  EXPECT_EQ(ccge::rl::check_guard_file<SmallPolicy>(bad_u.data(), bad_u.size()),
            GuardFileError::InvalidField);
  for (const float bad : {-1.0f, std::numeric_limits<float>::quiet_NaN(), 1e7f}) {
    const Blob l = with_f32(40, bad), q = with_f32(44, bad);
    EXPECT_EQ(ccge::rl::check_guard_file<SmallPolicy>(l.data(), l.size()),
              GuardFileError::InvalidField);
    EXPECT_EQ(ccge::rl::check_guard_file<SmallPolicy>(q.data(), q.size()),
              GuardFileError::InvalidField);
  }
  const Blob version = with_u32(8, 2);
  EXPECT_EQ(ccge::rl::check_guard_file<SmallPolicy>(version.data(), version.size()),
            GuardFileError::UnsupportedVersion);
  Blob magic = b;
  magic[3] = 'X';
  EXPECT_EQ(ccge::rl::check_guard_file<SmallPolicy>(magic.data(), magic.size()),
            GuardFileError::BadMagic);
  Blob header = b;
  header[33] ^= 4;  // the task tag, checksum not refreshed
  EXPECT_EQ(ccge::rl::check_guard_file<SmallPolicy>(header.data(), header.size()),
            GuardFileError::CorruptHeader);
  Blob payload = b;
  payload[100] ^= 4;
  EXPECT_EQ(ccge::rl::check_guard_file<SmallPolicy>(payload.data(), payload.size()),
            GuardFileError::CorruptPayload);
}

TEST(GuardFile, NonFiniteParametersAreRefusedEvenWithGoodChecksums) {
  auto p = random_policy<SmallPolicy>(8);
  auto target = std::make_unique<SmallPolicy>();
  for (const float bad :
       {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    // In a critic's weights, and in an offset (the last value of the payload).
    for (const std::size_t off : {std::size_t(60 + 4 * 200), std::size_t(0)}) {
      Blob b = save(*p);
      std::memcpy(b.data() + (off != 0 ? off : b.size() - 4), &bad, 4);
      refresh_checksums(b, true);
      EXPECT_EQ(ccge::rl::load_guard_file(*target, b.data(), b.size()),
                GuardFileError::NonFiniteParameter);
    }
  }
  EXPECT_EQ(flat(*target)[0], 0.0f);
}

TEST(GuardFile, SaveRefusesTooSmallABufferAndFieldsLoadWouldRefuse) {
  const auto p = random_policy<SmallPolicy>(9);
  Blob b{};
  EXPECT_EQ(ccge::rl::save_guard_file(*p, sample_info(), b.data(), b.size() - 1), 0u);
  GuardFileInfo bad = sample_info();
  bad.training_lambda = -1.0f;
  EXPECT_EQ(ccge::rl::save_guard_file(*p, bad, b.data(), b.size()), 0u);
  bad = sample_info();
  bad.task = ccge::rl::kAnyGuardTask;
  EXPECT_EQ(ccge::rl::save_guard_file(*p, bad, b.data(), b.size()), 0u);
  bad = sample_info();
  bad.uncertainty = static_cast<Uncertainty>(7);
  EXPECT_EQ(ccge::rl::save_guard_file(*p, bad, b.data(), b.size()), 0u);
  for (int e = 0; e <= static_cast<int>(GuardFileError::NonFiniteParameter); ++e)
    EXPECT_STRNE(ccge::rl::describe(static_cast<GuardFileError>(e)), "unknown error");
}

TEST(GuardFile, ALoadedGuardFliesLikeTheOriginal) {
  struct ZeroOracle {
    void reset() noexcept {}
    std::array<float, 2> step(const float* s) noexcept { return {0.5f * s[0], -0.25f}; }
  };
  using G = ccge::rl::Guard<float, 5, 2, 8, 2, ZeroOracle>;
  const auto p = random_policy<SmallPolicy>(10);
  std::vector<float> params(SmallPolicy::kParams);
  p->export_parameters(params.data());
  GuardFileInfo info = sample_info();
  info.uncertainty = Uncertainty::Explicit;
  const Blob b = save(*p, info);
  auto original = std::make_unique<G>(ZeroOracle{}, ccge::rl::guard_settings(info, 2));
  original->policy().import_parameters(params.data());
  auto loaded = std::make_unique<G>(ZeroOracle{});
  GuardFileInfo read;
  ASSERT_EQ(ccge::rl::load_guard_file(loaded->policy(), b.data(), b.size(), &read),
            GuardFileError::Ok);
  ASSERT_EQ(loaded->configure(ccge::rl::guard_settings(read, 2)), nullptr);
  Rng rng(1);
  for (int i = 0; i < 100; ++i) {
    float s[5];
    for (float& v : s) v = rng.uniform(-2.0f, 2.0f);
    const auto x = original->step(s), y = loaded->step(s);
    EXPECT_EQ(std::memcmp(&x.action, &y.action, sizeof x.action), 0);
    EXPECT_EQ(x.k, y.k);
    EXPECT_EQ(x.pilot, y.pilot);
  }
}

}  // namespace
