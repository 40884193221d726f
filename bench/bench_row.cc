#include "bench/bench_row.h"

#include <algorithm>
#include <cstdlib>
#include <stdexcept>

namespace cher::bench {

const char* UnitName(Unit unit) {
  switch (unit) {
    case Unit::kPerS:
      return "per_s";
    case Unit::kUs:
      return "us";
    case Unit::kMs:
      return "ms";
    case Unit::kS:
      return "s";
    case Unit::kPct:
      return "pct";
    case Unit::kBytes:
      return "bytes";
    case Unit::kCount:
      return "count";
    case Unit::kPpm:
      return "ppm";
  }
  return "?";
}

std::optional<double> Ratio(const BenchRow& row) {
  if (!row.reference) return std::nullopt;
  // a rate is better when higher; every other unit is a cost, better when lower
  if (row.unit == Unit::kPerS) {
    if (*row.reference == 0.0) return std::nullopt;
    return row.ours / *row.reference;
  }
  if (row.ours == 0.0) return std::nullopt;
  return *row.reference / row.ours;
}

std::vector<int> ParseThreadCounts(const std::string& text, int cpus) {
  const std::string cpus_text = std::to_string(cpus) + (cpus == 1 ? " CPU" : " CPUs");
  std::vector<int> counts;
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    const std::string item = text.substr(start, comma == std::string::npos ? comma : comma - start);
    char* end = nullptr;
    const long n = std::strtol(item.c_str(), &end, 10);
    if (item.empty() || *end != '\0' || n < 1) {
      const std::string what =
          "--learner-threads takes thread counts separated by commas, each "
          "at least 1 (e.g. 1,2,4), got '";
      throw std::invalid_argument(what + text + "'");
    }
    if (n > cpus) {
      throw std::invalid_argument("--learner-threads names " + item + " threads but this " +
                                  "process may run on " + cpus_text + " (its affinity mask)");
    }
    if (std::find(counts.begin(), counts.end(), n) != counts.end()) {
      throw std::invalid_argument("--learner-threads names the count " + item + " twice in '" +
                                  text + "'");
    }
    counts.push_back(static_cast<int>(n));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  std::sort(counts.begin(), counts.end());
  return counts;
}

}  // namespace cher::bench
