#include "train_report.hpp"

#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdarg>
#include <type_traits>

#include "ccge_host/file_io.hpp"
#include "json.hpp"
#include "train_sizes.hpp"

namespace ccge::host::train {

namespace {

// A step, or null where it is negative (none).
void step_or_null(Json& j, const char* key, std::int64_t step) {
  if (step >= 0)
    j.integer(key, step);
  else
    j.null(key);
}

// Whether evaluation a ranks above b (best_row's order).
bool ranks_above(const EvalRow& a, const EvalRow& b, bool targets_task) {
  if (targets_task)
    return a.mean_targets > b.mean_targets ||
           (a.mean_targets == b.mean_targets && a.mean_return > b.mean_return);
  return a.mean_return > b.mean_return;
}

void row_json(Json& j, const std::string& name, const EvalRow* row) {
  if (row == nullptr) {
    j.null(name);
    return;
  }
  j.begin(name);
  for_each_field(*row, [&j](const char* k, const auto& v) {
    if constexpr (std::is_floating_point_v<std::remove_cvref_t<decltype(v)>>)
      j.num(k, v);
    else
      j.uinteger(k, v);
  });
  j.end();
}

std::string duration(double s) {
  if (!(s >= 0.0) || s > 1e8) return "--";
  const long long t = std::llround(s);
  if (t >= 3600) return format("%lld:%02lld:%02lld", t / 3600, t / 60 % 60, t % 60);
  return format("%lld:%02lld", t / 60, t % 60);
}

}  // namespace

std::string eval_csv(const std::vector<EvalRow>& rows) {
  std::string out;
  EvalRow header_row;
  bool first = true;
  for_each_field(header_row, [&](const char* name, const auto&) {
    out += first ? "" : ",";
    out += name;
    first = false;
  });
  out += "\n";
  for (const EvalRow& row : rows) {
    first = true;
    for_each_field(row, [&](const char*, const auto& v) {
      out += first ? "" : ",";
      first = false;
      if constexpr (std::is_floating_point_v<std::remove_cvref_t<decltype(v)>>)
        out += std::isfinite(v) ? format("%.9g", v) : std::string("nan");
      else
        out += std::to_string(v);
    });
    out += "\n";
  }
  return out;
}

std::string eval_brief(const EvalRow& r, bool with_targets) {
  std::string s = format("return %.1f", r.mean_return);
  if (with_targets) s += format(", targets %.2f", r.mean_targets);
  s += format(", crash %.2f, guidance %.2f", r.crash_rate, r.guidance_ratio);
  return s;
}

std::string truncate_csv(const std::string& path, const char* header, std::uint64_t rows,
                         std::string& warning) {
  std::vector<std::uint8_t> bytes;
  std::string kept;
  if (!read_file(path, bytes).empty()) {
    if (rows > 0)
      warning = path + " is missing; its first " + std::to_string(rows) +
                " rows (before the checkpoint) are lost";
    kept = header;
  } else {
    // Header line, then `rows` lines.
    std::size_t at = 0;
    std::uint64_t lines = 0;
    while (at < bytes.size() && lines < rows + 1) {
      while (at < bytes.size() && bytes[at] != '\n') ++at;
      if (at < bytes.size()) {
        ++at;
        ++lines;
      }
    }
    kept.assign(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(at));
    if (lines == 0) {
      kept = header;
      lines = 1;
    }
    if (lines < rows + 1)
      warning = path + " holds " + std::to_string(lines - 1) + " rows, the checkpoint " +
                std::to_string(rows) + "; the missing rows are lost";
  }
  return write_file_atomic(path, kept);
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
               duration(eta).c_str(), last_eval_.empty() ? "" : "  | ", last_eval_.c_str());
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

const EvalRow* best_row(const std::vector<EvalRow>& rows, bool targets_task,
                        std::int64_t from_step) {
  const EvalRow* best = nullptr;
  for (const EvalRow& r : rows)
    if (static_cast<std::int64_t>(r.step) >= from_step &&
        (best == nullptr || ranks_above(r, *best, targets_task)))
      best = &r;
  return best;
}

std::string summary_json(const SummaryInfo& i) {
  const RunSettings& s = *i.settings;
  const rl::LearnerConfig& c = *i.learner;
  Json j;
  j.str("tool", "ccge train");
  j.boolean("finished", i.finished);
  j.boolean("interrupted", i.interrupted);
  j.begin("config");
  j.str("task", task_name(s.task));
  j.str("algo", algo_name(s.algo));
  j.str("uncertainty", uncertainty_name(c.uncertainty));
  j.str("oracle_use", oracle_use_name(c.oracle));
  j.flt("lambda", c.lambda);
  j.uinteger("seed", s.seed);
  j.integer("steps", s.total_steps);
  j.integer("hidden", s.hidden);
  j.integer("batch", s.batch);
  j.integer("replay_capacity", kReplayCapacity);
  j.integer("observation_size", i.observation_size);
  j.begin("learner");
  j.flt("gamma", c.gamma);
  j.flt("tau", c.tau);
  j.flt("actor_lr", c.actor_lr);
  j.flt("critic_lr", c.critic_lr);
  j.flt("alpha_lr", c.alpha_lr);
  j.flt("weight_decay", c.weight_decay);
  j.flt("max_grad_norm", c.max_grad_norm);
  j.flt("initial_log_alpha", c.initial_log_alpha);
  j.boolean("learn_alpha", c.learn_alpha);
  j.flt("target_entropy", i.target_entropy);
  j.boolean("target_entropy_is_default", c.target_entropy_is_default);
  j.flt("q_epsilon", c.q_epsilon);
  j.flt("uncertainty_offset_scale", c.uncertainty_offset_scale);
  j.uinteger("seed", c.seed);
  j.end();
  j.begin("training");
  j.integer("learning_starts", s.training.learning_starts);
  j.integer("updates_per_step", s.training.updates_per_step);
  j.integer("random_steps", s.training.random_steps);
  j.uinteger("env_seed", s.training.env_seed);
  j.uinteger("sample_seed", s.training.sample_seed);
  j.end();
  j.integer("eval_every", s.eval_every);
  j.integer("eval_episodes", s.eval_episodes);
  j.integer("checkpoint_every", s.checkpoint_every);
  j.boolean("replay_in_checkpoint", s.replay_in_checkpoint);
  j.end();
  j.integer("steps_done", i.steps_done);
  j.uinteger("sessions", i.sessions);
  step_or_null(j, "resumed_from_step", i.resumed_from);
  j.num("wall_time_s", i.wall_time_s);
  j.num("train_time_s", i.train_time_s);
  j.num("steps_per_second", i.session_steps_per_second);
  if (i.runtime != nullptr) {
    const RuntimeReport& r = *i.runtime;
    j.begin("runtime");
    j.str("mode", r.mode);
    j.num("control_rate_hz", r.control_rate_hz);
    j.uinteger("deadline_misses", r.deadline_misses);
    j.str("control_thread", r.control_thread);
    j.num("steps_per_second", r.steps_per_second);
    j.num("updates_per_second", r.updates_per_second);
    if (r.mode == "two-core") {
      j.str("learner_work", r.learner_work);
      j.integer("max_lead", r.max_lead);
      j.integer("publish_every", r.publish_every);
      j.str("learner_thread", r.learner_thread);
      j.uinteger("parameter_pickups", r.pickups);
      j.uinteger("corrupt_pickups", r.corrupt_pickups);
      j.uinteger("queue_drops", r.queue_drops);
      j.uinteger("lead_waits", r.lead_waits);
      j.uinteger("learner_updates", r.learner_updates);
      j.uinteger("publications", r.publications);
      j.num("mean_parameter_age_updates", r.mean_age_updates);
      j.num("max_parameter_age_updates", r.max_age_updates);
      j.num("mean_parameter_age_us", r.mean_age_us);
      j.num("max_parameter_age_us", r.max_age_us);
      j.num("mean_lag_steps", r.mean_lag_steps);
      j.num("max_lag_steps", r.max_lag_steps);
    }
    j.end();
  }
  j.integer("evaluations", static_cast<long long>(i.rows->size()));
  row_json(j, "final_eval", i.rows->empty() ? nullptr : &i.rows->back());
  row_json(j, "best_eval", best_row(*i.rows, i.targets_task));
  j.begin("paths");
  j.str("dir", i.dir);
  j.str("eval_csv", i.eval_csv);
  j.str("episodes_csv", i.episodes_csv);
  j.str("checkpoint", i.checkpoint);
  step_or_null(j, "checkpoint_step", i.checkpoint_step);
  j.str("policy_bin", i.policy_bin);
  j.str("policy_hpp", i.policy_hpp);
  j.str("plot", i.plot_command);
  j.end();
  j.begin("best_policy");
  step_or_null(j, "step", i.best_policy_step);
  j.integer("tracked_from_step", i.best_tracked_from_step);
  j.str("policy_bin", i.best_policy_bin);
  j.str("policy_hpp", i.best_policy_hpp);
  j.end();
  return j.done();
}

}  // namespace ccge::host::train
