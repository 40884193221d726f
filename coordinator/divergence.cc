#include "coordinator/divergence.h"

#include <cmath>
#include <cstdio>
#include <vector>

#include "coordinator/display.h"

namespace cher::coordinator {

ValueBounds BoundsOf(const config::RunConfig& c) {
  ValueBounds b;
  const double r = c.task.reward_bound * c.task.reward_scale;
  if (c.algo.algo == rl::Algo::kTd3) {
    if (r > 0) b.flat = (1 + kValueBoundMargin) * r / (1 - c.algo.worker.gamma);
    return b;
  }
  b.worker_at_most_zero = true;
  if (r > 0 && c.algo.algo != rl::Algo::kHac) {
    b.manager = (1 + kValueBoundMargin) * c.algo.meta_period * r / (1 - c.algo.manager.gamma);
  }
  return b;
}

std::optional<std::pair<double, std::string>> FindDivergence(const CsvTable& progress,
                                                             const ValueBounds& bounds) {
  const std::vector<double> steps = progress.Numbers("steps");
  // an absent column reads NaN in every row: only a column present can diverge
  std::vector<std::pair<std::string, std::vector<double>>> values;
  for (const char* column : {"critic_loss_worker", "critic_loss_manager", "actor_loss_worker",
                             "actor_loss_manager", "q_worker"}) {
    if (progress.Find(column)) values.emplace_back(column, progress.Numbers(column));
  }
  struct Bound {
    const char* column;
    double limit;
    bool absolute;  // |value| ≤ limit, else value ≤ limit
    const char* why;
  };
  std::vector<std::pair<Bound, std::vector<double>>> bounded;
  auto bound = [&](const Bound& b) {
    if (progress.Find(b.column)) bounded.emplace_back(b, progress.Numbers(b.column));
  };
  if (bounds.worker_at_most_zero) {
    bound({"q_worker", kWorkerValueMargin, false, "its bound 0 (the worker's rewards are <= 0)"});
  }
  if (bounds.flat > 0) bound({"q_worker_critic", bounds.flat, true, "r_max/(1 - gamma)"});
  if (bounds.manager > 0) {
    bound({"q_manager", bounds.manager, true, "k r_max/(1 - gamma) of the manager's rewards"});
  }
  for (size_t row = 0; row < steps.size(); ++row) {
    const std::string at = " at step " + Decimal(steps[row], 0);
    for (const auto& [column, v] : values) {
      if (!std::isfinite(v[row])) {
        return std::make_pair(steps[row], column + " is " + std::to_string(v[row]) + at);
      }
    }
    for (const auto& [b, v] : bounded) {
      const double x = b.absolute ? std::abs(v[row]) : v[row];
      if (!(x > b.limit)) continue;
      return std::make_pair(steps[row], std::string(b.column) + " is " + Decimal(v[row], 1) + at +
                                            ", beyond " + b.why + " by more than its margin (" +
                                            (b.absolute ? "|value| <= " : "value <= ") +
                                            Decimal(b.limit, 1) + ")");
    }
  }
  return std::nullopt;
}

}  // namespace cher::coordinator
