#include "tests/common/transport/alloc_probe.h"

#include <cstdlib>
#include <new>

namespace {

// the tests are single-threaded while a probe is active (LCM memq has no threads)
bool g_active = false;
size_t g_largest = 0;
size_t g_total = 0;
size_t g_count = 0;

}  // namespace

void* operator new(size_t size) {
  if (g_active) {
    g_largest = size > g_largest ? size : g_largest;
    g_total += size;
    ++g_count;
  }
  void* p = std::malloc(size == 0 ? 1 : size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

void operator delete(void* p) noexcept { std::free(p); }

void operator delete(void* p, size_t) noexcept { std::free(p); }

namespace cher::transport::testing {

AllocProbe::AllocProbe() {
  g_largest = 0;
  g_total = 0;
  g_count = 0;
  g_active = true;
}

AllocProbe::~AllocProbe() { g_active = false; }

size_t AllocProbe::largest() const { return g_largest; }

size_t AllocProbe::total() const { return g_total; }

size_t AllocProbe::count() const { return g_count; }

}  // namespace cher::transport::testing
