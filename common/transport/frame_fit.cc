#include "common/transport/frame_fit.h"

#include <algorithm>

#include "common/transport/codec.h"
#include "common/transport/lcm_transport.h"

namespace cher::transport {

int64_t DatagramBytes(const std::string& channel, int64_t encoded_bytes) {
  constexpr int64_t kLcmShortHeaderBytes = 8;  // magic and sequence number
  return kLcmShortHeaderBytes + static_cast<int64_t>(channel.size()) + 1 + encoded_bytes;
}

int ChunkStepsForUrl(const TransitionChunk& header, int chunk_steps, const std::string& url,
                     const std::string& channel) {
  if (UrlTtl(url) == 0 || header.image_bytes > 0) return chunk_steps;
  // the encoding grows by the same bytes with every step: its size at 1 and 2 steps says all
  TransitionChunk chunk = header;
  const auto num_info = static_cast<int32_t>(header.info_names.size());
  chunk.Resize(1, num_info);
  const int64_t one = DatagramBytes(channel, static_cast<int64_t>(Encode(chunk).size()));
  chunk.Resize(2, num_info);
  const int64_t per_step = DatagramBytes(channel, static_cast<int64_t>(Encode(chunk).size())) - one;
  const int64_t fit = 1 + std::max<int64_t>(0, (kFrameDatagramBytes - one) / per_step);
  return static_cast<int>(std::min<int64_t>(chunk_steps, fit));
}

}  // namespace cher::transport
