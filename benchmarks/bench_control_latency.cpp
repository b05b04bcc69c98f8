// Per-step latency of the control loop (issue 5), alone and with the learner busy on the other
// core. The control thread (core 0) runs QuadX-Hover steps with the hover PID oracle and the
// CCGE rollout decision of a 64-unit learner (ccge::rl::Learner::act), picks up parameters from
// the learner through the snapshot at each step boundary and hands each transition to the
// learner through the SPSC queue; the learner thread (core 1) drains the queue into its replay
// store and, in the "busy" runs, updates continuously and publishes after every update.
//
//   bench_control_latency [--steps N] [--rate HZ]... [--rt-priority P] [--no-pin]
//                         [--publish-every K] [--out FILE] [--commit SHA]
//
// --rate 0 (the default) runs as fast as possible; a positive rate paces the loop on absolute
// deadlines and reports deadline misses. Each rate runs twice: learner idle, learner busy.
// Prints one JSON document (also written to --out): per run the latency percentiles (p50, p90,
// p99, p99.9, max, in ns, over every step including episode resets and parameter pick-ups,
// and again over the steps that did not reset the task),
// deadline misses, learner updates per second, the age of the parameters the steps acted with
// (in learner updates and microseconds), queue drops and the threads' placement.
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ccge/control/quadx_oracle.hpp"
#include "ccge/rl/learner.hpp"
#include "ccge/rl/training.hpp"
#include "ccge/runtime/snapshot.hpp"
#include "ccge/runtime/spsc_queue.hpp"
#include "ccge_host/fp_env.hpp"
#include "ccge_host/runtime.hpp"
#include "ccge_sim/quadx_tasks.hpp"

