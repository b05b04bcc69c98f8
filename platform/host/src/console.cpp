#include "console.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>

#include "text.hpp"

namespace ccge::host::train {

std::string eval_brief(const EvalRow& r, bool with_targets) {
  std::string s = format("return %.1f", r.mean_return);
  if (with_targets) s += format(", targets %.2f", r.mean_targets);
  s += format(", crash %.2f, guidance %.2f", r.crash_rate, r.guidance_ratio);
  return s;
}

std::string duration_text(double s) {
  if (!(s >= 0.0) || s > 1e8) return "--";
  const long long t = std::llround(s);
  if (t >= 3600) return format("%lld:%02lld:%02lld", t / 3600, t / 60 % 60, t % 60);
  return format("%lld:%02lld", t / 60, t % 60);
}

Progress::Progress(std::int64_t total_steps, bool with_targets)
    : total_(total_steps), with_targets_(with_targets), tty_(::isatty(STDERR_FILENO) == 1) {}

void Progress::tick(std::int64_t step, double session_steps_per_second) {
  if (!tty_) return;
  const auto now = std::chrono::steady_clock::now();
  if (drawn_ && now - last_draw_ < std::chrono::milliseconds(200)) return;
  if (last_step_ >= 0 && step > last_step_) {
    const double dt = std::chrono::duration<double>(now - last_draw_).count();
    const double rate = static_cast<double>(step - last_step_) / dt;
    rate_ = rate_ > 0.0 ? 0.8 * rate_ + 0.2 * rate : rate;
  }
  last_draw_ = now;
  last_step_ = step;
  draw(step, rate_ > 0.0 ? rate_ : session_steps_per_second);
}

void Progress::draw(std::int64_t step, double sps) {
  constexpr int kWidth = 24;
  const double frac = total_ > 0 ? static_cast<double>(step) / static_cast<double>(total_) : 1.0;
  const int filled = static_cast<int>(frac * kWidth);
  std::string bar(static_cast<std::size_t>(filled < 0 ? 0 : (filled > kWidth ? kWidth : filled)),
                  '#');
  bar.resize(kWidth, '.');
  const double eta = sps > 0 ? static_cast<double>(total_ - step) / sps : -1.0;
  std::fprintf(stderr, "\r[%s] %3.0f%% %lld/%lld  %.0f steps/s  ETA %s%s%s\033[K", bar.c_str(),
               100.0 * frac, static_cast<long long>(step), static_cast<long long>(total_), sps,
               duration_text(eta).c_str(), last_eval_.empty() ? "" : "  | ", last_eval_.c_str());
  std::fflush(stderr);
  drawn_ = true;
}

void Progress::evaluation(const EvalRow& row, std::int64_t total_steps) {
  total_ = total_steps;
  last_eval_ = format("eval@%llu: ", static_cast<unsigned long long>(row.step)) +
               eval_brief(row, with_targets_);
  if (tty_) {
    draw(static_cast<std::int64_t>(row.step), rate_ > 0.0 ? rate_ : row.steps_per_second);
  } else {
    std::fprintf(
        stderr, "step %llu/%lld (%.0f%%)  %.0f steps/s  %s, alpha %.3g\n",
        static_cast<unsigned long long>(row.step), static_cast<long long>(total_),
        total_ > 0 ? 100.0 * static_cast<double>(row.step) / static_cast<double>(total_) : 100.0,
        row.steps_per_second, eval_brief(row, with_targets_).c_str(), row.alpha);
    std::fflush(stderr);
  }
}

void Progress::finish() {
  if (tty_ && drawn_) {
    std::fputc('\n', stderr);
    std::fflush(stderr);
  }
  drawn_ = false;
}

}  // namespace ccge::host::train
