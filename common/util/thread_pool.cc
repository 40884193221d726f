#include "common/util/thread_pool.h"

#include <sched.h>

#include <system_error>

#include "common/util/check.h"

namespace cher {
namespace {

// Pauses a waiting thread spins before it sleeps: roughly 0.1–0.5 ms (a pause takes 10–140
// cycles by CPU), meant to outlast the gaps between the products of one update and to be short
// beside an idle learner's waits. Not yet tuned by measurement.
constexpr int kSpins = 4000;

inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

// Waits until `value` differs from `old`: spinning first, then on the futex.
template <typename T>
T WaitChange(const std::atomic<T>& value, T old) {
  for (int i = 0; i < kSpins; ++i) {
    const T now = value.load(std::memory_order_acquire);
    if (now != old) return now;
    CpuRelax();
  }
  value.wait(old, std::memory_order_acquire);
  return value.load(std::memory_order_acquire);
}

}  // namespace

ThreadPool::ThreadPool(int threads) {
  CHER_THROW_UNLESS(threads >= 1, "a thread pool needs at least 1 thread, got ", threads);
  workers_.reserve(static_cast<size_t>(threads - 1));
  for (int i = 1; i < threads; ++i) {
    try {
      workers_.emplace_back([this, i] { WorkerLoop(i); });
    } catch (const std::system_error& e) {
      stopping_.store(true);
      generation_.fetch_add(1);
      generation_.notify_all();
      for (std::thread& t : workers_) t.join();
      CHER_THROW_UNLESS(false, "cannot start learner thread ", i + 1, " of ", threads, ": ",
                        e.what());
    }
  }
}

ThreadPool::~ThreadPool() {
  stopping_.store(true, std::memory_order_release);
  generation_.fetch_add(1, std::memory_order_acq_rel);
  generation_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void ThreadPool::Run(int parts, void (*part)(void* context, int t), void* context) {
  CHER_DEMAND(parts >= 0 && parts <= threads());
  bool expected = false;
  if (parts <= 1 || !busy_.compare_exchange_strong(expected, true, std::memory_order_acquire)) {
    for (int t = 0; t < parts; ++t) part(context, t);
    return;
  }
  part_ = part;
  context_ = context;
  parts_ = parts;
  // every worker acknowledges every call, with a part or without, so none can still be reading
  // this call's fields when the next call writes them
  unfinished_.store(static_cast<int>(workers_.size()), std::memory_order_relaxed);
  generation_.fetch_add(1, std::memory_order_acq_rel);
  generation_.notify_all();
  part(context, 0);
  for (int left = unfinished_.load(std::memory_order_acquire); left != 0;
       left = unfinished_.load(std::memory_order_acquire)) {
    WaitChange(unfinished_, left);
  }
  busy_.store(false, std::memory_order_release);
}

void ThreadPool::WorkerLoop(int index) {
  uint64_t seen = 0;
  while (true) {
    seen = WaitChange(generation_, seen);
    if (stopping_.load(std::memory_order_acquire)) return;
    if (index < parts_) part_(context_, index);
    if (unfinished_.fetch_sub(1, std::memory_order_acq_rel) == 1) unfinished_.notify_one();
  }
}

int AvailableCpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) != 0) return 1;
  const int count = CPU_COUNT(&set);
  return count >= 1 ? count : 1;
}

}  // namespace cher
