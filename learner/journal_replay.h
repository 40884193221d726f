#pragma once
/// @file
/// `cher-learner --replay JOURNAL --out DIR [--until-step N]`: rebuilds a run's learner from its
/// journal alone. The journal's CONFIG event gives the resolved config; every journaled chunk is
/// then applied in journal order exactly as the live learner applied it (LearnerCore::Ingest,
/// then RunDueUpdates), and every INGEST record that follows a chunk is checked against the
/// rebuilt learner (same chunk, same step and update counts), so a replay that drifts stops at
/// the first record it disagrees with. A resumed run replays too: each later incarnation's
/// first ingest record says the steps and updates it resumed from; the replay keeps its state at
/// the last record that reached them, and continues from that state where the incarnation's
/// events begin (what the killed learner ingested after its checkpoint is replayed, then set
/// aside, as the resumed learner set it aside).

#include <cstdint>
#include <optional>
#include <string>

#include "common/rl/params_hash.h"

namespace cher::learner {

/// What a replay did.
struct ReplayResult {
  std::string run_id;
  int64_t chunks = 0;   ///< chunks applied
  int64_t records = 0;  ///< ingest records checked
  int64_t resumes = 0;  ///< learner incarnations after the first, each continued from its state
  int64_t steps = 0;    ///< environment steps ingested
  int64_t updates_worker = 0;
  /// Seconds spent in the learner's own work (LearnerCore::Ingest and RunDueUpdates), without
  /// reading or decoding the journal: the learner's rate measured alone (cher-bench e2e).
  double learn_s = 0.0;
  int threads = 1;  ///< threads the products used
  /// How the worker's critic multiplied (nn::PrecisionName), as its run's nn.precision says.
  std::string precision = "fp32";
  rl::ParamsHash params;  ///< hash of the rebuilt learner's parameters
};

/// Replays `journal` into `out_dir` (created; must not hold a checkpoint already): writes
/// out_dir/config.toml (the journal's config), out_dir/checkpoints/latest.ckpt (the rebuilt
/// learner) and out_dir/params.txt (its parameter hash). With `until_step`, stops after the
/// first chunk that brings the ingested steps to at least that many. The products use `threads`
/// (0: the run's learner.threads, at most the CPUs available): any count gives the same weights.
/// @throws cher::Error when the journal has no CONFIG first, a resumed incarnation starts from a
/// state the journal never reaches, the journal is damaged before its end, or it disagrees with
/// the rebuilt learner.
ReplayResult ReplayJournal(const std::string& journal, const std::string& out_dir,
                           std::optional<int64_t> until_step, int threads = 0);

}  // namespace cher::learner
