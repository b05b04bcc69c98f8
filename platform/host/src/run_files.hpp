// The files of a run directory: their names, how a new run may take a directory, eval.csv,
// episodes.csv and summary.json.
//
//   DIR/eval.csv        one row per evaluation (EvalRow's columns)
//   DIR/episodes.csv    one row per training episode
//   DIR/summary.json    the run's settings, where it is, its evaluations' summary, its files
//   DIR/checkpoint.bin  checkpoint.hpp
//   DIR/policy.bin/.hpp, DIR/best_policy.bin/.hpp   the last and the best evaluation's policy
//   DIR/guard.bin/.hpp  the last policy with its critics and the oracle, for deployment with a
//                       fallback (ccge/rl/guard.hpp; QuadX tasks)
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "ccge/rl/learner.hpp"
#include "run_settings.hpp"
#include "sized_run.hpp"

namespace ccge::host::train {

struct RunPaths {
  explicit RunPaths(const std::string& dir);
  std::string dir, eval_csv, episodes_csv, summary, checkpoint, policy_bin, policy_hpp,
      best_policy_bin, best_policy_hpp, guard_bin, guard_hpp, plot;
};

// The largest summary.json this ccge reads (a long run's is tens of KB).
inline constexpr std::uint64_t kMaxSummaryBytes = 16u << 20;

// The name of the first run file dir holds (checkpoint.bin, summary.json, eval.csv,
// episodes.csv, policy.bin, best_policy.bin; a dangling link counts), or "" when it holds none.
std::string first_run_file(const std::string& dir);

// Whether a new run may be started in dir. A directory that holds a run (any of its files) is
// refused unless overwrite is set; then the old run is first moved to DIR.replaced-N (the first
// free N), never deleted. Creates dir. Returns "" or the reason (with the ways forward);
// *moved_to names where an old run went.
std::string claim_for_new_run(const std::string& dir, bool overwrite, std::string* moved_to);

// Header and rows of eval.csv.
std::string eval_csv(const std::vector<EvalRow>& rows);

// episodes.csv: the header line, and a row.
inline constexpr const char* kEpisodesHeader =
    "step,return,length,targets,oracle_steps,terminated\n";
std::string episode_row(std::uint64_t step, const rl::EpisodeSummary& e);

// Keeps the header and the first `rows` rows of a CSV file (atomically rewritten). A missing
// file is created with `header`; fewer rows than asked is reported in `warning`. Returns an
// empty string or the I/O error.
std::string truncate_csv(const std::string& path, const char* header, std::uint64_t rows,
                         std::string& warning);

// The settings of a run as summary.json's "config" (and a checkpoint's, for `ccge eval`):
// every field of RunSettings, LearnerConfig ("learner") and TrainingConfig ("training") by its
// name, plus what the build fixed (replay capacity, observation size).
nlohmann::json config_json(const RunSettings& settings, const rl::LearnerConfig& learner,
                           float target_entropy, std::uint32_t replay_capacity,
                           int observation_size);
nlohmann::json row_json(const EvalRow& row);
// A learner's or a training loop's configuration: every field by its name (choices by name).
nlohmann::json learner_config_json(const rl::LearnerConfig& c);
nlohmann::json training_config_json(const rl::TrainingConfig& c);

// summary.json beside a policy file: its task and observation size, or what is wrong with it
// ("" and found false when there is none). A summary that is not valid JSON, or whose fields
// have the wrong types, is an error, never ignored.
struct RecordedRun {
  bool found = false;
  std::string task;
  int observation_size = -1;  // -1: not recorded
};
std::string read_recorded_run(const std::string& policy_path, RecordedRun& out);
// The same on summary.json's text (`where` names it in the messages); it throws nothing.
std::string parse_recorded_run(std::string_view text, const std::string& where, RecordedRun& out);

}  // namespace ccge::host::train
