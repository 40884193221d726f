#pragma once
/// @file
/// A pipeline of stages over the pieces of one batch, the stages side by side on the nn threads
/// (threads.h): Td3's actor step runs the actor's pieces on one thread and the critic's on the
/// other, so each net's weights stay in one core's cache.

#include <span>

namespace cher::nn {

/// What a stage waits for: by default piece p of the stage before it; kAfterNothing for none, or
/// the index of an earlier stage.
inline constexpr int kAfterPrevious = -2;
inline constexpr int kAfterNothing = -1;

/// One stage: run(context, p) does piece p, after piece p of the stage it waits for and piece
/// p − 1 of its own stage.
struct PipelineStage {
  int task;   ///< the side-by-side task (RunSideBySide's index) meant to run the whole stage
  int after;  ///< kAfterPrevious, kAfterNothing or an earlier stage's index
  void (*run)(void* context, int piece);
  void* context;
};

/// At most this many stages.
inline constexpr int kMaxPipelineStages = 8;

/// Runs every stage over pieces [0, pieces), each stage whole on one thread and in piece order,
/// so a stage computes the same bits whatever runs beside it. Each side-by-side task takes its
/// own stages in their order; a thread that needs a piece of a stage no thread has started (its
/// task's thread is late, or the tasks run one after another on the caller) runs that stage
/// itself. An exception thrown by a stage stops the stages waiting on it and is rethrown here.
/// @throws cher::Error for more than kMaxPipelineStages stages, a task out of range, or a stage
/// waiting for itself or a later one.
void RunPipeline(std::span<const PipelineStage> stages, int pieces);

/// A PipelineStage for any callable taking the piece's index (it must outlive RunPipeline).
template <typename F>
PipelineStage Stage(int task, F& run, int after = kAfterPrevious) {
  return {task, after, [](void* c, int p) { (*static_cast<F*>(c))(p); }, &run};
}

}  // namespace cher::nn
