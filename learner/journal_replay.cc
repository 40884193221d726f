#include "learner/journal_replay.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "common/config/run_config.h"
#include "common/nn/precision.h"
#include "common/nn/threads.h"
#include "common/rl/checkpoint_file.h"
#include "common/rl/learner_core.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/transport/event_log.h"
#include "common/transport/wire_types.h"
#include "common/util/check.h"
#include "common/util/thread_pool.h"
#include "learner/run_files.h"

namespace cher::learner {

namespace t = cher::transport;
namespace fs = std::filesystem;

namespace {

// The state a resumed incarnation started from: the steps and worker updates its start record
// (the ingest record of no chunks it journals after its CONFIG) names. A journal written before
// start records gives them by its first ingest record instead: the updates before that chunk,
// and the steps before it (its learner_steps less the chunk's steps when the chunk was
// accepted, which is the rule; as they are when it was not).
struct ResumePoint {
  int64_t steps = 0, updates = 0;
  int64_t steps_if_rejected = 0;
  bool Matches(int64_t at_steps, int64_t at_updates) const {
    return at_updates == updates && (at_steps == steps || at_steps == steps_if_rejected);
  }
};

std::map<int64_t, ResumePoint> FindResumePoints(const std::string& journal,
                                                const std::string& transitions,
                                                const std::string& ingest,
                                                const t::Expectations& expect,
                                                int64_t first_incarnation) {
  std::map<int64_t, ResumePoint> points;
  transport::LogReader reader(journal);
  // kept undecoded: only a journal without start records needs a chunk's size
  std::vector<uint8_t> last_chunk;
  while (auto event = reader.Next()) {
    if (event->channel == transitions) {
      last_chunk = std::move(event->data);
    } else if (event->channel == ingest) {
      auto record = t::Decode<IngestRecord>(event->data, expect);
      if (!record.ok()) continue;  // the replay pass names it
      const IngestRecord& r = record.value();
      if (r.learner_incarnation == first_incarnation || points.count(r.learner_incarnation)) {
        continue;
      }
      ResumePoint point;
      point.updates = r.updates_before;
      point.steps = point.steps_if_rejected = r.learner_steps;
      if (!r.seqs.empty()) {  // no start record: the first chunk's steps come off
        auto chunk = t::Decode<TransitionChunk>(last_chunk, expect);
        if (chunk.ok()) point.steps -= chunk.value().num_steps;
      }
      points[r.learner_incarnation] = point;
    }
  }
  return points;
}

// The journal's first event: the run's config, checked against the hash it was sent with.
struct JournalConfig {
  ConfigMessage message;
  config::RunConfig config;
  rl::TaskSpec task;
};

JournalConfig ReadJournalConfig(transport::LogReader& reader, const std::string& journal) {
  auto first = reader.Next();
  CHER_THROW_UNLESS(first.has_value(), journal, " holds no events",
                    reader.damage() ? " (" + reader.damage()->reason + ")" : "");
  const auto parts = transport::SplitChannel(first->channel);
  CHER_THROW_UNLESS(parts && parts->second == "CONFIG", journal, ": the first event is on ",
                    first->channel, ", expected CHER/<run>/CONFIG");
  auto config_message = t::Decode<ConfigMessage>(first->data, t::Expectations{});
  CHER_THROW_UNLESS(config_message.ok(), journal,
                    ": the CONFIG event does not decode: ", config_message.error().message);
  JournalConfig out;
  out.message = config_message.value();
  out.config = config::ParseRunConfig(out.message.config_toml, journal + " CONFIG");
  CHER_THROW_UNLESS(config::ConfigHash(out.config) == out.message.config_hash, journal,
                    ": the journal's config hashes to ", config::ConfigHash(out.config),
                    ", its CONFIG message says ", out.message.config_hash);
  out.task = config::TaskOf(out.config);
  return out;
}

// The live learner's path over the journal's events after its CONFIG: Ingest, then
// RunDueUpdates, chunk by chunk, each ingest record checked against the rebuilt learner, and
// each later incarnation continued from the state it resumed from.
class Replayer {
 public:
  Replayer(const std::string& journal, const JournalConfig& jc, std::optional<int64_t> until_step,
           ReplayResult* result)
      : journal_(journal), jc_(jc), until_step_(until_step), result_(result) {
    const std::string& run = jc.config.run.run_id;
    transitions_ = t::ChannelName(run, t::Stream::kTransitions);
    ingest_ = t::ChannelName(run, t::Stream::kIngest);
    config_channel_ = t::ChannelName(run, t::Stream::kConfig);
    const rl::TaskShape& shape = jc.task.shape;
    expect_.run_id = run;
    expect_.dims = t::ExpectedDims{shape.obs_dim, shape.context_dim, shape.goal_dim,
                                   shape.action_dim, static_cast<int32_t>(jc.task.image.size())};
    // a resumed run: where each later incarnation started (pass 1), so that this pass can keep
    // the state at that point and go on from it when the incarnation's events begin
    resumes_ =
        FindResumePoints(journal, transitions_, ingest_, expect_, jc.message.learner_incarnation);
    incarnation_ = jc.message.learner_incarnation;
    started_ = {incarnation_};
    core_ = std::make_unique<rl::LearnerCore>(jc.config.algo, jc.task);
  }

