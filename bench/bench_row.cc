#include "bench/bench_row.h"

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

}  // namespace cher::bench
