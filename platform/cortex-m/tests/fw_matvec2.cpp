// The two-column Cortex-M kernels (ccge/nn/kernels/cortex_m.hpp) and rl::critic_decision's
// Cortex-M path on the target, against independent references:
//   matvec2_bias (split layout)            against two batch-1 passes of matvec_bias
//   paired_matvec_bias                     against the same two passes (the paired layout
//                                          unpacked), and against a scalar loop
//   column_pass                            against a batch-1 pass of matvec_bias
//   relu_in_place                          against x > 0 ? x : 0 on every value, and the
//                                          bit-level cases (-0, NaN of either sign, infinities)
//   paired_head2                           against a scalar loop
//   critic_decision (the paired path)      every critic's Q and U and the decision against
//                                          batch-1 forward passes of (s, a_pi) and (s, a_o)
// over shapes that reach every path: Out 8 to 128 (one 8-row block, odd numbers of blocks, a
// 16-row pass with an 8-row tail), In 1 to 128 (In % 4 = 1, 2, 3, odd inputs), critics with
// observations and actions of every size modulo 4. Tolerance: relative 1e-5 (of the sum of
// |terms| for the kernels, of the largest reading for the critics): the kernels sum in another
// order than the references. Then it prints the instructions of the passes against batch-1
// passes (JSON lines). Exit status 0 = all match and nothing touched the heap.
#include <cmath>
#include <cstdint>
#include <cstring>

#include "ccge/nn/kernels/cortex_m.hpp"
#include "ccge/rl/rollout_policy.hpp"
#include "ccge/rng.hpp"
#include "ccge_fw/instr_count.h"
#include "ccge_fw/runtime.h"
#include "ccge_fw/semihosting.h"

