#pragma once
/// @file
/// Accumulates an actor's steps into TransitionChunks of a fixed number of steps, fewer where
/// that many would not fit one datagram (the tasks with frames).

#include <cstdint>
#include <string>
#include <vector>

#include "common/messages/messages.h"

namespace cher::rl {

/// One acted step, as the actor saw it.
struct StepRecord {
  const float* obs = nullptr;
  const float* next_obs = nullptr;
  const float* context = nullptr;
  const float* next_context = nullptr;
  const float* goal = nullptr;  ///< may be null when goal_dim is 0
  const float* action = nullptr;
  float reward = 0.f;
  int32_t episode_step = 0;
  int64_t episode_index = 0;
  bool period_start = false;
  bool subgoal_tested = false;
  bool done = false;
  bool truncated = false;
  const double* info = nullptr;         ///< info_names.size() values
  const uint8_t* image = nullptr;       ///< the frame of obs (image_bytes; null without frames)
  const uint8_t* next_image = nullptr;  ///< the frame of next_obs
};

/// Bytes a chunk may take on the wire: one datagram, LCM's fragmentation size less headers.
inline constexpr int64_t kChunkByteBudget = 60000;

/// Steps per chunk: `chunk_steps`, or as many as fit kChunkByteBudget when fewer do (at least 1).
int ChunkStepsWithinBudget(const TransitionChunk& header, int num_info, int chunk_steps);

/// Builds chunks of `chunk_steps` steps with consecutive seq numbers.
class ChunkBuilder {
 public:
  /// `header` supplies run_id, actor id and incarnation, env name, config hash and dimensions
  /// (image_bytes among them); chunks hold ChunkStepsWithinBudget(header, ..., chunk_steps) steps.
  ChunkBuilder(const TransitionChunk& header, std::vector<std::string> info_names, int chunk_steps);

  /// Appends a step; returns true when the chunk is full and ready (see chunk()).
  bool Add(const StepRecord& step);

  /// Whether any step waits in the current chunk.
  bool empty() const { return chunk_.num_steps == 0; }

  /// The current chunk (full after Add returned true, or partial before a flush). Seq, weights
  /// version and actor steps are filled when the chunk's first step is added.
  const TransitionChunk& chunk() const { return chunk_; }

  /// Sets the weights version that acts on the next steps (recorded per chunk).
  void set_weights(int64_t learner_incarnation, int64_t version) {
    learner_incarnation_ = learner_incarnation;
    weights_version_ = version;
  }

  /// Stamps the current chunk's send time (microseconds since the Unix epoch).
  void set_utime(int64_t utime) { chunk_.utime = utime; }

  /// Starts the next chunk after the current one was published.
  void Clear();

  int64_t next_seq() const { return next_seq_; }
  int chunk_steps() const { return chunk_steps_; }
  int64_t actor_steps() const { return actor_steps_; }

 private:
  TransitionChunk chunk_;
  int chunk_steps_;
  int64_t next_seq_ = 0;
  int64_t actor_steps_ = 0;
  int64_t learner_incarnation_ = 0;
  int64_t weights_version_ = -1;
};

}  // namespace cher::rl
