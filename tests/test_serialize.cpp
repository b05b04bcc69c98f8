#include "ccge/nn/serialize.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <vector>

#include "ccge/crc32.hpp"

namespace {

using Net = ccge::nn::Mlp<float, 20, 64, 64, 8, ccge::nn::ReLU>;
using ccge::nn::LoadError;

TEST(Crc32, CheckValue) {
  const char* s = "123456789";
  EXPECT_EQ(ccge::crc32(reinterpret_cast<const std::uint8_t*>(s), 9), 0xCBF43926u);
  // Incremental equals one pass.
  const auto* b = reinterpret_cast<const std::uint8_t*>(s);
  EXPECT_EQ(ccge::crc32(b + 4, 5, ccge::crc32(b, 4)), 0xCBF43926u);
}

struct Fixture : ::testing::Test {
  Net net, other;
  std::vector<std::uint8_t> blob;
  void SetUp() override {
    ccge::Rng rng(5);
    net.init(rng);
    blob.resize(ccge::nn::serialized_size<Net>());
    ASSERT_EQ(ccge::nn::save(net, blob.data(), blob.size()), blob.size());
    ccge::Rng rng2(6);
    other.init(rng2);
  }
  // Loading must fail and leave `other` exactly as it was.
  void expect_refused(const std::vector<std::uint8_t>& bytes, LoadError want) {
    Net before = other;
    EXPECT_EQ(ccge::nn::load(other, bytes.data(), bytes.size()), want) << ccge::nn::describe(want);
    EXPECT_EQ(0, std::memcmp(before.data(), other.data(), sizeof(float) * Net::kParams));
  }
};

TEST_F(Fixture, RoundTripIsBitExact) {
  EXPECT_EQ(blob.size(), 8 + 4 * (5 + 4 + 3) + 4 * Net::kLogicalParams);
  ASSERT_EQ(ccge::nn::load(other, blob.data(), blob.size()), LoadError::Ok);
  EXPECT_EQ(0, std::memcmp(net.data(), other.data(), sizeof(float) * Net::kParams));
}

TEST_F(Fixture, PayloadIsPyTorchOrder) {
  // First payload value: weight 0, row 0, col 0; the 21st: row 1, col 0 (row-major).
  const std::size_t header = 8 + 4 * 12;
  float w00, w10;
  std::memcpy(&w00, blob.data() + header, 4);
  std::memcpy(&w10, blob.data() + header + 4 * 20, 4);
  EXPECT_EQ(w00, net.weight<0>()(0, 0));
  EXPECT_EQ(w10, net.weight<0>()(1, 0));
}

TEST_F(Fixture, SaveRefusesSmallBuffer) {
  std::vector<std::uint8_t> small(blob.size() - 1);
  EXPECT_EQ(ccge::nn::save(net, small.data(), small.size()), 0u);
}

TEST_F(Fixture, TruncatedAtEveryLength) {
  for (std::size_t n : {std::size_t{0}, std::size_t{3}, std::size_t{8}, std::size_t{20},
                        std::size_t{55}, blob.size() / 2, blob.size() - 1}) {
    std::vector<std::uint8_t> cut(blob.begin(), blob.begin() + static_cast<long>(n));
    expect_refused(cut, LoadError::Truncated);
  }
}

TEST_F(Fixture, TrailingBytes) {
  auto longer = blob;
  longer.push_back(0);
  expect_refused(longer, LoadError::LengthMismatch);
}

TEST_F(Fixture, BadMagicAndVersion) {
  auto bad = blob;
  bad[0] = 'X';
  expect_refused(bad, LoadError::BadMagic);
  bad = blob;
  bad[8] = 2;  // version 2
  expect_refused(bad, LoadError::UnsupportedVersion);
}

TEST_F(Fixture, CorruptedAnywhereIsDetected) {
  // Flip one bit in every header byte after the version, and in a sample of payload bytes.
  for (std::size_t i = 12; i < blob.size(); i += (i < 56 ? 1 : 97)) {
    auto bad = blob;
    bad[i] ^= 0x10;
    Net before = other;
    const LoadError e = ccge::nn::load(other, bad.data(), bad.size());
    EXPECT_NE(e, LoadError::Ok) << "byte " << i;
    EXPECT_EQ(0, std::memcmp(before.data(), other.data(), sizeof(float) * Net::kParams));
  }
  auto bad = blob;
  bad[200] ^= 1;
  expect_refused(bad, LoadError::CorruptPayload);
  bad = blob;
  bad[20] ^= 1;  // layer count
  expect_refused(bad, LoadError::CorruptHeader);
}

TEST_F(Fixture, WrongShapeIsRefused) {
  using Wider = ccge::nn::Mlp<float, 20, 65, 64, 8, ccge::nn::ReLU>;
  using Deeper = ccge::nn::Mlp<float, 20, 64, 64, 64, 8, ccge::nn::ReLU>;
  using OtherAct = ccge::nn::Mlp<float, 20, 64, 64, 8, ccge::nn::Tanh>;
  using Doubles = ccge::nn::Mlp<double, 20, 64, 64, 8, ccge::nn::ReLU>;
  static Wider wider;
  static Deeper deeper;
  static OtherAct other_act;
  static Doubles doubles;
  EXPECT_EQ(ccge::nn::load(wider, blob.data(), blob.size()), LoadError::ShapeMismatch);
  EXPECT_EQ(ccge::nn::load(deeper, blob.data(), blob.size()), LoadError::ShapeMismatch);
  EXPECT_EQ(ccge::nn::load(other_act, blob.data(), blob.size()), LoadError::ShapeMismatch);
  EXPECT_EQ(ccge::nn::load(doubles, blob.data(), blob.size()), LoadError::ScalarMismatch);
}

TEST_F(Fixture, NonFiniteParameterIsRefused) {
  net.weight<1>()(3, 4) = std::numeric_limits<float>::quiet_NaN();
  std::vector<std::uint8_t> nan_blob(blob.size());
  ASSERT_EQ(ccge::nn::save(net, nan_blob.data(), nan_blob.size()), nan_blob.size());
  expect_refused(nan_blob, LoadError::NonFiniteParameter);
}

}  // namespace
