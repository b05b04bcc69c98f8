// Finite-difference helpers shared by the gradient tests.
#pragma once

#include <cmath>

namespace ccge::test {

// ||a - b|| / max(||a|| + ||b||, tiny): the usual gradient-check relative error.
struct RelativeError {
  double diff2 = 0.0, a2 = 0.0, b2 = 0.0;
  void add(double a, double b) {
    diff2 += (a - b) * (a - b);
    a2 += a * a;
    b2 += b * b;
  }
  double value() const {
    const double denom = std::sqrt(a2) + std::sqrt(b2);
    return denom < 1e-30 ? 0.0 : std::sqrt(diff2) / denom;
  }
};

// Central difference of f at x[i] with step h, restoring x[i].
template <typename T, typename F>
double central_difference(T* x, int i, T h, F&& f) {
  const T saved = x[i];
  x[i] = saved + h;
  const double plus = static_cast<double>(f());
  x[i] = saved - h;
  const double minus = static_cast<double>(f());
  x[i] = saved;
  return (plus - minus) / (2.0 * static_cast<double>(h));
}

}  // namespace ccge::test
