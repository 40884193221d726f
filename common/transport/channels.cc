#include "common/transport/channels.h"

#include "common/util/check.h"

namespace cher::transport {
namespace {

constexpr std::string_view kPrefix = "CHER/";
/// The longest stream suffix ("EVAL_WEIGHTS").
constexpr size_t kLongestStream = 12;

}  // namespace

std::string_view StreamName(Stream stream) {
  switch (stream) {
    case Stream::kTransitions:
      return "TRANSITIONS";
    case Stream::kWeights:
      return "WEIGHTS";
    case Stream::kEpisodes:
      return "EPISODES";
    case Stream::kMetrics:
      return "METRICS";
    case Stream::kHeartbeat:
      return "HEARTBEAT";
    case Stream::kControl:
      return "CONTROL";
    case Stream::kIngest:
      return "INGEST";
    case Stream::kConfig:
      return "CONFIG";
    case Stream::kEvalWeights:
      return "EVAL_WEIGHTS";
  }
  CHER_THROW_UNLESS(false, "unknown stream ", static_cast<int>(stream));
  return {};
}

void CheckRunId(std::string_view run_id) {
  CHER_THROW_UNLESS(!run_id.empty(), "run_id is empty, expected <env>-<algo>-s<seed>-<hex6>");
  for (size_t i = 0; i < run_id.size(); ++i) {
    const char c = run_id[i];
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_' || c == '.';
    CHER_THROW_UNLESS(ok, "run_id '", run_id, "' holds character code ",
                      static_cast<int>(static_cast<unsigned char>(c)), " at position ", i,
                      ", expected only letters, digits, '-', '_' and '.'");
  }
  const size_t longest = kPrefix.size() + run_id.size() + 1 + kLongestStream;
  CHER_THROW_UNLESS(longest <= kMaxChannelLength, "run_id '", run_id, "' is ", run_id.size(),
                    " characters, making channel names of ", longest,
                    " characters; LCM allows at most ", kMaxChannelLength,
                    " (run_id <= ", kMaxChannelLength - kPrefix.size() - 1 - kLongestStream, ")");
}

std::string ChannelName(std::string_view run_id, Stream stream) {
  CheckRunId(run_id);
  std::string name(kPrefix);
  name += run_id;
  name += '/';
  name += StreamName(stream);
  return name;
}

std::string RunChannelPattern(std::string_view run_id) {
  CheckRunId(run_id);
  // '.' is the only regex metacharacter a valid run_id may hold
  std::string pattern(kPrefix);
  for (const char c : run_id) {
    if (c == '.') pattern += '\\';
    pattern += c;
  }
  return pattern + "/[A-Z_]+";
}

}  // namespace cher::transport
