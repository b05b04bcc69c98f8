// Flying controllers on a task's evaluation episodes (evaluation.hpp: the same episodes for
// every run, seed and tool), episode by episode, and the statistics of such flights: what
// `ccge eval` reports and `ccge train` prints at the end of a run.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ccge_sim/quadx.hpp"
#include "run_settings.hpp"
#include "sized_guard.hpp"
#include "sized_run.hpp"

namespace ccge::host::train {

// One controller's flights, in episode order.
struct Flown {
  std::vector<double> targets, returns, lengths;
  std::vector<int> crashed;          // 1 where the episode terminated (crash or left the dome)
  std::vector<double> oracle_share;  // guarded: the share of each episode's steps the oracle flew
  std::uint64_t handovers = 0;       // guarded: hand-overs to the oracle, all episodes
  std::uint64_t rejected_observations = 0;
};

// One flight step by step, as `ccge fly` writes it (trajectory.csv, targets.csv), with who
// flew each step and the decision's k where a guard flew.
struct Trajectory {
  std::string csv, targets_csv;
};
inline constexpr const char* kTrajectoryHeader =
    "episode,step,t,x,y,z,roll,pitch,yaw,vx,vy,vz,a0,a1,a2,a3,reward,targets_reached,"
    "terminated,truncated,pilot,k\n";

// Evaluation episodes first .. first + count - 1 flown by a saved policy, by the task's oracle
// (the task must have one: has_oracle()), by a guard's actor alone, or by the guard, in the
// task with `shift` applied (QuadX tasks; none by default). A trajectory, when asked for, is
// the first episode's.
Flown fly_policy(TaskId task, SizedPolicy& policy, int first, int count,
                 const sim::QuadXShift& shift = {});
Flown fly_oracle(TaskId task, int first, int count, const sim::QuadXShift& shift = {},
                 Trajectory* trajectory = nullptr);
Flown fly_guard_policy(TaskId task, SizedGuard& guard, int first, int count,
                       const sim::QuadXShift& shift = {}, Trajectory* trajectory = nullptr);
Flown fly_guarded(TaskId task, SizedGuard& guard, int first, int count,
                  const sim::QuadXShift& shift = {}, Trajectory* trajectory = nullptr);
bool has_oracle(TaskId task);
// Null when the task's configuration with this shift is valid, else what is wrong.
const char* shift_error(TaskId task, const sim::QuadXShift& shift);

// Mean and its standard error (sample standard deviation / sqrt(n); 0 for one value).
struct MeanSe {
  double mean = 0.0, se = 0.0;
};
MeanSe mean_se(const std::vector<double>& v);
// a[i] - b[i] over paired episodes.
std::vector<double> paired_differences(const std::vector<double>& a, const std::vector<double>& b);
double crash_rate(const Flown& f);
double mean_length(const Flown& f);
// summary.json's account of flights: episodes, mean and standard error of targets and return,
// crash rate, mean length.
nlohmann::json flown_json(const Flown& f);

}  // namespace ccge::host::train
