// Per-step latency of the control loop and the throughput of training, in the
// runtime's modes, with the learner idle and busy.
//
// The control step: QuadX-Hover with the hover PID oracle and the CCGE rollout decision of a
// 64-unit learner (batch 64), through ccge::rl::TrainingLoop's control half: parameter pick-up
// at the step boundary (two-core), oracle, policy.act (actor plus the critics' decision), the
// simulator step, and the hand-over of the transition.
//
//   two-core     the control thread (core 0) runs ccge::host::TwoCoreTraining::step(); the
//                learner thread (core 1) stores the transitions (idle: StoreOnly) or also
//                updates continuously and publishes after every update (busy: Free)
//   single-core  one thread (core 0): the control step, then the learner's work for it
//                (idle: store the transition; busy: store it and run one update)
//   two-core locked (throughput only): the learner locked to one update per step, as
//                `ccge train --runtime two-core` trains by default
//
//   bench_control_latency [--steps N] [--rate HZ]... [--mode two-core|single-core|both|pacer-only]
//                         [--learner idle|busy|both] [--rt-priority P] [--no-pin]
//                         [--publish-every K] [--spin-us US] [--out FILE] [--history FILE]
//                         [--commit SHA]
//
// --rate 0 (the default) runs as fast as possible; a positive rate paces the loop on absolute
// deadlines and counts deadline misses; --spin-us makes the pacer spin for the last US
// microseconds before each deadline instead of sleeping through them (ccge_host/runtime.hpp).
// Prints one JSON document per line (also written to --out, and appended to --history, a
// JSON-lines file that scripts/bench_history.py compares and plots): per run the latency
// percentiles (p50, p90, p99, p99.9, max, in ns) of the control path (decision, simulator step,
// hand-over) over every step including episode resets, again without the reset steps, of the
// step boundary's parameter pick-up (two-core: the copy of a new publication into the acting
// copy, taken before the control path as a controller takes it before reading its sensors) and
// of both together; a log-spaced histogram of the control path, deadline misses, control steps
// and learner updates per second and their sum, the age of the parameters acted with (learner
// updates and microseconds since their publication), queue drops, the hypervisor's steal time
// and the threads' placement.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ccge/control/quadx_oracle.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge/rl/training.hpp"
#include "ccge_host/fp_env.hpp"
#include "ccge_host/runtime.hpp"
#include "ccge_host/two_core_training.hpp"
#include "ccge_sim/quadx_tasks.hpp"