  // @returns whether `until_step` was reached (else the journal ended)
  bool Run(transport::LogReader& reader) {
    while (auto event = reader.Next()) {
      if (event->channel == transitions_) {
        OnChunk(*event);
      } else if (event->channel == ingest_) {
        if (OnRecord(*event)) return true;
      } else if (event->channel == config_channel_) {
        OnConfig(*event);
      }
    }
    return false;
  }

  rl::LearnerCore& core() { return *core_; }

 private:
  const rl::LearnerMetrics& metrics() const { return core_->metrics(); }

  void OnChunk(const transport::LogEvent& event) {
    auto chunk = t::Decode<TransitionChunk>(event.data, expect_);
    CHER_THROW_UNLESS(chunk.ok(), journal_, ": chunk at byte ", event.offset,
                      " does not decode: ", chunk.error().message);
    updates_before_ = metrics().updates_worker;
    const auto learn_start = std::chrono::steady_clock::now();
    core_->Ingest(chunk.value());
    core_->RunDueUpdates();
    result_->learn_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - learn_start).count();
    ++result_->chunks;
    last_chunk_ = std::move(chunk).value();
  }

  // @returns whether `until_step` is reached
  bool OnRecord(const transport::LogEvent& event) {
    auto record = t::Decode<IngestRecord>(event.data, expect_);
    CHER_THROW_UNLESS(record.ok(), journal_, ": ingest record at byte ", event.offset,
                      " does not decode: ", record.error().message);
    const IngestRecord& r = record.value();
    CHER_THROW_UNLESS(r.learner_incarnation == incarnation_, journal_,
                      ": ingest record of learner incarnation ", r.learner_incarnation,
                      " among the events of incarnation ", incarnation_, " (byte ", event.offset,
                      ")");
    if (r.seqs.empty()) {
      CheckStartRecord(r);
    } else {
      CheckRecord(r);
    }
    ++result_->records;
    last_chunk_.reset();
    // the latest match wins: a learner that passed the point again wrote the checkpoint
    for (const auto& [later, point] : resumes_) {
      if (started_.count(later) == 0 && point.Matches(metrics().steps, metrics().updates_worker)) {
        std::ostringstream state;
        core_->Save(state, jc_.config.learner.checkpoint_replay);
        snapshots_[later] = state.str();
      }
    }
    return until_step_ && metrics().steps >= *until_step_;
  }

  // an incarnation's start record: the state it starts from, which the replay must hold
  void CheckStartRecord(const IngestRecord& r) const {
    CHER_THROW_UNLESS(!last_chunk_ && r.learner_steps == metrics().steps &&
                          r.updates_before == metrics().updates_worker,
                      journal_, ": learner incarnation ", incarnation_, " starts at steps ",
                      r.learner_steps, ", updates ", r.updates_before, "; the replay holds steps ",
                      metrics().steps, ", updates ", metrics().updates_worker);
  }

  // a chunk's record: it names the chunk journaled before it, and the learner's counts after it
  void CheckRecord(const IngestRecord& r) const {
    CHER_THROW_UNLESS(last_chunk_.has_value() && r.seqs.size() == 1 &&
                          r.actor_ids[0] == last_chunk_->actor_id &&
                          r.actor_incarnations[0] == last_chunk_->actor_incarnation &&
                          r.seqs[0] == last_chunk_->seq,
                      journal_, ": ingest record ", r.record_index,
                      " does not name the chunk journaled before it");
    CHER_THROW_UNLESS(
        r.updates_before == updates_before_ && r.updates_after == metrics().updates_worker &&
            r.learner_steps == metrics().steps,
        journal_, ": ingest record ", r.record_index, " says steps ", r.learner_steps, ", updates ",
        r.updates_before, " -> ", r.updates_after, "; the replay has steps ", metrics().steps,
        ", updates ", updates_before_, " -> ", metrics().updates_worker);
  }