namespace {

using Hover = ccge::sim::QuadXHover;
constexpr int kObs = Hover::kObservationSize;
constexpr int kAct = 4;
using Learner = ccge::rl::Learner<float, kObs, kAct, 64, 64>;
constexpr std::size_t kActorFloats = Learner::Actor::kParams;
constexpr std::size_t kCriticFloats = Learner::Critic::kParams;
constexpr std::size_t kParamFloats = kActorFloats + Learner::kCritics * kCriticFloats;
using ParamSnapshot = ccge::runtime::Snapshot<kParamFloats>;

struct Transition {
  Learner::Observation obs, next_obs;
  Learner::Action action, oracle_action;
  float reward;
  bool terminated, truncated;
};
using TransitionQueue = ccge::runtime::SpscQueue<Transition, 4096>;
using Replay = Learner::Replay<100000>;

struct Options {
  long steps = 100000;
  std::vector<double> rates;
  int rt_priority = 0;  // SCHED_FIFO priority of the control thread; 0: do not ask
  bool pin = true;
  int publish_every = 1;
  std::string out;
  std::string commit = "unknown";
};

struct Shared {
  TransitionQueue queue;
  ParamSnapshot snapshot;
  std::atomic<bool> stop{false};
  std::atomic<bool> learner_ready{false};
  std::atomic<std::uint32_t> learner_updates{0};  // low 32 bits of the learner's update count
};

struct LearnerReport {
  ccge::host::ThreadSetup setup;
  std::uint64_t updates = 0;
  std::uint64_t transitions = 0;
  double seconds = 0.0;
};

// The learner side: drain transitions into the replay store; when busy, update and publish.
void learner_thread(Shared& sh, const Options& opt, bool busy, int core, LearnerReport& rep) {
  // The learner is background work: never real-time (on a flight controller it is the
  // low-priority side as well).
  rep.setup = ccge::host::setup_current_thread(core, 0);
  ccge::host::enable_flush_to_zero();
  auto learner = std::make_unique<Learner>(ccge::rl::LearnerConfig{});
  auto replay = std::make_unique<Replay>();
  auto sample = std::make_unique<Learner::Sample>();
  ccge::Rng rng(7);
  const auto gather = [&](float* d) {
    std::memcpy(d, learner->actor().data(), sizeof(float) * kActorFloats);
    for (int c = 0; c < Learner::kCritics; ++c)
      std::memcpy(d + kActorFloats + static_cast<std::size_t>(c) * kCriticFloats,
                  learner->critic(c).data(), sizeof(float) * kCriticFloats);
  };
  sh.learner_ready.store(true, std::memory_order_release);
  const std::int64_t t0 = ccge::host::monotonic_ns();
  while (!sh.stop.load(std::memory_order_relaxed)) {
    const std::size_t n = sh.queue.consume([&](const Transition& t) {
      replay->insert(t.obs, t.action, t.oracle_action, t.reward, t.next_obs, t.terminated,
                     t.truncated);
    });
    rep.transitions += n;
    if (busy && replay->size() >= 1000) {
      replay->sample(rng, *sample);
      learner->update(*sample);
      ++rep.updates;
      sh.learner_updates.store(static_cast<std::uint32_t>(rep.updates), std::memory_order_relaxed);
      if (rep.updates % static_cast<std::uint64_t>(opt.publish_every) == 0)
        sh.snapshot.publish(rep.updates, static_cast<std::uint64_t>(ccge::host::monotonic_ns()),
                            gather);
    } else if (n == 0) {
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
  }
  rep.seconds = static_cast<double>(ccge::host::monotonic_ns() - t0) * 1e-9;
}

struct Stats {
  double mean = 0.0;
  double max = 0.0;
  std::uint64_t n = 0;
  void add(double x) {
    mean += (x - mean) / static_cast<double>(++n);
    max = std::max(max, x);
  }
};

struct ControlReport {
  ccge::host::ThreadSetup setup;
  std::vector<std::int64_t> latency_ns;
  std::vector<std::uint8_t> reset_step;  // 1 where the step ended an episode and reset the task
  std::uint64_t pickups = 0, corrupt = 0, episodes = 0, oracle_steps = 0;
  std::uint64_t misses = 0, skipped_periods = 0;
  std::int64_t worst_lateness_ns = 0, worst_wakeup_ns = 0;
  Stats age_updates, age_us;
  double seconds = 0.0;
};

// The control side: one step = parameter pick-up, oracle, CCGE decision, simulator step,
// transition hand-over (and an episode reset when one ends).
void control_thread(Shared& sh, const Options& opt, double rate, int core, ControlReport& rep) {
  rep.setup = ccge::host::setup_current_thread(core, opt.rt_priority);
  ccge::host::enable_flush_to_zero();
  Hover env;
  ccge::control::QuadXPidOracle oracle(1.0f / 40.0f, ccge::control::QuadXOracleGains::hover());
  // Same configuration and seed as the learner's: identical initial networks.
  auto policy = std::make_unique<Learner>(ccge::rl::LearnerConfig{});
  const auto scatter = [&](const float* s, std::size_t) {
    std::memcpy(policy->actor_for_testing().data(), s, sizeof(float) * kActorFloats);
    for (int c = 0; c < Learner::kCritics; ++c)
      std::memcpy(policy->critic_for_testing(c).data(),
                  s + kActorFloats + static_cast<std::size_t>(c) * kCriticFloats,
                  sizeof(float) * kCriticFloats);
  };
  rep.latency_ns.assign(static_cast<std::size_t>(opt.steps), 0);
  rep.reset_step.assign(static_cast<std::size_t>(opt.steps), 0);
  while (!sh.learner_ready.load(std::memory_order_acquire)) std::this_thread::yield();

  std::uint64_t episode = 0;
  auto obs = env.reset(ccge::rl::episode_seed(1, episode));
  oracle.reset();
  ccge::host::Pacer pacer(rate > 0.0 ? static_cast<std::int64_t>(std::llround(1e9 / rate)) : 1);
  const std::int64_t t_begin = ccge::host::monotonic_ns();
  if (rate > 0.0) pacer.start();
  for (long step = 0; step < opt.steps; ++step) {
    if (rate > 0.0) pacer.wait();
    const std::int64_t t0 = ccge::host::monotonic_ns();
    const auto p = sh.snapshot.poll(scatter);  // step boundary
    if (p.status == ccge::runtime::PollStatus::Updated) ++rep.pickups;
    if (p.status == ccge::runtime::PollStatus::Corrupt) ++rep.corrupt;
    const auto oracle_action = oracle.step(obs.data());
    const auto d = policy->act(obs.data(), oracle_action.data());
    const auto r = env.step(d.action);
    sh.queue.try_push(
        {obs, r.observation, d.action, oracle_action, r.reward, r.terminated, r.truncated});
    rep.oracle_steps += d.followed_oracle ? 1 : 0;
    obs = r.observation;
    if (r.terminated || r.truncated) {
      obs = env.reset(ccge::rl::episode_seed(1, ++episode));
      oracle.reset();
      ++rep.episodes;
      rep.reset_step[static_cast<std::size_t>(step)] = 1;
    }
    const std::int64_t t1 = ccge::host::monotonic_ns();
    rep.latency_ns[static_cast<std::size_t>(step)] = t1 - t0;
    if (p.version != 0) {
      const std::uint32_t now_updates = sh.learner_updates.load(std::memory_order_relaxed);
      rep.age_updates.add(static_cast<double>(now_updates - static_cast<std::uint32_t>(p.version)));
      rep.age_us.add(static_cast<double>(t1 - static_cast<std::int64_t>(p.stamp)) * 1e-3);
    }
  }
  rep.seconds = static_cast<double>(ccge::host::monotonic_ns() - t_begin) * 1e-9;
  rep.misses = pacer.misses();
  rep.skipped_periods = pacer.skipped_periods();
  rep.worst_lateness_ns = pacer.worst_lateness_ns();
  rep.worst_wakeup_ns = pacer.worst_wakeup_ns();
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

std::string run_once(const Options& opt, double rate, bool busy) {
  auto sh = std::make_unique<Shared>();
  const bool two = opt.pin && ccge::host::usable_cores() >= 2;
  LearnerReport lrep;
  ControlReport crep;
  std::thread learner([&] { learner_thread(*sh, opt, busy, two ? 1 : -1, lrep); });
  std::thread control([&] { control_thread(*sh, opt, rate, two ? 0 : -1, crep); });
  control.join();
  sh->stop.store(true, std::memory_order_relaxed);
  learner.join();

  std::vector<std::int64_t> sorted = crep.latency_ns, no_reset;
  no_reset.reserve(sorted.size());
  for (std::size_t i = 0; i < sorted.size(); ++i)
    if (crep.reset_step[i] == 0) no_reset.push_back(sorted[i]);
  std::sort(sorted.begin(), sorted.end());
  std::sort(no_reset.begin(), no_reset.end());
  const auto pct = [](const std::vector<std::int64_t>& v) {
    std::ostringstream q;
    q << "{\"p50\": " << percentile(v, 0.5) << ", \"p90\": " << percentile(v, 0.9)
      << ", \"p99\": " << percentile(v, 0.99) << ", \"p99.9\": " << percentile(v, 0.999)
      << ", \"max\": " << (v.empty() ? 0 : v.back()) << "}";
    return q.str();
  };
  double mean = 0.0;
  for (std::int64_t x : sorted) mean += static_cast<double>(x);
  mean /= static_cast<double>(std::max<std::size_t>(1, sorted.size()));
  char csetup[256], lsetup[256];
  ccge::host::describe(crep.setup, csetup, sizeof csetup);
  ccge::host::describe(lrep.setup, lsetup, sizeof lsetup);

  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(3);
  o << "    {\"mode\": \"two-core\", \"learner\": \"" << (busy ? "busy" : "idle")
    << "\", \"rate_hz\": " << rate << ", \"steps\": " << crep.latency_ns.size()
    << ",\n     \"latency_ns\": {\"p50\": " << percentile(sorted, 0.5)
    << ", \"p90\": " << percentile(sorted, 0.9) << ", \"p99\": " << percentile(sorted, 0.99)
    << ", \"p99.9\": " << percentile(sorted, 0.999)
    << ", \"max\": " << (sorted.empty() ? 0 : sorted.back()) << ", \"mean\": " << mean << "}"
    << ",\n     \"latency_ns_without_resets\": " << pct(no_reset)
    << ",\n     \"deadline_misses\": " << crep.misses
    << ", \"skipped_periods\": " << crep.skipped_periods
    << ", \"worst_lateness_ns\": " << crep.worst_lateness_ns
    << ", \"worst_wakeup_ns\": " << crep.worst_wakeup_ns << ",\n     \"control_steps_per_s\": "
    << static_cast<double>(crep.latency_ns.size()) / std::max(1e-9, crep.seconds)
    << ", \"learner_updates_per_s\": "
    << static_cast<double>(lrep.updates) / std::max(1e-9, lrep.seconds)
    << ", \"learner_updates\": " << lrep.updates
    << ", \"transitions_delivered\": " << lrep.transitions
    << ", \"queue_drops\": " << sh->queue.drops()
    << ",\n     \"parameter_pickups\": " << crep.pickups
    << ", \"corrupt_pickups\": " << crep.corrupt
    << ", \"parameter_age_updates\": {\"mean\": " << crep.age_updates.mean
    << ", \"max\": " << crep.age_updates.max << "}"
    << ", \"parameter_age_us\": {\"mean\": " << crep.age_us.mean << ", \"max\": " << crep.age_us.max
    << "}"
    << ",\n     \"episodes\": " << crep.episodes << ", \"oracle_steps\": " << crep.oracle_steps
    << ",\n     \"control_thread\": \"" << json_escape(csetup) << "\", \"learner_thread\": \""
    << json_escape(lsetup) << "\"}";
  std::fprintf(stderr,
               "rate %.0f Hz, learner %s: p50 %lld ns, p99 %lld ns, p99.9 %lld ns, max %lld ns, "
               "misses %llu, %.0f updates/s\n",
               rate, busy ? "busy" : "idle", static_cast<long long>(percentile(sorted, 0.5)),
               static_cast<long long>(percentile(sorted, 0.99)),
               static_cast<long long>(percentile(sorted, 0.999)),
               static_cast<long long>(sorted.empty() ? 0 : sorted.back()),
               static_cast<unsigned long long>(crep.misses),
               static_cast<double>(lrep.updates) / std::max(1e-9, lrep.seconds));
  return o.str();
}

int usage(const char* msg) {
  std::fprintf(stderr,
               "bench_control_latency: %s\nusage: bench_control_latency [--steps N] "
               "[--rate HZ]... [--rt-priority P] [--no-pin] [--publish-every K] [--out FILE] "
               "[--commit SHA]\n",
               msg);
  return 2;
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
    } else if (a == "--out") {
      const char* v = value();
      if (v == nullptr) return usage("--out needs a file");
      opt.out = v;
    } else if (a == "--commit") {
      const char* v = value();
      if (v == nullptr) return usage("--commit needs a value");
      opt.commit = v;
    } else {
      return usage(("unknown argument " + a).c_str());
    }
  }
  if (opt.rates.empty()) opt.rates.push_back(0.0);
  const int lock_error = ccge::host::lock_memory();

  std::ostringstream doc;
  doc << "{\n  \"benchmark\": \"control_latency\",\n  \"task\": \"QuadX-Hover\", \"hidden\": 64, "
      << "\"batch\": 64, \"parameter_floats\": " << kParamFloats << ",\n  \"commit\": \""
      << json_escape(opt.commit) << "\", \"compiler\": \"" << json_escape(__VERSION__)
      << "\", \"flags\": \"" << json_escape(CCGE_BUILD_FLAGS) << "\", \"cpu\": \""
      << json_escape(cpu_name()) << "\", \"usable_cores\": " << ccge::host::usable_cores()
      << ", \"memory_locked\": " << (lock_error == 0 ? "true" : "false") << ",\n  \"runs\": [\n";
  bool first = true;
  for (double rate : opt.rates)
    for (bool busy : {false, true}) {
      doc << (first ? "" : ",\n") << run_once(opt, rate, busy);
      first = false;
    }
  doc << "\n  ]\n}\n";
  std::fputs(doc.str().c_str(), stdout);
  if (!opt.out.empty()) {
    std::ofstream f(opt.out);
    f << doc.str();
    if (!f) {
      std::fprintf(stderr, "bench_control_latency: cannot write %s\n", opt.out.c_str());
      return 1;
    }
  }
  return 0;
}
