// `ccge eval`: a saved policy (policy.bin of `ccge train`) flown on a task's evaluation
// episodes, and the task's PID oracle on the same episodes for a paired comparison.
#pragma once

namespace CLI {
class App;
}

namespace ccge::host {

CLI::App* add_eval_command(CLI::App& app);  // options live in evaluate.cpp
int run_eval(const CLI::App& command);      // the process exit code

}  // namespace ccge::host