namespace {

namespace cm = ccge::nn::kernels::cortex_m;

constexpr int kMaxOut = 128, kMaxIn = 128;
constexpr float kTolerance = 1e-5f;

// Static storage; a guard float after each buffer catches writes past the end.
alignas(64) float g_w[kMaxOut * kMaxIn + 1];
alignas(64) float g_b[kMaxOut + 1];
alignas(64) float g_x[2 * kMaxIn + 1];         // split: x0 then x1
alignas(64) float g_x_paired[2 * kMaxIn + 1];  // the same, paired
alignas(64) float g_y[2 * kMaxOut + 1];
alignas(64) float g_y_paired[2 * kMaxOut + 1];
alignas(64) float g_ref[2 * kMaxOut];
alignas(64) float g_scale[2 * kMaxOut];  // sum of |terms| per output
constexpr float kGuard = 12345.0f;

int g_failures = 0;
float g_worst = 0.0f;

void fail(const char* what, int out, int in, int index) {
  if (++g_failures <= 10) {
    ccge_fw_write("fw_matvec2: ");
    ccge_fw_write(what);
    ccge_fw_write(" Out ");
    ccge_fw_write_i32(out);
    ccge_fw_write(" In ");
    ccge_fw_write_i32(in);
    ccge_fw_write(" index ");
    ccge_fw_write_i32(index);
    ccge_fw_write("\n");
  }
}

void compare(const char* what, int out, int in, const float* got, const float* want,
             const float* scale, int n) {
  for (int i = 0; i < n; ++i) {
    const float err = std::fabs(got[i] - want[i]) / std::fmax(scale[i], 1e-30f);
    if (err > g_worst) g_worst = err;
    if (!(err <= kTolerance)) fail(what, out, in, i);
  }
}

// Paired index of row r, column c of an Out x 2 pair (groups of 4 rows; a tail group of t
// rows holds t of column 0, then t of column 1).
int paired_index(int rows, int r, int c) {
  const int group = r / 4 * 4;
  const int width = rows - group < 4 ? rows - group : 4;
  return 2 * group + c * width + (r - group);
}

void fill(ccge::Rng& rng, int out, int in) {
  for (int i = 0; i < out * in; ++i) g_w[i] = rng.uniform(-1.0f, 1.0f);
  for (int i = 0; i < out; ++i) g_b[i] = rng.uniform(-1.0f, 1.0f);
  for (int c = 0; c < 2; ++c)
    for (int k = 0; k < in; ++k) {
      const float v = rng.uniform(-2.0f, 2.0f);
      g_x[c * in + k] = v;
      g_x_paired[paired_index(in, k, c)] = v;
    }
  g_w[out * in] = g_b[out] = g_x[2 * in] = g_x_paired[2 * in] = kGuard;
  g_y[2 * out] = g_y_paired[2 * out] = kGuard;
}

// The scalar reference and its error scale, y = W x + b 1^T.
void reference(int out, int in) {
  for (int c = 0; c < 2; ++c)
    for (int r = 0; r < out; ++r) {
      float sum = g_b[r], scale = std::fabs(g_b[r]);
      for (int k = 0; k < in; ++k) {
        sum += g_w[k * out + r] * g_x[c * in + k];
        scale += std::fabs(g_w[k * out + r] * g_x[c * in + k]);
      }
      g_ref[c * out + r] = sum;
      g_scale[c * out + r] = scale;
    }
}

void check_guards(const char* what, int out, int in) {
  if (g_w[out * in] != kGuard || g_b[out] != kGuard || g_x[2 * in] != kGuard ||
      g_x_paired[2 * in] != kGuard || g_y[2 * out] != kGuard || g_y_paired[2 * out] != kGuard)
    fail(what, out, in, -1);
}

template <int Out, int In>
void test_pair(ccge::Rng& rng) {
  fill(rng, Out, In);
  reference(Out, In);

  // Two batch-1 passes: the reference the two-column kernels must reproduce.
  float two_passes[2 * Out];
  cm::matvec_bias<Out, In>(g_w, g_b, g_x, two_passes);
  cm::matvec_bias<Out, In>(g_w, g_b, g_x + In, two_passes + Out);
  compare("batch-1 passes vs scalar", Out, In, two_passes, g_ref, g_scale, 2 * Out);

  for (int i = 0; i < 2 * Out; ++i) g_y[i] = 0.0f;
  cm::matvec2_bias<Out, In>(g_w, g_b, g_x, g_y);
  compare("matvec2_bias vs two passes", Out, In, g_y, two_passes, g_scale, 2 * Out);

  for (int i = 0; i < 2 * Out; ++i) g_y_paired[i] = 0.0f;
  cm::paired_matvec_bias<Out, In>(g_w, g_b, g_x_paired, g_y_paired);
  float unpacked[2 * Out];
  for (int c = 0; c < 2; ++c)
    for (int r = 0; r < Out; ++r) unpacked[c * Out + r] = g_y_paired[paired_index(Out, r, c)];
  compare("paired_matvec_bias vs two passes", Out, In, unpacked, two_passes, g_scale, 2 * Out);
  compare("paired_matvec_bias vs scalar", Out, In, unpacked, g_ref, g_scale, 2 * Out);

  // One column, input-stationary, against the batch-1 pass (column 0 and column 1).
  for (int c = 0; c < 2; ++c) {
    for (int i = 0; i < Out; ++i) g_y[i] = 0.0f;
    g_y[Out] = kGuard;
    cm::column_pass<Out, In>(g_w, g_b, g_x + c * In, g_y);
    compare("column_pass vs batch-1 pass", Out, In, g_y, two_passes + c * Out, g_scale + c * Out,
            Out);
    if (g_y[Out] != kGuard) fail("column_pass wrote past the end", Out, In, Out);
    g_y[Out] = 0.0f;
  }
  g_y[2 * Out] = kGuard;
  check_guards("a write past the end", Out, In);
}

template <int In>
void test_head(ccge::Rng& rng) {
  fill(rng, 2, In);
  reference(2, In);
  float y[5];
  y[4] = kGuard;
  cm::paired_head2<In>(g_w, g_b, g_x_paired, y);
  compare("paired_head2 vs scalar", 2, In, y, g_ref, g_scale, 4);
  if (y[4] != kGuard) fail("paired_head2 wrote past its 4 outputs", 2, In, 4);
  check_guards("a write past the end", 2, In);
}

std::uint32_t bits(float v) {
  std::uint32_t u;
  std::memcpy(&u, &v, sizeof u);
  return u;
}
float from_bits(std::uint32_t u) {
  float v;
  std::memcpy(&v, &u, sizeof v);
  return v;
}

template <int N>
void test_relu(ccge::Rng& rng) {
  float y[N + 1];
  for (int i = 0; i < N; ++i) y[i] = from_bits(rng.next_u32());  // every bit pattern
  // The bit-level cases, where they fit.
  const std::uint32_t special[8] = {0x80000000u, 0x00000000u, 0x7fc00000u, 0xffc00000u,
                                    0x7f800000u, 0xff800000u, 0x00000001u, 0x80000001u};
  const std::uint32_t expect[8] = {0u, 0u, 0x7fc00000u, 0u, 0x7f800000u, 0u, 1u, 0u};
  for (int i = 0; i < 8 && i < N; ++i) y[i] = from_bits(special[i]);
  y[N] = kGuard;
  std::uint32_t want[N];  // sign bit set: +0; else the same bits (x > 0 ? x : 0 for numbers)
  for (int i = 0; i < N; ++i) want[i] = bits(y[i]) >> 31 != 0 ? 0u : bits(y[i]);
  cm::relu_in_place<N>(y);
  for (int i = 0; i < N; ++i) {
    const bool ok = i < 8 ? bits(y[i]) == expect[i] : bits(y[i]) == want[i];
    if (!ok) fail("relu_in_place", N, 0, i);
  }
  if (y[N] != kGuard) fail("relu_in_place wrote past the end", N, 0, N);
}

// critic_decision's Cortex-M path against batch-1 forward passes of each column.
template <int Obs, int Act, int H>
struct CriticCase {
  using Critic = ccge::rl::CriticNet<float, Obs, Act, H>;
  static_assert(ccge::rl::detail::kPairedCriticPath<Critic>, "the case must take the paired path");
  Critic critics[2];
  typename Critic::template Workspace<2> ws;
  typename Critic::template Workspace<1> ws1;
};

template <int Obs, int Act, int H>
void test_critic(CriticCase<Obs, Act, H>& k, ccge::Rng& rng) {
  for (auto& c : k.critics) c.init(rng);
  const float offsets[2] = {0.3f, -0.7f};
  float s[Obs], a_pi[Act], a_o[Act];
  for (float& v : s) v = rng.uniform(-2.0f, 2.0f);
  for (float& v : a_pi) v = rng.uniform(-1.0f, 1.0f);
  for (float& v : a_o) v = rng.uniform(-1.0f, 1.0f);
  ccge::rl::DecisionSettings<float> settings;
  settings.lambda = 0.0f;
  ccge::rl::CriticReadings<float, 2> got;
  const auto d =
      ccge::rl::critic_decision<Obs, Act>(k.critics, offsets, k.ws, s, a_pi, a_o, settings, &got);

  ccge::rl::CriticReadings<float, 2> want;
  float raw[2][4];
  for (int c = 0; c < 2; ++c)
    for (int col = 0; col < 2; ++col) {
      for (int i = 0; i < Obs; ++i) k.ws1.input()(i, 0) = s[i];
      for (int i = 0; i < Act; ++i) k.ws1.input()(Obs + i, 0) = col == 0 ? a_pi[i] : a_o[i];
      k.critics[c].forward(k.ws1);
      const float q = k.ws1.output()(0, 0), u = k.ws1.output()(1, 0);
      raw[c][2 * col] = q;
      raw[c][2 * col + 1] = u;
      (col == 0 ? want.q_policy : want.q_oracle)[c] = q;
      (col == 0 ? want.u_policy : want.u_oracle)[c] = ccge::rl::softplus(u + offsets[c]);
    }
  const float g[8] = {got.q_policy[0], got.u_policy[0], got.q_oracle[0], got.u_oracle[0],
                      got.q_policy[1], got.u_policy[1], got.q_oracle[1], got.u_oracle[1]};
  const float w[8] = {want.q_policy[0], want.u_policy[0], want.q_oracle[0], want.u_oracle[0],
                      want.q_policy[1], want.u_policy[1], want.q_oracle[1], want.u_oracle[1]};
  float largest = 0.0f;
  for (float v : w) largest = std::fmax(largest, std::fabs(v));
  float scale[8];
  for (float& v : scale) v = largest;
  compare("critic_decision readings", H, Obs + Act, g, w, scale, 8);
  // The last critic's raw outputs stay in the workspace's output(), as on the host.
  float out[4] = {k.ws.output()(0, 0), k.ws.output()(1, 0), k.ws.output()(0, 1),
                  k.ws.output()(1, 1)};
  compare("critic_decision output()", H, Obs + Act, out, raw[1], scale, 4);
  const auto ref = ccge::rl::guidance_decision<float>(settings.uncertainty, want.q_oracle,
                                                      want.u_oracle, want.q_policy, want.u_policy,
                                                      2, settings.lambda, settings.q_epsilon);
  const float ks[1] = {std::fmax(std::fabs(ref.k), 1.0f)};
  const float is[1] = {std::fmax(std::fabs(ref.improvement), largest)};
  compare("critic_decision k", H, Obs + Act, &d.k, &ref.k, ks, 1);
  compare("critic_decision improvement", H, Obs + Act, &d.improvement, &ref.improvement, is, 1);
}

CriticCase<23, 4, 128> g_critic_23_4_128;  // the Waypoints guard's shape
CriticCase<23, 4, 64> g_critic_23_4_64;
CriticCase<3, 1, 16> g_critic_3_1_16;  // Pendulum's
CriticCase<5, 6, 24> g_critic_5_6_24;
CriticCase<2, 3, 8> g_critic_2_3_8;
CriticCase<7, 5, 40> g_critic_7_5_40;

template <int Out, int In>
void count(const char* name) {
  float y[2 * Out];
  std::uint32_t two = 0xffffffffu, pair = 0xffffffffu, paired = 0xffffffffu;
  std::uint32_t one = 0xffffffffu, column = 0xffffffffu;
  for (int r = 0; r < 3; ++r) {
    ccge_fw_count_start();
    cm::matvec_bias<Out, In>(g_w, g_b, g_x, y);
    cm::matvec_bias<Out, In>(g_w, g_b, g_x + In, y + Out);
    std::uint32_t n = ccge_fw_count_stop();
    two = n < two ? n : two;
    ccge_fw_count_start();
    cm::matvec2_bias<Out, In>(g_w, g_b, g_x, y);
    n = ccge_fw_count_stop();
    pair = n < pair ? n : pair;
    ccge_fw_count_start();
    cm::paired_matvec_bias<Out, In>(g_w, g_b, g_x_paired, y);
    n = ccge_fw_count_stop();
    paired = n < paired ? n : paired;
    ccge_fw_count_start();
    cm::matvec_bias<Out, In>(g_w, g_b, g_x, y);
    n = ccge_fw_count_stop();
    one = n < one ? n : one;
    ccge_fw_count_start();
    cm::column_pass<Out, In>(g_w, g_b, g_x, y);
    n = ccge_fw_count_stop();
    column = n < column ? n : column;
  }
  const float macs = 2.0f * static_cast<float>(Out * In);
  ccge_fw_write("{\"name\": \"");
  ccge_fw_write(name);
  ccge_fw_write("\", \"macs\": ");
  ccge_fw_write_u32(static_cast<std::uint32_t>(2 * Out * In));
  ccge_fw_write(", \"two_batch1_passes\": ");
  ccge_fw_write_u32(two);
  ccge_fw_write(", \"matvec2_bias\": ");
  ccge_fw_write_u32(pair);
  ccge_fw_write(", \"paired\": ");
  ccge_fw_write_u32(paired);
  ccge_fw_write(", \"per_mac_two_passes\": ");
  ccge_fw_write_f32(static_cast<float>(two) / macs, 3);
  ccge_fw_write(", \"per_mac_matvec2\": ");
  ccge_fw_write_f32(static_cast<float>(pair) / macs, 3);
  ccge_fw_write(", \"per_mac_paired\": ");
  ccge_fw_write_f32(static_cast<float>(paired) / macs, 3);
  ccge_fw_write(", \"batch1_pass\": ");
  ccge_fw_write_u32(one);
  ccge_fw_write(", \"column_pass\": ");
  ccge_fw_write_u32(column);
  ccge_fw_write(", \"per_mac_batch1\": ");
  ccge_fw_write_f32(2.0f * static_cast<float>(one) / macs, 3);
  ccge_fw_write(", \"per_mac_column\": ");
  ccge_fw_write_f32(2.0f * static_cast<float>(column) / macs, 3);
  ccge_fw_write("}\n");
}

}  // namespace

