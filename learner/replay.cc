#include "learner/replay.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/config/run_config.h"
#include "common/rl/learner_core.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/util/check.h"
#include "inspect/log_reader.h"
#include "inspect/wire_types.h"
#include "learner/run_files.h"

namespace cher::learner {

namespace t = cher::transport;
namespace fs = std::filesystem;

ReplayResult ReplayJournal(const std::string& journal, const std::string& out_dir,
                           std::optional<int64_t> until_step) {
  const std::string checkpoint = out_dir + "/checkpoints/latest.ckpt";
  CHER_THROW_UNLESS(!fs::exists(checkpoint), "--out ", out_dir,
                    " already holds a checkpoint; a replay never overwrites one");
  inspect::LogReader reader(journal);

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
  const std::string transitions = t::ChannelName(config.run.run_id, t::Stream::kTransitions);
  const std::string ingest = t::ChannelName(config.run.run_id, t::Stream::kIngest);
  const std::string config_channel = t::ChannelName(config.run.run_id, t::Stream::kConfig);
  t::Expectations expect;
  expect.run_id = config.run.run_id;
  expect.dims = t::ExpectedDims{task.shape.obs_dim, task.shape.context_dim, task.shape.goal_dim,
                                task.shape.action_dim};

  // the live learner's path: Ingest, then RunDueUpdates, chunk by chunk
  rl::LearnerCore core(config.algo, task);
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
      updates_before = core.metrics().updates_worker;
      const auto learn_start = std::chrono::steady_clock::now();
      core.Ingest(chunk.value());
      core.RunDueUpdates();
      result.learn_s +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - learn_start).count();
      ++result.chunks;
      last_chunk = std::move(chunk).value();
    } else if (event->channel == ingest) {
      auto record = t::Decode<IngestRecord>(event->data, expect);
      CHER_THROW_UNLESS(record.ok(), journal, ": ingest record at byte ", event->offset,
                        " does not decode: ", record.error().message);
      const IngestRecord& r = record.value();
      CHER_THROW_UNLESS(r.learner_incarnation == cm.learner_incarnation, journal,
                        ": ingest record of learner incarnation ", r.learner_incarnation,
                        " after the config of ", cm.learner_incarnation,
                        ": a resumed run, which replay does not support");
      CHER_THROW_UNLESS(last_chunk.has_value() && r.seqs.size() == 1 &&
                            r.actor_ids[0] == last_chunk->actor_id &&
                            r.actor_incarnations[0] == last_chunk->actor_incarnation &&
                            r.seqs[0] == last_chunk->seq,
                        journal, ": ingest record ", r.record_index,
                        " does not name the chunk journaled before it");
      CHER_THROW_UNLESS(r.updates_before == updates_before &&
                            r.updates_after == core.metrics().updates_worker &&
                            r.learner_steps == core.metrics().steps,
                        journal, ": ingest record ", r.record_index, " says steps ",
                        r.learner_steps, ", updates ", r.updates_before, " -> ", r.updates_after,
                        "; the replay has steps ", core.metrics().steps, ", updates ",
                        updates_before, " -> ", core.metrics().updates_worker);
      ++result.records;
      last_chunk.reset();
      if (until_step && core.metrics().steps >= *until_step) done = true;
    } else if (event->channel == config_channel) {
      auto again = t::Decode<ConfigMessage>(event->data, any);
      CHER_THROW_UNLESS(again.ok() && again.value().learner_incarnation == cm.learner_incarnation,
                        journal, ": a second learner incarnation's CONFIG at byte ", event->offset,
                        ": a resumed run, which replay does not support");
    }
  }
  CHER_THROW_UNLESS(done || !reader.damage(), journal, " is damaged at byte ",
                    reader.damage() ? reader.damage()->offset : 0, ": ",
                    reader.damage() ? reader.damage()->reason : "");

  result.steps = core.metrics().steps;
  result.updates_worker = core.metrics().updates_worker;
  result.params = inspect::HashParams(core);
  fs::create_directories(out_dir + "/checkpoints");
  std::ostringstream out;
  core.Save(out, config.learner.checkpoint_replay);
  WriteFileAtomically(checkpoint, out.str());
  WriteFileAtomically(out_dir + "/config.toml", cm.config_toml);
  WriteFileAtomically(out_dir + "/params.txt", inspect::ToText(result.params));
  return result;
}

}  // namespace cher::learner