namespace {

using Hover = ccge::sim::QuadXHover;
using Oracle = ccge::control::QuadXPidOracle;
using Learner = ccge::rl::Learner<float, Hover::kObservationSize, 4, 64, 64>;
using Loop = ccge::rl::TrainingLoop<Hover, Oracle, Learner, 100000>;
using TwoCoreRuntime = ccge::host::TwoCoreTraining<Loop, 4096>;
using ccge::host::LearnerWork;

struct Options {
  long steps = 100000;
  std::vector<double> rates;
  bool two_core = true, single_core = true, pacer_only = false;
  bool idle = true, busy = true;
  int rt_priority = 0;  // SCHED_FIFO priority of the control thread; 0: do not ask
  bool pin = true;
  int publish_every = 1;
  long spin_us = 0;  // paced runs: spin this long before each deadline instead of sleeping
  std::string out, history;
  std::string commit = "unknown";
};

// Pacer-only: the control thread paced with an empty step, the floor of the platform (what
// deadline misses the machine causes with no work at all).
enum class Mode { TwoCore, SingleCore, TwoCoreLocked, PacerOnly };
const char* mode_name(Mode m) {
  return m == Mode::TwoCore         ? "two-core"
         : m == Mode::SingleCore    ? "single-core"
         : m == Mode::TwoCoreLocked ? "two-core-locked"
                                    : "pacer-only";
}

// Everything one run needs, allocated once before the loop.
struct Rig {
  Hover env;
  Oracle oracle{1.0f / 40.0f, ccge::control::QuadXOracleGains::hover()};
  std::unique_ptr<Learner> learner = std::make_unique<Learner>(ccge::rl::LearnerConfig{});
  std::unique_ptr<Loop> loop = std::make_unique<Loop>(env, oracle, *learner, training());
  std::unique_ptr<Learner> policy = std::make_unique<Learner>(*learner);
  static ccge::rl::TrainingConfig training() {
    ccge::rl::TrainingConfig t;
    t.learning_starts = 1000;
    return t;
  }
};

// Time the hypervisor ran something else on the given CPU (the "steal" column of /proc/stat,
// in milliseconds; -1 where unknown). On a virtual machine, a vCPU that is not running cannot
// meet a deadline whatever its priority: the runs report how much of that happened.
double read_steal_ms(int cpu) {
  std::ifstream f("/proc/stat");
  const std::string tag = "cpu" + std::to_string(cpu);
  std::string line;
  while (std::getline(f, line)) {
    std::istringstream in(line);
    std::string name;
    in >> name;
    if (name != tag) continue;
    double v[8] = {};
    for (double& x : v) in >> x;
    return in ? v[7] * 1000.0 / 100.0 : -1.0;  // USER_HZ is 100 on Linux
  }
  return -1.0;
}

// Log-spaced latency histogram: 25 bins per decade from 100 ns to 10 s.
struct Histogram {
  static constexpr double kFirstEdgeNs = 100.0;
  static constexpr int kBinsPerDecade = 25, kBins = 8 * kBinsPerDecade;
  std::vector<std::uint64_t> counts = std::vector<std::uint64_t>(kBins + 1, 0);  // + overflow
  void add(std::int64_t ns) {
    const double x = static_cast<double>(std::max<std::int64_t>(ns, 1));
    const double b = std::floor(std::log10(x / kFirstEdgeNs) * kBinsPerDecade);
    const int i = b < 0 ? 0 : b >= kBins ? kBins : static_cast<int>(b);
    ++counts[static_cast<std::size_t>(i)];
  }
};

struct Result {
  Mode mode;
  bool busy;
  double rate;
  std::vector<std::int64_t> latency_ns;  // the control path: decision, env step, hand-over
  std::vector<std::int64_t> pickup_ns;   // the step boundary's parameter pick-up (two-core)
  std::vector<std::uint8_t> reset_step;  // 1 where the step began a new episode
  std::uint64_t misses = 0, skipped_periods = 0;
  std::int64_t worst_lateness_ns = 0, worst_wakeup_ns = 0;
  double seconds = 0.0;
  std::uint64_t updates = 0, episodes = 0;
  ccge::host::TwoCoreStats two{};
  ccge::host::ThreadSetup control_setup{};
  double steal_ms[2] = {0.0, 0.0};  // during the run, CPUs 0 and 1
};

void control_loop(const Options& opt, Rig& rig, TwoCoreRuntime* two, bool busy, double rate,
                  Result& r) {
  r.control_setup = ccge::host::setup_current_thread(opt.pin ? 0 : -1, opt.rt_priority);
  ccge::host::enable_flush_to_zero();
  ccge::Rng random_actions(11);
  r.latency_ns.assign(static_cast<std::size_t>(opt.steps), 0);
  r.pickup_ns.assign(static_cast<std::size_t>(opt.steps), 0);
  r.reset_step.assign(static_cast<std::size_t>(opt.steps), 0);
  ccge::host::Pacer pacer(rate > 0.0 ? static_cast<std::int64_t>(std::llround(1e9 / rate)) : 1,
                          opt.spin_us * 1000);
  bool begins_episode = true;
  Loop::Transition t;
  const std::int64_t t_begin = ccge::host::monotonic_ns();
  if (rate > 0.0) pacer.start();
  for (long step = 0; step < opt.steps; ++step) {
    if (rate > 0.0) pacer.wait();
    if (two != nullptr) two->wait_for_lead();  // locked: the wait is not part of the step
    const std::int64_t tb = ccge::host::monotonic_ns();
    if (two != nullptr) two->begin_step();  // the pick-up, timed apart
    const std::int64_t t0 = ccge::host::monotonic_ns();
    r.pickup_ns[static_cast<std::size_t>(step)] = t0 - tb;
    if (r.mode == Mode::PacerOnly) {
      r.latency_ns[static_cast<std::size_t>(step)] = ccge::host::monotonic_ns() - t0;
      continue;
    }
    const bool ended = two != nullptr ? two->control_step()
                                      : rig.loop->act_and_step(*rig.learner, random_actions, t);
    const std::int64_t t1 = ccge::host::monotonic_ns();
    r.latency_ns[static_cast<std::size_t>(step)] = t1 - t0;
    r.reset_step[static_cast<std::size_t>(step)] = begins_episode ? 1 : 0;
    begins_episode = ended;
    r.episodes += ended ? 1 : 0;
    if (two == nullptr) {  // single-core: the learner's share of the step, after it
      rig.loop->store(t);
      if (busy && rig.loop->ready_to_update()) {
        rig.loop->update_once();
        ++r.updates;
      }
    }
  }
  r.seconds = static_cast<double>(ccge::host::monotonic_ns() - t_begin) * 1e-9;
  r.misses = pacer.misses();
  r.skipped_periods = pacer.skipped_periods();
  r.worst_lateness_ns = pacer.worst_lateness_ns();
  r.worst_wakeup_ns = pacer.worst_wakeup_ns();
}

Result run(const Options& opt, Mode mode, bool busy, double rate) {
  auto rig = std::make_unique<Rig>();
  Result r;
  r.mode = mode;
  r.busy = busy;
  r.rate = rate;
  std::unique_ptr<TwoCoreRuntime> two;
  if (mode == Mode::TwoCore || mode == Mode::TwoCoreLocked) {
    ccge::host::TwoCoreOptions o;
    o.work = mode == Mode::TwoCoreLocked ? LearnerWork::Locked
             : busy                      ? LearnerWork::Free
                                         : LearnerWork::StoreOnly;
    o.publish_every = opt.publish_every;
    o.learner_core = opt.pin ? 1 : -1;
    two = std::make_unique<TwoCoreRuntime>(*rig->loop, *rig->learner, *rig->policy, o);
    two->start();
  }
  // The control loop on a thread of its own (pinned, possibly real-time), like the runtime's.
  const double steal0 = read_steal_ms(0), steal1 = read_steal_ms(1);
  std::thread control([&] { control_loop(opt, *rig, two.get(), busy, rate, r); });
  control.join();
  r.steal_ms[0] = steal0 < 0 ? -1.0 : read_steal_ms(0) - steal0;
  r.steal_ms[1] = steal1 < 0 ? -1.0 : read_steal_ms(1) - steal1;
  if (two != nullptr) {
    two->stop();
    r.two = two->stats();
    r.updates = r.two.updates;
  }
  return r;
}

std::int64_t percentile(const std::vector<std::int64_t>& sorted, double q) {
  if (sorted.empty()) return 0;
  const double rank = std::ceil(q * static_cast<double>(sorted.size()));
  const std::size_t i = rank < 1.0 ? 0 : static_cast<std::size_t>(rank) - 1;
  return sorted[std::min(i, sorted.size() - 1)];
}

std::string json_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (static_cast<unsigned char>(c) >= 0x20) o += c;
  }
  return o;
}

