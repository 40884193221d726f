#pragma once
/// @file
/// Counts heap allocations made through global operator new while a probe is active, so tests
/// can prove that hostile input never makes a decoder allocate much more than its input size.
/// Linking alloc_probe.cc replaces the global operator new/delete of the test binary.

#include <cstddef>

namespace cher::transport::testing {

/// While alive, records the largest single allocation, the sum of all allocations and their number.
class AllocProbe {
 public:
  AllocProbe();
  ~AllocProbe();
  AllocProbe(const AllocProbe&) = delete;
  AllocProbe& operator=(const AllocProbe&) = delete;

  /// Largest single allocation seen so far, in bytes.
  size_t largest() const;
  /// Sum of all allocations seen so far, in bytes.
  size_t total() const;
  /// Number of allocations seen so far.
  size_t count() const;
};

}  // namespace cher::transport::testing
