// The `ccge` command-line tool.
#include <CLI/CLI.hpp>

#include "demo.hpp"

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

  CLI11_PARSE(app, argc, argv);
  if (demo_cmd->parsed()) return ccge::host::run_demo(demo);
  return 0;
}
