#pragma once
/// @file
/// Chunk traffic for the suites that move it (transport, lan): an actor's publishing side, as
/// cher-actor encodes its chunks, and the learner's receiving side through its own inbox.

#include <cstdint>
#include <memory>
#include <string>

#include "common/messages/messages.h"
#include "common/transport/transport.h"
#include "learner/inbox.h"

namespace cher::bench {

/// Publishes `chunk` as actor `actor_id` of run `run_id` on `transport` for `seconds`, each
/// numbered and stamped as cher-actor's are: `per_second` of them a second, or as fast as they
/// can be encoded when it is 0. @returns how many were sent.
int64_t PublishChunks(transport::Transport& transport, const std::string& run_id,
                      TransitionChunk chunk, int actor_id, double seconds, double per_second);

/// The learner's inbox for run `run_id` on `transport`, expecting chunks of `prototype`'s shape,
/// started.
std::unique_ptr<learner::Inbox> StartInbox(transport::Transport* transport,
                                           const std::string& run_id,
                                           const TransitionChunk& prototype);

/// What the inbox took.
struct ChunkArrivals {
  int64_t received = 0, bytes = 0;
  int64_t gaps = 0;          ///< chunks missing between those that came (the learner's lost)
  int64_t out_of_order = 0;  ///< chunks older than one already taken from their actor
  double seconds = 0.0;      ///< from the start to the last arrival
};

/// Takes chunks from `inbox` for `seconds`, and on until none has come for `quiet_ms`.
ChunkArrivals DrainChunks(learner::Inbox& inbox, double seconds, int quiet_ms);

}  // namespace cher::bench
