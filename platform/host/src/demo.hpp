// `ccge demo`: trains a small network with the core and reloads it (a smoke job of the
// networks, the optimizer and serialisation).
#pragma once

#include <cstdint>
#include <string>

namespace ccge::host {

struct DemoOptions {
  int steps = 6000;
  std::uint64_t seed = 1;
  float lr = 3e-3f;
  std::string out_dir = "ccge-demo";
};

// Returns the process exit code.
int run_demo(const DemoOptions& options);

}  // namespace ccge::host
