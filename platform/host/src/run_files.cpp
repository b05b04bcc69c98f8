#include "run_files.hpp"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <type_traits>

#include "ccge/fields.hpp"
#include "ccge_host/file_io.hpp"
#include "text.hpp"

namespace ccge::host::train {

namespace fs = std::filesystem;

RunPaths::RunPaths(const std::string& d)
    : dir(d),
      eval_csv(d + "/eval.csv"),
      episodes_csv(d + "/episodes.csv"),
      summary(d + "/summary.json"),
      checkpoint(d + "/checkpoint.bin"),
      policy_bin(d + "/policy.bin"),
      policy_hpp(d + "/policy.hpp"),
      best_policy_bin(d + "/best_policy.bin"),
      best_policy_hpp(d + "/best_policy.hpp"),
      guard_bin(d + "/guard.bin"),
      guard_hpp(d + "/guard.hpp"),
      plot(d + "/learning.png") {}

std::string first_run_file(const std::string& dir) {
  std::error_code ec;
  const RunPaths p(dir);
  for (const std::string& f :
       {p.checkpoint, p.summary, p.eval_csv, p.episodes_csv, p.policy_bin, p.best_policy_bin})
    if (fs::exists(fs::symlink_status(f, ec))) return fs::path(f).filename().string();
  return {};
}

std::string claim_for_new_run(const std::string& dir, bool overwrite, std::string* moved_to) {
  std::error_code ec;
  const bool holds_run = !first_run_file(dir).empty();
  if (holds_run && !overwrite)
    return "'" + dir +
           "' holds a run; refusing to replace it. Continue it with `ccge train --resume " + dir +
           " --steps N`, give another --out, or give --overwrite to move it aside to " + dir +
           ".replaced-N first";
  if (holds_run) {
    std::string aside;
    for (int n = 1; n < 10000; ++n) {
      aside = dir + ".replaced-" + std::to_string(n);
      if (!fs::exists(fs::symlink_status(aside, ec))) break;
    }
    fs::rename(dir, aside, ec);
    if (ec) return "cannot move the run in '" + dir + "' aside to '" + aside + "': " + ec.message();
    if (moved_to != nullptr) *moved_to = aside;
  }
  fs::create_directories(dir, ec);
  if (ec) return "cannot create '" + dir + "': " + ec.message();
  return {};
}

std::string eval_csv(const std::vector<EvalRow>& rows) {
  std::string out;
  EvalRow header_row;
  bool first = true;
  for_each_field(header_row, [&](const char* name, const auto&) {
    out += first ? "" : ",";
    out += name;
    first = false;
  });
  out += "\n";
  for (const EvalRow& row : rows) {
    first = true;
    for_each_field(row, [&](const char*, const auto& v) {
      out += first ? "" : ",";
      first = false;
      if constexpr (std::is_floating_point_v<std::remove_cvref_t<decltype(v)>>)
        out += std::isfinite(v) ? format("%.9g", v) : std::string("nan");
      else
        out += std::to_string(v);
    });
    out += "\n";
  }
  return out;
}

std::string episode_row(std::uint64_t step, const rl::EpisodeSummary& e) {
  return format("%llu,%.9g,%d,%d,%d,%d\n", static_cast<unsigned long long>(step), e.ret, e.length,
                e.targets_reached, e.oracle_steps, e.terminated ? 1 : 0);
}

std::string truncate_csv(const std::string& path, const char* header, std::uint64_t rows,
                         std::string& warning) {
  std::vector<std::uint8_t> bytes;
  std::string kept;
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    if (rows > 0)
      warning = path + " is missing; its first " + std::to_string(rows) +
                " rows (before the checkpoint) are lost";
    kept = header;
  } else {
    if (std::string e = read_file(path, bytes, std::uint64_t{1} << 34); !e.empty()) return e;
    // Header line, then `rows` lines.
    std::size_t at = 0;
    std::uint64_t lines = 0;
    while (at < bytes.size() && lines < rows + 1) {
      while (at < bytes.size() && bytes[at] != '\n') ++at;
      if (at < bytes.size()) {
        ++at;
        ++lines;
      }
    }
    kept.assign(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(at));
    if (lines == 0) {
      kept = header;
      lines = 1;
    }
    if (lines < rows + 1)
      warning = path + " holds " + std::to_string(lines - 1) + " rows, the checkpoint " +
                std::to_string(rows) + "; the missing rows are lost";
  }
  return write_file_atomic(path, kept);
}

