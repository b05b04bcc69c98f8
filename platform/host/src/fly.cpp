#include "fly.hpp"

#include <sys/stat.h>

#include <cstdio>
#include <string>

#include "ccge/control/quadx_oracle.hpp"
#include "ccge_sim/quadx_tasks.hpp"

namespace ccge::host {

namespace {

// Columns of trajectory.csv (one row per agent step, plus the start of each episode).
constexpr const char* kHeader =
    "episode,step,t,x,y,z,roll,pitch,yaw,vx,vy,vz,a0,a1,a2,a3,reward,targets_reached,"
    "terminated,truncated\n";

template <typename Task>
int fly(Task& task, float agent_dt, const control::QuadXOracleGains& gains, const FlyOptions& o,
        std::FILE* traj, std::FILE* targets) {
  control::QuadXPidOracle oracle(agent_dt, gains);
  double total_targets = 0.0, total_return = 0.0;
  for (int e = 0; e < o.episodes; ++e) {
    auto obs = task.reset(o.seed + static_cast<std::uint64_t>(e));
    oracle.reset();
    if constexpr (requires { task.target(0); }) {
      for (int i = 0; i < task.config().num_targets; ++i)
        std::fprintf(targets, "%d,%d,%.6f,%.6f,%.6f\n", e, i, task.target(i)[0], task.target(i)[1],
                     task.target(i)[2]);
    } else {
      const auto& p = task.config().hover_point;
      std::fprintf(targets, "%d,0,%.6f,%.6f,%.6f\n", e, p[0], p[1], p[2]);
    }
    auto write_row = [&](int step, const control::QuadXAction& a, float reward, int reached,
                         bool terminated, bool truncated) {
      const auto& s = task.vehicle().state();
      std::fprintf(traj,
                   "%d,%d,%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.4f,%.4f,%.4f,%.4f,"
                   "%.4f,%d,%d,%d\n",
                   e, step, static_cast<double>(step * agent_dt), s.position[0], s.position[1],
                   s.position[2], s.euler[0], s.euler[1], s.euler[2], s.linear_velocity[0],
                   s.linear_velocity[1], s.linear_velocity[2], static_cast<double>(a[0]),
                   static_cast<double>(a[1]), static_cast<double>(a[2]), static_cast<double>(a[3]),
                   static_cast<double>(reward), reached, terminated ? 1 : 0, truncated ? 1 : 0);
    };
    write_row(0, {}, 0.0f, 0, false, false);
    int step = 0;
    double episode_return = 0.0;
    for (;;) {
      const control::QuadXAction a = oracle.step(obs.data());
      const auto r = task.step(a);
      obs = r.observation;
      episode_return += static_cast<double>(r.reward);
      write_row(++step, a, r.reward, r.info.targets_reached, r.terminated, r.truncated);
      if (r.terminated || r.truncated) {
        std::printf("episode %d: %d steps, return %.1f, targets reached %d%s%s\n", e, step,
                    episode_return, r.info.targets_reached, r.info.crashed ? ", crashed" : "",
                    r.info.out_of_dome ? ", left the dome" : "");
        total_targets += r.info.targets_reached;
        total_return += episode_return;
        break;
      }
    }
  }
  std::printf("mean return %.1f, mean targets reached: %.2f over %d episodes\n",
              total_return / o.episodes, total_targets / o.episodes, o.episodes);
  return 0;
}

}  // namespace

int run_fly(const FlyOptions& o) {
  if (o.task != "waypoints" && o.task != "hover") {
    std::fprintf(stderr, "ccge fly: unknown task '%s' (waypoints or hover)\n", o.task.c_str());
    return 2;
  }
  if (o.episodes < 1) {
    std::fprintf(stderr, "ccge fly: --episodes must be at least 1\n");
    return 2;
  }
  ::mkdir(o.out.c_str(), 0755);
  const std::string traj_path = o.out + "/trajectory.csv";
  const std::string targets_path = o.out + "/targets.csv";
  std::FILE* traj = std::fopen(traj_path.c_str(), "w");
  std::FILE* targets = std::fopen(targets_path.c_str(), "w");
  if (traj == nullptr || targets == nullptr) {
    std::fprintf(stderr, "ccge fly: cannot write into '%s'\n", o.out.c_str());
    if (traj) std::fclose(traj);
    if (targets) std::fclose(targets);
    return 1;
  }
  std::fputs(kHeader, traj);
  std::fputs("episode,index,x,y,z\n", targets);
  int rc;
  if (o.task == "waypoints") {
    sim::QuadXWaypointsConfig config;
    config.shift = o.shift;
    if (const char* e = sim::validate(config)) {
      std::fprintf(stderr, "ccge fly: %s\n", e);
      return 2;
    }
    sim::QuadXWaypoints<2> task(config);
    rc = fly(task, 1.0f / 30.0f, {}, o, traj, targets);
  } else {
    sim::QuadXHoverConfig config;
    config.shift = o.shift;
    if (const char* e = sim::validate(config)) {
      std::fprintf(stderr, "ccge fly: %s\n", e);
      return 2;
    }
    sim::QuadXHover task(config);
    rc = fly(task, 1.0f / 40.0f, control::QuadXOracleGains::hover(), o, traj, targets);
  }
  const bool write_error = std::ferror(traj) || std::ferror(targets);
  std::fclose(traj);
  std::fclose(targets);
  if (write_error) {
    std::fprintf(stderr, "ccge fly: writing %s failed\n", o.out.c_str());
    return 1;
  }
  std::printf("wrote %s and %s (plot: scripts/plot_trajectory.py %s)\n", traj_path.c_str(),
              targets_path.c_str(), o.out.c_str());
  return rc;
}

}  // namespace ccge::host