  // a later incarnation's CONFIG: it continues from the state its first record names
  void OnConfig(const transport::LogEvent& event) {
    auto again = t::Decode<ConfigMessage>(event.data, t::Expectations{});
    CHER_THROW_UNLESS(again.ok() && again.value().config_hash == jc_.message.config_hash, journal_,
                      ": the CONFIG at byte ", event.offset,
                      " is not this run's config (a journal of two runs?)");
    incarnation_ = again.value().learner_incarnation;
    started_.insert(incarnation_);
    last_chunk_.reset();  // a chunk whose record a kill cut away was the dead learner's
    const auto resume = resumes_.find(incarnation_);
    if (resume == resumes_.end()) return;  // an incarnation that ingested nothing
    ++result_->resumes;
    if (resume->second.steps == 0 && resume->second.updates == 0) {
      core_ =
          std::make_unique<rl::LearnerCore>(jc_.config.algo, jc_.task);  // before any checkpoint
      return;
    }
    const auto snapshot = snapshots_.find(incarnation_);
    CHER_THROW_UNLESS(snapshot != snapshots_.end(), journal_, ": learner incarnation ",
                      incarnation_, " resumed at step ", resume->second.steps, " (",
                      resume->second.updates,
                      " worker updates), a state no earlier part of the journal reaches");
    std::istringstream state(snapshot->second);
    core_->Load(state);
  }

  const std::string& journal_;
  const JournalConfig& jc_;
  const std::optional<int64_t> until_step_;
  ReplayResult* result_;
  std::string transitions_, ingest_, config_channel_;
  t::Expectations expect_;
  std::map<int64_t, ResumePoint> resumes_;
  std::map<int64_t, std::string> snapshots_;  // by incarnation: the state it resumed from
  std::set<int64_t> started_;
  int64_t incarnation_ = 0;
  std::unique_ptr<rl::LearnerCore> core_;
  std::optional<TransitionChunk> last_chunk_;
  int64_t updates_before_ = 0;
};

}  // namespace

ReplayResult ReplayJournal(const std::string& journal, const std::string& out_dir,
                           std::optional<int64_t> until_step, int threads) {
  CHER_THROW_UNLESS(threads >= 0, "replay threads must be at least 1 (0: the run's), got ",
                    threads);
  const std::string checkpoint = rl::CheckpointPaths(out_dir).latest;
  CHER_THROW_UNLESS(!fs::exists(checkpoint), "--out ", out_dir,
                    " already holds a checkpoint; a replay never overwrites one");
  transport::LogReader reader(journal);
  const JournalConfig jc = ReadJournalConfig(reader, journal);

  ReplayResult result;
  result.run_id = jc.config.run.run_id;
  const int run_threads =
      jc.config.learner.threads > 0 ? jc.config.learner.threads : config::AutoLearnerThreads();
  result.threads = threads > 0 ? threads : std::min(run_threads, AvailableCpus());
  nn::SetThreads(result.threads);

  Replayer replayer(journal, jc, until_step, &result);
  const bool reached = replayer.Run(reader);
  CHER_THROW_UNLESS(reached || !reader.damage(), journal, " is damaged at byte ",
                    reader.damage() ? reader.damage()->offset : 0, ": ",
                    reader.damage() ? reader.damage()->reason : "");

  rl::LearnerCore& core = replayer.core();
  result.steps = core.metrics().steps;
  result.updates_worker = core.metrics().updates_worker;
  result.params = rl::HashParams(core);
  result.precision = nn::PrecisionName(core.worker().critic1().precision());
  fs::create_directories(out_dir + "/checkpoints");
  std::ostringstream out;
  core.Save(out, jc.config.learner.checkpoint_replay);
  WriteFileAtomically(checkpoint, rl::EncodeCheckpoint(out.str(), ""));
  WriteFileAtomically(out_dir + "/config.toml", jc.message.config_toml);
  WriteFileAtomically(out_dir + "/params.txt", rl::ToText(result.params));
  return result;
}

}  // namespace cher::learner