std::string cpu_name() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(colon + 2);
    }
  return "unknown";
}

std::string percentiles_json(const std::vector<std::int64_t>& v) {
  double mean = 0.0;
  for (std::int64_t x : v) mean += static_cast<double>(x);
  mean /= static_cast<double>(std::max<std::size_t>(1, v.size()));
  std::ostringstream q;
  q << "{\"p50\": " << percentile(v, 0.5) << ", \"p90\": " << percentile(v, 0.9)
    << ", \"p99\": " << percentile(v, 0.99) << ", \"p99.9\": " << percentile(v, 0.999)
    << ", \"max\": " << (v.empty() ? 0 : v.back()) << ", \"mean\": " << std::llround(mean) << "}";
  return q.str();
}

struct Summary {
  std::string json;
  std::int64_t p999 = 0;
  double combined = 0.0;
};

Summary describe_run(const Result& r) {
  std::vector<std::int64_t> sorted = r.latency_ns, no_reset, pickup = r.pickup_ns, cycle;
  cycle.reserve(sorted.size());
  for (std::size_t i = 0; i < sorted.size(); ++i) cycle.push_back(sorted[i] + pickup[i]);
  std::sort(pickup.begin(), pickup.end());
  std::sort(cycle.begin(), cycle.end());
  no_reset.reserve(sorted.size());
  Histogram h;
  for (std::size_t i = 0; i < sorted.size(); ++i) {
    h.add(sorted[i]);
    if (r.reset_step[i] == 0) no_reset.push_back(sorted[i]);
  }
  std::sort(sorted.begin(), sorted.end());
  std::sort(no_reset.begin(), no_reset.end());
  std::size_t last = h.counts.size();
  while (last > 0 && h.counts[last - 1] == 0) --last;
  char csetup[256], lsetup[256];
  ccge::host::describe(r.control_setup, csetup, sizeof csetup);
  ccge::host::describe(r.two.learner_thread, lsetup, sizeof lsetup);
  const double steps_per_s = static_cast<double>(r.latency_ns.size()) / std::max(1e-9, r.seconds);
  const double updates_per_s = static_cast<double>(r.updates) / std::max(1e-9, r.seconds);

  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(3);
  o << "{\"mode\": \"" << mode_name(r.mode) << "\", \"learner\": \"" << (r.busy ? "busy" : "idle")
    << "\", \"rate_hz\": " << r.rate << ", \"steps\": " << r.latency_ns.size()
    << ", \"latency_ns\": " << percentiles_json(sorted)
    << ", \"latency_ns_without_resets\": " << percentiles_json(no_reset)
    << ", \"pickup_ns\": " << percentiles_json(pickup)
    << ", \"step_with_pickup_ns\": " << percentiles_json(cycle)
    << ", \"deadline_misses\": " << r.misses << ", \"skipped_periods\": " << r.skipped_periods
    << ", \"worst_lateness_ns\": " << r.worst_lateness_ns
    << ", \"worst_wakeup_ns\": " << r.worst_wakeup_ns << ", \"seconds\": " << r.seconds
    << ", \"control_steps_per_s\": " << steps_per_s
    << ", \"learner_updates_per_s\": " << updates_per_s
    << ", \"combined_per_s\": " << steps_per_s + updates_per_s
    << ", \"learner_updates\": " << r.updates << ", \"episodes\": " << r.episodes
    << ", \"steal_ms\": [" << r.steal_ms[0] << ", " << r.steal_ms[1] << "]";
  if (r.mode == Mode::TwoCore || r.mode == Mode::TwoCoreLocked)
    o << ", \"transitions_delivered\": " << r.two.transitions
      << ", \"queue_drops\": " << r.two.queue_drops << ", \"parameter_pickups\": " << r.two.pickups
      << ", \"corrupt_pickups\": " << r.two.corrupt
      << ", \"parameter_age_updates\": {\"mean\": " << r.two.mean_age_updates
      << ", \"max\": " << r.two.max_age_updates << "}"
      << ", \"parameter_age_us\": {\"mean\": " << r.two.mean_age_us
      << ", \"max\": " << r.two.max_age_us << "}"
      << ", \"lag_steps\": {\"mean\": " << r.two.mean_lag_steps
      << ", \"max\": " << r.two.max_lag_steps << "}"
      << ", \"learner_thread\": \"" << json_escape(lsetup) << "\"";
  o << ", \"control_thread\": \"" << json_escape(csetup)
    << "\", \"histogram\": {\"first_edge_ns\": " << Histogram::kFirstEdgeNs
    << ", \"bins_per_decade\": " << Histogram::kBinsPerDecade << ", \"counts\": [";
  for (std::size_t i = 0; i < last; ++i) o << (i ? "," : "") << h.counts[i];
  o << "]}}";
  std::fprintf(stderr,
               "%-15s learner %s, rate %5.0f Hz: p50 %6lld ns, p99 %7lld ns, p99.9 %8lld ns, "
               "max %9lld ns, misses %llu; %.0f steps/s + %.0f updates/s; steal %.0f/%.0f ms\n",
               mode_name(r.mode), r.busy ? "busy" : "idle", r.rate,
               static_cast<long long>(percentile(sorted, 0.5)),
               static_cast<long long>(percentile(sorted, 0.99)),
               static_cast<long long>(percentile(sorted, 0.999)),
               static_cast<long long>(sorted.empty() ? 0 : sorted.back()),
               static_cast<unsigned long long>(r.misses), steps_per_s, updates_per_s, r.steal_ms[0],
               r.steal_ms[1]);
  return {o.str(), percentile(sorted, 0.999), steps_per_s + updates_per_s};
}

