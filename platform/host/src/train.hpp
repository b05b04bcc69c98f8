// `ccge train`: SAC or CCGE on a task, with periodic evaluation, logs, checkpoints, resume and
// the policy export; `ccge export`: the policy files from a checkpoint.
#pragma once

namespace CLI {
class App;
}

namespace ccge::host {

// Register the subcommands (their options live in train.cpp).
CLI::App* add_train_command(CLI::App& app);
CLI::App* add_export_command(CLI::App& app);

// Run them after parsing; each returns the process exit code.
int run_train(const CLI::App& command);
int run_export(const CLI::App& command);

}  // namespace ccge::host