int main() {
  ccge::Rng rng(11);
  test_pair<8, 1>(rng);
  test_pair<8, 2>(rng);
  test_pair<8, 3>(rng);
  test_pair<8, 4>(rng);
  test_pair<8, 5>(rng);
  test_pair<8, 7>(rng);
  test_pair<16, 6>(rng);
  test_pair<24, 23>(rng);
  test_pair<24, 9>(rng);
  test_pair<40, 27>(rng);
  test_pair<64, 64>(rng);
  test_pair<64, 4>(rng);
  test_pair<128, 4>(rng);
  test_pair<128, 23>(rng);
  test_pair<128, 128>(rng);
  test_pair<128, 127>(rng);
  test_head<1>(rng);
  test_head<2>(rng);
  test_head<3>(rng);
  test_head<4>(rng);
  test_head<13>(rng);
  test_head<64>(rng);
  test_head<128>(rng);
  test_relu<8>(rng);
  test_relu<16>(rng);
  test_relu<256>(rng);
  test_critic(g_critic_23_4_128, rng);
  test_critic(g_critic_23_4_64, rng);
  test_critic(g_critic_3_1_16, rng);
  test_critic(g_critic_5_6_24, rng);
  test_critic(g_critic_2_3_8, rng);
  test_critic(g_critic_7_5_40, rng);

  fill(rng, 128, 128);
  count<128, 128>("matvec2/128x128");
  count<64, 64>("matvec2/64x64");
  count<128, 4>("matvec2/128x4");
  count<128, 23>("matvec2/128x23");

  ccge_fw_write("{\"fw_matvec2\": \"summary\", \"failures\": ");
  ccge_fw_write_i32(g_failures);
  ccge_fw_write(", \"worst_error_x1e6\": ");
  ccge_fw_write_f32(g_worst * 1e6f, 3);
  ccge_fw_write("}\n");
  const bool ok = g_failures == 0 && ccge_fw_heap_requests() == 0;
  ccge_fw_write(ok ? "matvec2: PASS\n" : "matvec2: FAIL\n");
  return ok ? 0 : 1;
}
