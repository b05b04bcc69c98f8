// The tanh-squashed Gaussian policy of SAC (Haarnoja et al. 2018, appendix C; the CCGE paper's
// actor), over a batch with one sample per column:
//   s   = clamp(raw_log_std, kLogStdMin, kLogStdMax),  sigma = exp(s)
//   u   = mean + sigma * eps,   eps ~ N(0, 1) (reparameterisation)
//   a   = tanh(u)
//   log pi(a) = sum_i [ -eps_i^2 / 2 - s_i - log(2 pi) / 2 - log(1 - tanh(u_i)^2) ]
// with log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)), stable for large |u|.
// backward() turns dL/da and dL/dlog pi into dL/dmean and dL/draw_log_std (eps held fixed):
//   dlog pi/du = 2 tanh(u),  du/dmean = 1,  du/ds = sigma eps,  dlog pi/ds |explicit = -1,
// and no gradient reaches raw_log_std where the clamp is active.
#pragma once

#include "ccge/eigen.hpp"

namespace ccge::rl {

template <typename T, int ActSize, int Batch>
struct SquashedGaussian {
  static constexpr T kLogStdMin = T(-20);
  static constexpr T kLogStdMax = T(2);

  using Matrix = Eigen::Matrix<T, ActSize, Batch>;
  using Row = Eigen::Matrix<T, 1, Batch>;

  Matrix action;                               // a = tanh(u)
  Matrix pre_tanh;                             // u
  Matrix sigma;                                // exp(clamped log std)
  Matrix noise;                                // eps
  Eigen::Array<bool, ActSize, Batch> clamped;  // where the log-std clamp is active
  Row log_prob;                                // log pi(a | s) per sample

  // Forward pass with given noise (draw it from ccge::Rng::normal()).
  template <typename DM, typename DS, typename DE>
  void forward(const Eigen::MatrixBase<DM>& mean, const Eigen::MatrixBase<DS>& raw_log_std,
               const Eigen::MatrixBase<DE>& eps) noexcept {
    constexpr T kHalfLog2Pi = T(0.91893853320467274178);
    constexpr T kLog2 = T(0.69314718055994530942);
    noise = eps;
    clamped = raw_log_std.array() < kLogStdMin || raw_log_std.array() > kLogStdMax;
    const Matrix s = raw_log_std.cwiseMax(kLogStdMin).cwiseMin(kLogStdMax);
    sigma = s.array().exp().matrix();
    pre_tanh = mean + sigma.cwiseProduct(noise);
    action = pre_tanh.array().tanh().matrix();
    // softplus(-2u) = max(-2u, 0) + log1p(exp(-|2u|))
    const auto two_u = (T(2) * pre_tanh.array()).eval();
    const auto softplus_m2u = ((-two_u).max(T(0)) + (-two_u.abs()).exp().log1p()).eval();
    const auto log_one_minus_tanh2 = (T(2) * (kLog2 - pre_tanh.array() - softplus_m2u)).eval();
    log_prob = (T(-0.5) * noise.array().square() - s.array() - kHalfLog2Pi - log_one_minus_tanh2)
                   .matrix()
                   .colwise()
                   .sum();
  }

  // dL/dmean and dL/draw_log_std from dL/da (ActSize x Batch) and dL/dlog pi (1 x Batch).
  template <typename DA, typename DL>
  void backward(const Eigen::MatrixBase<DA>& d_action, const Eigen::MatrixBase<DL>& d_log_prob,
                Matrix& d_mean, Matrix& d_raw_log_std) const noexcept {
    const Matrix d_logp = d_log_prob.replicate(ActSize, 1);
    // dL/du = dL/da (1 - a^2) + dL/dlogp * 2 tanh(u)
    d_mean = (d_action.array() * (T(1) - action.array().square()) +
              d_logp.array() * T(2) * action.array())
                 .matrix();
    d_raw_log_std = (d_mean.array() * sigma.array() * noise.array() - d_logp.array()).matrix();
    d_raw_log_std = clamped.select(Matrix::Zero(), d_raw_log_std);
  }
};

}  // namespace ccge::rl
