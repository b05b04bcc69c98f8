// The `ccge` command-line tool.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>

#include "demo.hpp"
#include "evaluate.hpp"
#include "field_options.hpp"
#include "fly.hpp"
#include "sitl/sitl_command.hpp"
#include "train.hpp"

int main(int argc, char** argv) {
  CLI::App app{"ccge: Critic Confidence Guided Exploration on hardware-sized budgets"};
  app.require_subcommand(1);

  ccge::host::DemoOptions demo;
  CLI::App* demo_cmd =
      app.add_subcommand("demo", "train a small network with the core (smoke job)");
  demo_cmd->add_option("--steps", demo.steps, "training steps")->check(CLI::Range(1, 100000000));
  demo_cmd->add_option("--seed", demo.seed, "random seed");
  demo_cmd->add_option("--lr", demo.lr, "AdamW learning rate")->check(CLI::Range(1e-7f, 1.0f));
  demo_cmd->add_option("--out", demo.out_dir, "output directory");

  ccge::host::FlyOptions fly;
  CLI::App* fly_cmd =
      app.add_subcommand("fly", "fly the PID oracle on a task and write the trajectory as CSV");
  fly_cmd->add_option("--task", fly.task, "waypoints or hover")
      ->check(CLI::IsMember({"waypoints", "hover"}));
  fly_cmd->add_option("--seed", fly.seed, "seed of the first episode");
  fly_cmd->add_option("--episodes", fly.episodes, "episodes to fly")->check(CLI::Range(1, 100000));
  fly_cmd->add_option("--out", fly.out, "output directory (trajectory.csv, targets.csv)");
  ccge::host::FieldOptions fly_shift(*fly_cmd);  // the simulator's shifts, one flag each
  fly_shift.add(fly.shift);

  CLI::App* train_cmd = ccge::host::add_train_command(app);
  CLI::App* export_cmd = ccge::host::add_export_command(app);
  CLI::App* eval_cmd = ccge::host::add_eval_command(app);
  CLI::App* sitl_cmd = ccge::host::add_sitl_command(app);

  CLI11_PARSE(app, argc, argv);
  if (demo_cmd->parsed()) return ccge::host::run_demo(demo);
  if (fly_cmd->parsed()) {
    if (std::string e = fly_shift.apply(); !e.empty()) {
      std::fprintf(stderr, "ccge fly: %s\n", e.c_str());
      return 2;
    }
    return ccge::host::run_fly(fly);
  }
  if (train_cmd->parsed()) return ccge::host::run_train(*train_cmd);
  if (export_cmd->parsed()) return ccge::host::run_export(*export_cmd);
  if (eval_cmd->parsed()) return ccge::host::run_eval(*eval_cmd);
  if (sitl_cmd->parsed()) return ccge::host::run_sitl();
  return 0;
}
