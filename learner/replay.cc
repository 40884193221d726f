#include "learner/replay.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "common/config/run_config.h"
#include "common/nn/threads.h"
#include "common/rl/checkpoint_file.h"
#include "common/rl/learner_core.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/transport/event_log.h"
#include "common/util/check.h"
#include "common/util/thread_pool.h"
#include "inspect/wire_types.h"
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

}  // namespace

ReplayResult ReplayJournal(const std::string& journal, const std::string& out_dir,
                           std::optional<int64_t> until_step, int threads) {
  CHER_THROW_UNLESS(threads >= 0, "replay threads must be at least 1 (0: the run's), got ",
                    threads);
  const std::string checkpoint = rl::CheckpointPaths(out_dir).latest;
  CHER_THROW_UNLESS(!fs::exists(checkpoint), "--out ", out_dir,
                    " already holds a checkpoint; a replay never overwrites one");
  transport::LogReader reader(journal);

  // the config: the journal's first event
  auto first = reader.Next();
  CHER_THROW_UNLESS(first.has_value(), journal, " holds no events",
                    reader.damage() ? " (" + reader.damage()->reason + ")" : "");
  const auto parts = inspect::SplitChannel(first->channel);
  CHER_THROW_UNLESS(parts && parts->second == "CONFIG", journal, ": the first event is on ",
                    first->channel, ", expected CHER/<run>/CONFIG");
  t::Expectations any;
  auto config_message = t::Decode<ConfigMessage>(first->data, any);
  CHER_THROW_UNLESS(config_message.ok(), journal,
                    ": the CONFIG event does not decode: ", config_message.error().message);
  const ConfigMessage& cm = config_message.value();
  const config::RunConfig config = config::ParseRunConfig(cm.config_toml, journal + " CONFIG");
  CHER_THROW_UNLESS(config::ConfigHash(config) == cm.config_hash, journal,
                    ": the journal's config hashes to ", config::ConfigHash(config),
                    ", its CONFIG message says ", cm.config_hash);
  const rl::TaskSpec task = config::TaskOf(config);

  ReplayResult result;
  result.run_id = config.run.run_id;
  const int run_threads =
      config.learner.threads > 0 ? config.learner.threads : config::AutoLearnerThreads();
  result.threads = threads > 0 ? threads : std::min(run_threads, AvailableCpus());
  nn::SetThreads(result.threads);
  const std::string transitions = t::ChannelName(config.run.run_id, t::Stream::kTransitions);
  const std::string ingest = t::ChannelName(config.run.run_id, t::Stream::kIngest);
  const std::string config_channel = t::ChannelName(config.run.run_id, t::Stream::kConfig);
  t::Expectations expect;
  expect.run_id = config.run.run_id;
  expect.dims = t::ExpectedDims{task.shape.obs_dim, task.shape.context_dim, task.shape.goal_dim,
                                task.shape.action_dim, static_cast<int32_t>(task.image.size())};

  // a resumed run: where each later incarnation started (pass 1), so that this pass can keep
  // the state at that point and go on from it when the incarnation's events begin
  const std::map<int64_t, ResumePoint> resumes =
      FindResumePoints(journal, transitions, ingest, expect, cm.learner_incarnation);
  std::map<int64_t, std::string> snapshots;  // by incarnation: the state it resumed from
  std::set<int64_t> started = {cm.learner_incarnation};
  int64_t incarnation = cm.learner_incarnation;

  // the live learner's path: Ingest, then RunDueUpdates, chunk by chunk
  auto core = std::make_unique<rl::LearnerCore>(config.algo, task);
  std::optional<TransitionChunk> last_chunk;
  int64_t updates_before = 0;
  bool done = false;
  while (!done) {
    auto event = reader.Next();
    if (!event) break;
    if (event->channel == transitions) {
      auto chunk = t::Decode<TransitionChunk>(event->data, expect);
      CHER_THROW_UNLESS(chunk.ok(), journal, ": chunk at byte ", event->offset,
                        " does not decode: ", chunk.error().message);
      updates_before = core->metrics().updates_worker;
      const auto learn_start = std::chrono::steady_clock::now();
      core->Ingest(chunk.value());
      core->RunDueUpdates();
      result.learn_s +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - learn_start).count();
      ++result.chunks;
      last_chunk = std::move(chunk).value();
    } else if (event->channel == ingest) {
      auto record = t::Decode<IngestRecord>(event->data, expect);
      CHER_THROW_UNLESS(record.ok(), journal, ": ingest record at byte ", event->offset,
                        " does not decode: ", record.error().message);
      const IngestRecord& r = record.value();
      CHER_THROW_UNLESS(r.learner_incarnation == incarnation, journal,
                        ": ingest record of learner incarnation ", r.learner_incarnation,
                        " among the events of incarnation ", incarnation, " (byte ", event->offset,
                        ")");
      if (r.seqs.empty()) {
        // an incarnation's start record: the state it starts from, which the replay must hold
        CHER_THROW_UNLESS(!last_chunk && r.learner_steps == core->metrics().steps &&
                              r.updates_before == core->metrics().updates_worker,
                          journal, ": learner incarnation ", incarnation, " starts at steps ",
                          r.learner_steps, ", updates ", r.updates_before,
                          "; the replay holds steps ", core->metrics().steps, ", updates ",
                          core->metrics().updates_worker);
      } else {
        CHER_THROW_UNLESS(last_chunk.has_value() && r.seqs.size() == 1 &&
                              r.actor_ids[0] == last_chunk->actor_id &&
                              r.actor_incarnations[0] == last_chunk->actor_incarnation &&
                              r.seqs[0] == last_chunk->seq,
                          journal, ": ingest record ", r.record_index,
                          " does not name the chunk journaled before it");
        CHER_THROW_UNLESS(r.updates_before == updates_before &&
                              r.updates_after == core->metrics().updates_worker &&
                              r.learner_steps == core->metrics().steps,
                          journal, ": ingest record ", r.record_index, " says steps ",
                          r.learner_steps, ", updates ", r.updates_before, " -> ", r.updates_after,
                          "; the replay has steps ", core->metrics().steps, ", updates ",
                          updates_before, " -> ", core->metrics().updates_worker);
      }
      ++result.records;
      last_chunk.reset();
      // the latest match wins: a learner that passed the point again wrote the checkpoint
      for (const auto& [later, point] : resumes) {
        if (started.count(later) == 0 &&
            point.Matches(core->metrics().steps, core->metrics().updates_worker)) {
          std::ostringstream state;
          core->Save(state, config.learner.checkpoint_replay);
          snapshots[later] = state.str();
        }
      }
      if (until_step && core->metrics().steps >= *until_step) done = true;
    } else if (event->channel == config_channel) {
      auto again = t::Decode<ConfigMessage>(event->data, any);
      CHER_THROW_UNLESS(again.ok() && again.value().config_hash == cm.config_hash, journal,
                        ": the CONFIG at byte ", event->offset,
                        " is not this run's config (a journal of two runs?)");
      incarnation = again.value().learner_incarnation;
      started.insert(incarnation);
      last_chunk.reset();  // a chunk whose record a kill cut away was the dead learner's
      const auto resume = resumes.find(incarnation);
      if (resume == resumes.end()) continue;  // an incarnation that ingested nothing
      ++result.resumes;
      if (resume->second.steps == 0 && resume->second.updates == 0) {
        core = std::make_unique<rl::LearnerCore>(config.algo, task);  // before any checkpoint
        continue;
      }
      const auto snapshot = snapshots.find(incarnation);
      CHER_THROW_UNLESS(snapshot != snapshots.end(), journal, ": learner incarnation ", incarnation,
                        " resumed at step ", resume->second.steps, " (", resume->second.updates,
                        " worker updates), a state no earlier part of the journal reaches");
      std::istringstream state(snapshot->second);
      core->Load(state);
    }
  }
  CHER_THROW_UNLESS(done || !reader.damage(), journal, " is damaged at byte ",
                    reader.damage() ? reader.damage()->offset : 0, ": ",
                    reader.damage() ? reader.damage()->reason : "");

  result.steps = core->metrics().steps;
  result.updates_worker = core->metrics().updates_worker;
  result.params = inspect::HashParams(*core);
  fs::create_directories(out_dir + "/checkpoints");
  std::ostringstream out;
  core->Save(out, config.learner.checkpoint_replay);
  WriteFileAtomically(checkpoint, rl::EncodeCheckpoint(out.str(), ""));
  WriteFileAtomically(out_dir + "/config.toml", cm.config_toml);
  WriteFileAtomically(out_dir + "/params.txt", inspect::ToText(result.params));
  return result;
}

}  // namespace cher::learner
