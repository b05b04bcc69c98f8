// The simulator's cost on one core: a physics step (240 Hz), a controller step (120 Hz), one
// agent step of QuadX-Waypoints (30 Hz, 8 physics steps) and QuadX-Hover (40 Hz, 6 physics
// steps), Pendulum-v1, and the PID oracle's step. Counter `x_realtime` = simulated seconds per wall
// second (how many times faster than real time at that rate, one core). Target: a Waypoints agent
// step under 10 us.
#include <benchmark/benchmark.h>

#include <cmath>
#include "ccge/control/quadx_oracle.hpp"

#include "ccge_sim/pendulum.hpp"
#include "ccge_sim/quadx.hpp"
#include "ccge_sim/quadx_tasks.hpp"

namespace {

void set_realtime_counter(benchmark::State& state, double simulated_seconds_per_iteration) {
  state.counters["x_realtime"] = benchmark::Counter(simulated_seconds_per_iteration,
                                                    benchmark::Counter::kIsIterationInvariantRate);
}

void BM_PhysicsStep(benchmark::State& state) {
  ccge::sim::QuadX quad;
  const double h = quad.params().hover_throttle();
  (void)quad.reset(ccge::sim::QuadXStartState{});
  quad.set_steady_motors({h, h, h, h});
  int n = 0;
  for (auto _ : state) {
    quad.physics_step();
    if (++n == 24000) {  // keep it in the air
      (void)quad.reset(ccge::sim::QuadXStartState{});
      quad.set_steady_motors({h, h, h, h});
      n = 0;
    }
    benchmark::DoNotOptimize(quad.state().position.data());
  }
  set_realtime_counter(state, ccge::sim::QuadX::kPhysicsDt);
}
BENCHMARK(BM_PhysicsStep);

// Resting on the ground: four contact joints every step.
void BM_PhysicsStepOnGround(benchmark::State& state) {
  ccge::sim::QuadX quad;
  ccge::sim::QuadXStartState s;
  s.position = {0.0, 0.0, 0.01};
  (void)quad.reset(s);
  quad.set_steady_motors({0, 0, 0, 0});
  for (int i = 0; i < 240; ++i) quad.physics_step();
  for (auto _ : state) {
    quad.physics_step();
    benchmark::DoNotOptimize(quad.state().position.data());
  }
  state.counters["contacts"] = quad.contact_count();
  set_realtime_counter(state, ccge::sim::QuadX::kPhysicsDt);
}
BENCHMARK(BM_PhysicsStepOnGround);

void BM_ControlStep(benchmark::State& state) {
  ccge::sim::QuadX quad;
  ccge::control::QuadXSetpoint sp;
  sp.thrust = static_cast<float>(quad.params().hover_throttle());
  int n = 0;
  for (auto _ : state) {
    quad.control_step(sp);
    if (++n == 1200) {
      (void)quad.reset(ccge::sim::QuadXStartState{});
      n = 0;
    }
    benchmark::DoNotOptimize(quad.state().position.data());
  }
  set_realtime_counter(state, ccge::sim::QuadX::kPhysicsDt * 2);
}
BENCHMARK(BM_ControlStep);

// One agent step with the oracle's actions (the oracle is timed separately below); episodes
// are reset as they end, so the reset cost is included, amortised.
template <typename Task>
void run_task(benchmark::State& state, Task& task, float oracle_dt, double agent_dt) {
  ccge::control::QuadXPidOracle oracle(oracle_dt);
  std::uint64_t seed = 0;
  auto obs = task.reset(seed);
  oracle.reset();
  for (auto _ : state) {
    const auto r = task.step(oracle.step(obs.data()));
    obs = r.observation;
    if (r.terminated || r.truncated) {
      obs = task.reset(++seed);
      oracle.reset();
    }
    benchmark::DoNotOptimize(obs.data());
  }
  state.counters["episodes"] = static_cast<double>(seed);
  set_realtime_counter(state, agent_dt);
}

void BM_WaypointsAgentStep(benchmark::State& state) {
  ccge::sim::QuadXWaypoints<2> task;
  run_task(state, task, 1.0f / 30.0f, 1.0 / 30.0);
}
BENCHMARK(BM_WaypointsAgentStep);

void BM_WaypointsDenseAgentStep(benchmark::State& state) {
  ccge::sim::QuadXWaypointsConfig c;
  c.sparse_reward = false;
  ccge::sim::QuadXWaypoints<2> task(c);
  run_task(state, task, 1.0f / 30.0f, 1.0 / 30.0);
}
BENCHMARK(BM_WaypointsDenseAgentStep);

void BM_HoverAgentStep(benchmark::State& state) {
  ccge::sim::QuadXHover task;
  run_task(state, task, 1.0f / 40.0f, 1.0 / 40.0);
}
BENCHMARK(BM_HoverAgentStep);

// Pendulum-v1 (no ODE): a fixed sinusoidal torque, resets every 200 steps; 20 Hz agent rate.
void BM_PendulumAgentStep(benchmark::State& state) {
  ccge::sim::Pendulum task;
  std::uint64_t seed = 0;
  auto obs = task.reset(seed);
  float phase = 0.0f;
  for (auto _ : state) {
    phase += 0.1f;
    const auto r = task.step({std::sin(phase)});
    obs = r.observation;
    if (r.truncated) obs = task.reset(++seed);
    benchmark::DoNotOptimize(obs.data());
  }
  set_realtime_counter(state, 0.05);
}
BENCHMARK(BM_PendulumAgentStep);

void BM_OracleStep(benchmark::State& state) {
  ccge::sim::QuadXWaypoints<2> task;
  const auto obs = task.reset(1);
  ccge::control::QuadXPidOracle oracle(1.0f / 30.0f);
  for (auto _ : state) {
    benchmark::DoNotOptimize(obs.data());
    const auto a = oracle.step(obs.data());
    benchmark::DoNotOptimize(a.data());
  }
}
BENCHMARK(BM_OracleStep);

void BM_WaypointsReset(benchmark::State& state) {
  ccge::sim::QuadXWaypoints<2> task;
  std::uint64_t seed = 0;
  for (auto _ : state) {
    const auto obs = task.reset(++seed);
    benchmark::DoNotOptimize(obs.data());
  }
}
BENCHMARK(BM_WaypointsReset);

}  // namespace

BENCHMARK_MAIN();
