#pragma once
/// @file
/// A small fixed pool of threads for splitting one computation into parts (the learner's
/// products): created once, no allocation per call. Between calls its threads spin briefly, so
/// the next product of an update finds them awake, then sleep, so an idle pool takes no CPU from
/// the actors beside it.

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace cher {

class ThreadPool {
 public:
  /// The most threads a pool takes (a part's index fits a byte of the claim word).
  static constexpr int kMaxThreads = 255;

  /// A pool of `threads` (1 to kMaxThreads) counting the caller's: threads − 1 are started.
  /// @throws cher::Error when a thread cannot be created (naming the reason).
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  /// Whether a call is running now (a Run made now would run its parts on its caller alone).
  bool busy() const { return busy_.load(std::memory_order_acquire); }

  /// Runs part(context, t) for every t in [0, parts) and returns when all have. Parts go to
  /// whichever thread claims them first, the caller included, which then takes every part no
  /// worker has claimed: a worker kept off its core by other processes delays only a part it
  /// started. parts ≤ threads(). Calls from several threads at once are serialised
  /// (the later caller runs its parts alone, one after another).
  void Run(int parts, void (*part)(void* context, int t), void* context);

  /// Run for any callable taking the part's index.
  template <typename F>
  void Run(int parts, F& part) {
    Run(
        parts, [](void* c, int t) { (*static_cast<F*>(c))(t); }, &part);
  }

 private:
  void WorkerLoop();
  // Takes and runs parts of call `call` until none is left (or that call is over).
  void RunClaimedParts(uint64_t call);

  std::vector<std::thread> workers_;
  // one call's work, written by the caller before it publishes the call in claim_
  void (*part_)(void*, int) = nullptr;
  void* context_ = nullptr;
  uint64_t calls_ = 0;                   // calls so far; the caller's alone
  std::atomic<uint64_t> claim_{0};       // see ClaimWord in thread_pool.cc
  std::atomic<int> done_{0};             // parts of the current call finished
  std::atomic<uint64_t> generation_{0};  // the latest call's number: wakes the workers
  std::atomic<bool> busy_{false};
  std::atomic<bool> stopping_{false};
};

/// The CPUs this process may run on (its affinity mask: a taskset or batch allocation), ≥ 1.
int AvailableCpus();

}  // namespace cher