namespace {

// The double nearest the shortest decimal that reads back as v (0.03f as 0.03, not as
// 0.029999999329447746): %.9g round-trips every float.
template <typename F>
double shortest(F v) {
  if constexpr (std::is_same_v<F, float>)
    return std::strtod(format("%.9g", static_cast<double>(v)).c_str(), nullptr);
  else
    return static_cast<double>(v);
}

// A field's value as JSON: numbers as numbers (non-finite as null), choices by name.
template <typename S>
nlohmann::json fields_json(const S& s, std::initializer_list<const char*> skip = {}) {
  nlohmann::json j = nlohmann::json::object();
  for_each_field(s, [&](const auto& field) {
    for (const char* name : skip)
      if (std::string(name) == field.name) return;
    using V = std::remove_cvref_t<decltype(field.value)>;
    if constexpr (requires { field.names; }) {
      j[field.name] = field.value_name();
    } else if constexpr (std::is_floating_point_v<V>) {
      if (std::isfinite(field.value))
        j[field.name] = shortest(field.value);
      else
        j[field.name] = nullptr;
    } else {
      j[field.name] = field.value;
    }
  });
  return j;
}

}  // namespace

nlohmann::json learner_config_json(const rl::LearnerConfig& c) { return fields_json(c); }
nlohmann::json training_config_json(const rl::TrainingConfig& c) { return fields_json(c); }

nlohmann::json config_json(const RunSettings& s, const rl::LearnerConfig& learner,
                           float target_entropy, std::uint32_t replay_capacity,
                           int observation_size) {
  nlohmann::json config = fields_json(s);
  for (const char* nested :
       {"learning_starts", "updates_per_step", "random_steps", "env_seed", "sample_seed"})
    config.erase(nested);
  config["training"] = training_config_json(s.training);
  nlohmann::json l = learner_config_json(learner);
  l["target_entropy"] = shortest(target_entropy);  // the value in use
  config["learner"] = l;
  // The learner's choices and lambda at the top level too: what a reader compares runs by.
  config["uncertainty"] = l["uncertainty"];
  config["oracle_use"] = l["oracle_use"];
  config["lambda"] = l["lambda"];
  config["replay_capacity"] = replay_capacity;
  config["observation_size"] = observation_size;
  return config;
}

nlohmann::json row_json(const EvalRow& row) {
  nlohmann::json j = nlohmann::json::object();
  for_each_field(row, [&j](const char* k, const auto& v) {
    if constexpr (std::is_floating_point_v<std::remove_cvref_t<decltype(v)>>) {
      if (std::isfinite(v))
        j[k] = v;
      else
        j[k] = nullptr;
    } else {
      j[k] = v;
    }
  });
  return j;
}

std::string read_recorded_run(const std::string& policy_path, RecordedRun& out) {
  out = RecordedRun{};
  const fs::path summary = fs::path(policy_path).parent_path() / "summary.json";
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(summary, ec))) return {};
  std::vector<std::uint8_t> bytes;
  if (std::string e = read_file(summary.string(), bytes, kMaxSummaryBytes); !e.empty()) return e;
  return parse_recorded_run(
      std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
      "'" + summary.string() + "'", out);
}

std::string parse_recorded_run(std::string_view text, const std::string& where, RecordedRun& out) {
  out = RecordedRun{};
  // JSON text never holds a raw NUL (RFC 8259: not even in a string), and nlohmann-json's
  // lexer takes one for the end of the input: "{...}\0garbage" would parse as "{...}".
  if (text.find('\0') != std::string_view::npos) return where + " is not valid JSON (a NUL byte)";
  const nlohmann::json j = nlohmann::json::parse(text.begin(), text.end(), nullptr, false);
  if (j.is_discarded()) return where + " is not valid JSON";
  if (!j.is_object() || !j.contains("config") || !j["config"].is_object())
    return where + " has no \"config\" object";
  const nlohmann::json& c = j["config"];
  if (!c.contains("task") || !c["task"].is_string())
    return where + " has no \"config\".\"task\" string";
  TaskId task{};
  const std::string name = c["task"].get<std::string>();
  if (!parse_task(name, task))
    return where + " names an unknown task (" + nlohmann::json(name).dump(-1, ' ', true) + ")";
  out.found = true;
  out.task = name;
  if (c.contains("observation_size")) {
    const nlohmann::json& n = c["observation_size"];
    if (!n.is_number_integer() || n.get<long long>() < 1 ||
        n.get<long long>() > std::numeric_limits<int>::max())
      return where + " holds an invalid \"observation_size\"";
    out.observation_size = c["observation_size"].get<int>();
  }
  return {};
}

}  // namespace ccge::host::train
