#pragma once
/// @file
/// How many threads the nn products of this process use, and independent work beside them.

namespace cher::nn {

/// Splits the batched products (forward, input and weight gradients) of every Mlp in this
/// process across `threads` (≥ 1; 1, the default, runs them on the caller alone) by rows of their
/// results, and Adam's steps and Polyak averages of large networks into contiguous pieces. Each
/// result element is computed by the same operations in the same order whatever the count, so
/// every result is bit-identical to one thread's. The pool is created here, once;
/// call it between updates, never while a product runs.
/// @throws cher::Error when threads < 1 or a thread cannot be started.
void SetThreads(int threads);

/// The threads the products use.
int Threads();

/// While one lives, every nn call made on the thread that made it (products, Adam, Polyak,
/// RunSideBySide, RunPipeline) runs on that thread alone, as at SetThreads(1): the same bits,
/// and the pool's threads left asleep. For work the threads do not speed up enough to take a
/// core from the actors beside them (rl::ScheduleTuner's one-thread schedule).
class ScopedOneThread {
 public:
  ScopedOneThread();
  ~ScopedOneThread();
  ScopedOneThread(const ScopedOneThread&) = delete;
  ScopedOneThread& operator=(const ScopedOneThread&) = delete;

 private:
  bool was_ = false;  // the thread's mode before: scopes nest
};

/// Runs task(context, t) for every t in [0, tasks) (tasks ≤ kMaxSideBySideTasks) side by side on
/// the same threads, each task on one thread (the products inside a task run unsplit on it), and
/// returns when all have; with fewer threads than tasks they run one after another on the caller.
/// Meant for independent work that owns its data (the twin critics): each task's results are the
/// same whichever thread runs it. An exception thrown by a task is rethrown here, the lowest task's
/// first, after every task has ended.
inline constexpr int kMaxSideBySideTasks = 8;
void RunSideBySide(int tasks, void (*task)(void* context, int t), void* context);

/// RunSideBySide for any callable taking the task's index.
template <typename F>
void RunSideBySide(int tasks, F& task) {
  RunSideBySide(
      tasks, [](void* c, int t) { (*static_cast<F*>(c))(t); }, &task);
}

}  // namespace cher::nn
