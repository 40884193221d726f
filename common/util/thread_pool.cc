#include "common/util/thread_pool.h"

#include <sched.h>

#include <system_error>

#include "common/util/check.h"

namespace cher {
namespace {

// Pauses a waiting thread spins before it sleeps, meant to outlast the gaps between the parts of
// one update and to be short beside an idle learner's waits: ≈ 0.4 ms where a pause takes
// 20.6 ns (the 2-vCPU EPYC of docs/PERFORMANCE.md). 4 000 (≈ 80 µs there) let the pool's thread
// fall asleep while the caller finished its half of the critic step, and wake late for the next.
constexpr int kSpins = 20000;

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

// The claim word: the call's number, its part count and the next part no thread has taken, in
// one atomic so a thread claims a part of the call it means or of none.
constexpr int kCallShift = 16;

uint64_t ClaimWord(uint64_t call, int parts, int next) {
  return call << kCallShift | static_cast<uint64_t>(parts) << 8 | static_cast<uint64_t>(next);
}

}  // namespace

ThreadPool::ThreadPool(int threads) {
  CHER_THROW_UNLESS(threads >= 1 && threads <= kMaxThreads, "a thread pool takes 1 to ",
                    kMaxThreads, " threads, got ", threads);
  workers_.reserve(static_cast<size_t>(threads - 1));
  for (int i = 1; i < threads; ++i) {
    try {
      workers_.emplace_back([this] { WorkerLoop(); });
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
  done_.store(0, std::memory_order_relaxed);
  const uint64_t call = ++calls_;
  claim_.store(ClaimWord(call, parts, 0), std::memory_order_release);
  generation_.store(call, std::memory_order_release);
  generation_.notify_all();
  // the caller takes parts too, and every part no worker has claimed by then: a worker the
  // scheduler has not run (other processes on its core) delays nothing it has not started
  RunClaimedParts(call);
  for (int done = done_.load(std::memory_order_acquire); done != parts;
       done = done_.load(std::memory_order_acquire)) {
    WaitChange(done_, done);
  }
  busy_.store(false, std::memory_order_release);
}

void ThreadPool::RunClaimedParts(uint64_t call) {
  uint64_t word = claim_.load(std::memory_order_acquire);
  while (true) {
    if (word >> kCallShift != call) return;  // that call is over
    const int parts = static_cast<int>((word >> 8) & 0xff);
    const int next = static_cast<int>(word & 0xff);
    if (next >= parts) return;  // every part taken
    if (!claim_.compare_exchange_weak(word, word + 1, std::memory_order_acq_rel,
                                      std::memory_order_acquire)) {
      continue;  // `word` now holds the current claim
    }
    // the call cannot end before this part is done, so its fields stay as they are meanwhile
    part_(context_, next);
    if (done_.fetch_add(1, std::memory_order_acq_rel) + 1 == parts) done_.notify_one();
    word = claim_.load(std::memory_order_acquire);
  }
}

void ThreadPool::WorkerLoop() {
  uint64_t seen = 0;
  while (true) {
    seen = WaitChange(generation_, seen);
    if (stopping_.load(std::memory_order_acquire)) return;
    RunClaimedParts(seen);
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
