#pragma once
/// @file
/// The benchmark suites cher-bench knows. A suite is one file bench/<name>_suite.cc defining its
/// function; adding one is its declaration here plus one line in main.cc's table.

#include <vector>

#include "bench/bench_row.h"

namespace cher::bench {

/// The NN core: actor inference, critic and actor forward+backward+Adam (bench/nn_suite.cc).
std::vector<BenchRow> RunNnSuite(const BenchOptions& options);

}  // namespace cher::bench
