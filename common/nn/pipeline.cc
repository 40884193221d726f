#include "common/nn/pipeline.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <thread>

#include "common/nn/threads.h"
#include "common/util/check.h"

namespace cher::nn {
namespace {

// Spins of a waiting thread before it yields its core between checks: the pieces it waits for
// take tens of microseconds, but its partner may have been taken off its core (actors beside).
constexpr int kSpinsBeforeYield = 20000;

inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

struct Pipeline {
  std::span<const PipelineStage> stages;
  std::array<int, kMaxPipelineStages> after{};  // the stage each waits for, or -1
  int pieces = 0;
  std::array<std::atomic<int>, kMaxPipelineStages> done{};      // pieces finished, by stage
  std::array<std::atomic<bool>, kMaxPipelineStages> claimed{};  // whether a thread took it
  std::atomic<bool> failed{false};

  bool Claim(int s) { return !claimed[s].exchange(true, std::memory_order_acq_rel); }

  // Returns once piece p of stage s is done (true), or when a stage has failed (false).
  bool Await(int s, int p) {
    int spins = 0;
    while (done[s].load(std::memory_order_acquire) <= p) {
      if (failed.load(std::memory_order_acquire)) return false;
      if (Claim(s)) {  // no thread has started it: run it here
        Run(s);
        continue;
      }
      if (++spins < kSpinsBeforeYield) {
        CpuRelax();
      } else {
        std::this_thread::yield();
      }
    }
    return true;
  }

  // Runs claimed stage s piece by piece; stops quietly when a stage before it failed.
  void Run(int s) {
    try {
      for (int p = 0; p < pieces; ++p) {
        if (after[s] >= 0 && !Await(after[s], p)) return;
        stages[s].run(stages[s].context, p);
        done[s].store(p + 1, std::memory_order_release);
      }
    } catch (...) {
      failed.store(true, std::memory_order_release);
      throw;
    }
  }
};

}  // namespace

void RunPipeline(std::span<const PipelineStage> stages, int pieces) {
  const int count = static_cast<int>(stages.size());
  CHER_THROW_UNLESS(count <= kMaxPipelineStages, "a pipeline takes at most ", kMaxPipelineStages,
                    " stages, got ", count);
  Pipeline pipeline;
  int tasks = 0;
  for (int s = 0; s < count; ++s) {
    const PipelineStage& stage = stages[s];
    CHER_THROW_UNLESS(stage.task >= 0 && stage.task < kMaxSideBySideTasks,
                      "a pipeline stage's task must be in [0, ", kMaxSideBySideTasks, "), got ",
                      stage.task);
    tasks = std::max(tasks, stage.task + 1);
    // waits only on earlier stages: no two threads can wait on each other
    const int after = stage.after == kAfterPrevious ? s - 1 : stage.after;
    CHER_THROW_UNLESS(after >= kAfterNothing && after < s, "pipeline stage ", s,
                      " must wait for an earlier stage or none, got ", stage.after);
    pipeline.after[s] = after;
  }
  if (count == 0 || pieces <= 0) return;
  pipeline.stages = stages;
  pipeline.pieces = pieces;
  auto task = [&](int t) {
    for (int s = 0; s < count; ++s) {
      if (stages[s].task == t && pipeline.Claim(s)) pipeline.Run(s);
    }
  };
  RunSideBySide(tasks, task);
}

}  // namespace cher::nn
