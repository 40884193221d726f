#include "common/transport/refusal_report.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "common/transport/lcm_transport.h"
#include "common/util/check.h"

namespace cher::transport {
namespace {

// "WEIGHTS 10, EPISODES 2": each stream's count in `now` beyond `before`, largest first
std::string ByStream(const PublishRefusals& now, const PublishRefusals& before) {
  std::vector<std::pair<int64_t, std::string>> grown;
  for (const auto& [stream, count] : now.by_stream) {
    const auto it = before.by_stream.find(stream);
    const int64_t delta = count - (it == before.by_stream.end() ? 0 : it->second);
    if (delta > 0) grown.emplace_back(delta, stream);
  }
  std::sort(grown.begin(), grown.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  std::string out;
  for (const auto& [delta, stream] : grown) {
    out += (out.empty() ? "" : ", ") + stream + " " + std::to_string(delta);
  }
  return out;
}

}  // namespace

RefusalReport::RefusalReport(double period_s) : period_s_(period_s) {
  CHER_THROW_UNLESS(std::isfinite(period_s) && period_s > 0, "a refusal report's period is ",
                    period_s, " s, expected a positive number");
}

std::optional<std::string> RefusalReport::Poll(const PublishRefusals& refusals,
                                               Clock::time_point now) {
  if (refusals.total <= reported_.total) return std::nullopt;
  if (last_line_ && std::chrono::duration<double>(now - *last_line_).count() < period_s_) {
    return std::nullopt;
  }
  const int64_t count = refusals.total - reported_.total;
  std::string line = "LCM refused " + std::to_string(count) + " send" + (count == 1 ? "" : "s");
  if (last_line_) {
    line += " in the last " +
            std::to_string(std::lround(std::chrono::duration<double>(now - *last_line_).count())) +
            " s";
  }
  line += ": " + ByStream(refusals, reported_) + " (last: " + ErrnoText(refusals.last_errno) +
          "); each is lost like a dropped datagram, and the run goes on";
  reported_ = refusals;
  last_line_ = now;
  return line;
}

std::optional<std::string> RefusalReport::Totals(const PublishRefusals& refusals) {
  if (refusals.total == 0) return std::nullopt;
  return "LCM refused " + std::to_string(refusals.total) + " send" +
         (refusals.total == 1 ? "" : "s") + " in all: " + ByStream(refusals, PublishRefusals{}) +
         " (last: " + ErrnoText(refusals.last_errno) + ")";
}

}  // namespace cher::transport