int usage(const char* msg) {
  std::fprintf(
      stderr,
      "bench_control_latency: %s\nusage: bench_control_latency [--steps N] "
      "[--rate HZ]... [--mode two-core|single-core|both|pacer-only] [--learner idle|busy|both] "
      "[--rt-priority P] [--no-pin] [--publish-every K] [--spin-us US] [--out FILE] "
      "[--history FILE] "
      "[--commit SHA]\n",
      msg);
  return 2;
}

bool append_line(const std::string& path, const std::string& line) {
  std::ofstream f(path, std::ios::app);
  f << line << '\n';
  return static_cast<bool>(f);
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    if (a == "--steps") {
      const char* v = value();
      if (v == nullptr || (opt.steps = std::strtol(v, nullptr, 10)) < 1 || opt.steps > 100000000)
        return usage("--steps needs a count in [1, 1e8]");
    } else if (a == "--rate") {
      const char* v = value();
      const double r = v != nullptr ? std::strtod(v, nullptr) : -1.0;
      if (!(r >= 0.0 && r <= 1e6)) return usage("--rate needs a frequency in [0, 1e6] Hz");
      opt.rates.push_back(r);
    } else if (a == "--mode" || a == "--learner") {
      const char* v = value();
      const std::string s = v != nullptr ? v : "";
      if (a == "--mode") {
        if (s != "two-core" && s != "single-core" && s != "both" && s != "pacer-only")
          return usage("--mode is two-core, single-core, both or pacer-only");
        opt.two_core = s == "two-core" || s == "both";
        opt.single_core = s == "single-core" || s == "both";
        opt.pacer_only = s == "pacer-only";
      } else {
        if (s != "idle" && s != "busy" && s != "both")
          return usage("--learner is idle, busy or both");
        opt.idle = s != "busy";
        opt.busy = s != "idle";
      }
    } else if (a == "--rt-priority") {
      const char* v = value();
      if (v == nullptr) return usage("--rt-priority needs a value (0: do not ask)");
      opt.rt_priority = static_cast<int>(std::strtol(v, nullptr, 10));
    } else if (a == "--no-pin") {
      opt.pin = false;
    } else if (a == "--publish-every") {
      const char* v = value();
      if (v == nullptr || (opt.publish_every = static_cast<int>(std::strtol(v, nullptr, 10))) < 1)
        return usage("--publish-every needs a count >= 1");
    } else if (a == "--spin-us") {
      const char* v = value();
      if (v == nullptr || (opt.spin_us = std::strtol(v, nullptr, 10)) < 0 || opt.spin_us > 1000000)
        return usage("--spin-us needs microseconds in [0, 1e6]");
    } else if (a == "--out" || a == "--history" || a == "--commit") {
      const char* v = value();
      if (v == nullptr) return usage((a + " needs a value").c_str());
      (a == "--out" ? opt.out : a == "--history" ? opt.history : opt.commit) = v;
    } else {
      return usage(("unknown argument " + a).c_str());
    }
  }
  if (opt.rates.empty()) opt.rates.push_back(0.0);
  const int lock_error = ccge::host::lock_memory();

  std::ostringstream runs;
  std::ostringstream ratios;
  bool first = true;
  const auto add = [&](const Summary& s) {
    runs << (first ? "" : ", ") << s.json;
    first = false;
  };
  bool first_ratio = true;
  double single_combined = 0.0, free_combined = 0.0;  // busy, free-running
  for (double rate : opt.rates) {
    if (opt.pacer_only) add(describe_run(run(opt, Mode::PacerOnly, false, rate)));
    for (Mode mode : {Mode::TwoCore, Mode::SingleCore}) {
      if ((mode == Mode::TwoCore && !opt.two_core) ||
          (mode == Mode::SingleCore && !opt.single_core))
        continue;
      std::int64_t idle_p999 = 0, busy_p999 = 0;
      for (bool busy : {false, true}) {
        if ((busy && !opt.busy) || (!busy && !opt.idle)) continue;
        const Summary s = describe_run(run(opt, mode, busy, rate));
        add(s);
        (busy ? busy_p999 : idle_p999) = s.p999;
        if (busy && rate == 0.0)
          (mode == Mode::TwoCore ? free_combined : single_combined) = s.combined;
      }
      if (idle_p999 > 0 && busy_p999 > 0) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "%s\"p999_busy_over_idle/%s/%g\": %.3f",
                      first_ratio ? "" : ", ", mode_name(mode), rate,
                      static_cast<double>(busy_p999) / static_cast<double>(idle_p999));
        ratios << buf;
        first_ratio = false;
      }
    }
  }
  // Training throughput (environment steps plus updates per second), free-running: single
  // core against two cores, the learner free and locked to one update per step.
  if (single_combined > 0.0 && free_combined > 0.0) {
    const Summary locked = describe_run(run(opt, Mode::TwoCoreLocked, true, 0.0));
    add(locked);
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%s\"throughput_two_core_free_over_single\": %.3f, "
                  "\"throughput_two_core_locked_over_single\": %.3f",
                  first_ratio ? "" : ", ", free_combined / single_combined,
                  locked.combined / single_combined);
    ratios << buf;
  }

  std::ostringstream doc;
  doc << "{\"benchmark\": \"control_latency\", \"time\": " << std::time(nullptr)
      << ", \"commit\": \"" << json_escape(opt.commit) << "\", \"compiler\": \""
      << json_escape(__VERSION__) << "\", \"flags\": \"" << json_escape(CCGE_BUILD_FLAGS)
      << "\", \"cpu\": \"" << json_escape(cpu_name())
      << "\", \"usable_cores\": " << ccge::host::usable_cores()
      << ", \"memory_locked\": " << (lock_error == 0 ? "true" : "false")
      << ", \"task\": \"QuadX-Hover\", \"hidden\": 64, \"batch\": 64, \"parameter_floats\": "
      << Learner::kRolloutParams << ", \"steps\": " << opt.steps
      << ", \"rt_priority\": " << opt.rt_priority << ", \"spin_us\": " << opt.spin_us
      << ", \"ratios\": {" << ratios.str() << "}, \"runs\": [" << runs.str() << "]}";
  const std::string line = doc.str();
  std::puts(line.c_str());
  if (!opt.out.empty()) {
    std::ofstream f(opt.out);
    f << line << '\n';
    if (!f) {
      std::fprintf(stderr, "bench_control_latency: cannot write %s\n", opt.out.c_str());
      return 1;
    }
  }
  if (!opt.history.empty() && !append_line(opt.history, line)) {
    std::fprintf(stderr, "bench_control_latency: cannot append to %s\n", opt.history.c_str());
    return 1;
  }
  return 0;
}
