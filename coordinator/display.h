#pragma once
/// @file
/// Numbers as the coordinator's tables and lines show them to a reader (the report, status,
/// train's progress, the ledger): fixed decimals, and "-" where there is no number. CSV files
/// write theirs with cher::Cell (util/csv.h) instead.

#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

namespace cher::coordinator {

/// `value` with `digits` decimals; "-" when it is missing or not finite.
inline std::string Decimal(std::optional<double> value, int digits = 3) {
  if (!value || !std::isfinite(*value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, *value);
  return buffer;
}

/// A p-value: three decimals, or "< 0.001"; "-" when there is none.
inline std::string PValue(double p) {
  if (!std::isfinite(p)) return "-";
  return p < 0.001 ? "< 0.001" : Decimal(p, 3);
}

}  // namespace cher::coordinator
