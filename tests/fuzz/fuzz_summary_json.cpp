// Fuzz target for summary.json as `ccge eval` reads it beside a policy (parse_recorded_run,
// platform/host/src/run_files.cpp, with nlohmann-json).
//
// Contracts checked:
//   - nothing escapes as an exception (the tool would abort), for any bytes;
//   - a summary that is accepted is valid JSON (no NUL byte, and parsed again here) whose
//     "config"."task" is a task the tool knows, returned as it is written, and whose
//     "config"."observation_size", when present, is returned as exactly that positive integer;
//   - a summary that is refused says why, and names the file.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "fuzz_common.hpp"
#include "run_files.hpp"
#include "run_settings.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ccge::host::train;
  constexpr const char* kName = "fuzz_summary_json";
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::string where = "'run/summary.json'";
  RecordedRun out;
  std::string error;
  try {
    error = parse_recorded_run(text, where, out);
  } catch (...) {
    ccge::fuzz::fail(kName, "an exception escaped parse_recorded_run");
  }
  if (!error.empty()) {
    if (error.rfind(where, 0) != 0) ccge::fuzz::fail(kName, "a refusal does not name the file");
    return 0;
  }
  // nlohmann-json stops at a NUL, so the parse below alone would not see text after one.
  if (text.find('\0') != std::string_view::npos)
    ccge::fuzz::fail(kName, "accepted text holds a NUL byte (not JSON)");
  const nlohmann::json j = nlohmann::json::parse(text.begin(), text.end(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) ccge::fuzz::fail(kName, "accepted text is not JSON");
  const nlohmann::json& c = j.at("config");
  TaskId task{};
  if (!out.found || !c.at("task").is_string() || c.at("task").get<std::string>() != out.task ||
      !parse_task(out.task, task))
    ccge::fuzz::fail(kName, "an accepted summary's task is not the one written");
  if (c.contains("observation_size")) {
    const nlohmann::json& n = c.at("observation_size");
    if (!n.is_number_integer() || out.observation_size < 1 ||
        (n.is_number_unsigned()
             ? n.get<std::uint64_t>() != static_cast<std::uint64_t>(out.observation_size)
             : n.get<std::int64_t>() != out.observation_size))
      ccge::fuzz::fail(kName, "an accepted summary's observation_size is not the one written");
  } else if (out.observation_size != -1) {
    ccge::fuzz::fail(kName, "an observation_size was returned where none is written");
  }
  return 0;
}
