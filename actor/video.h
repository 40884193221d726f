#pragma once
/// @file
/// `cher-actor --video RUN_DIR --out FILE` (and `cher-inspect video`, which runs it): one
/// deterministic evaluation episode of a run's checkpointed policy on a MuJoCo task, rendered by
/// MuJoCo off screen with a camera following the agent, the manager's current goal drawn as a red
/// sphere and the evaluation target as a green one, encoded by ffmpeg. The file's extension picks
/// the format: .mp4 (H.264), .gif (animated) or .png (the episode's last frame, a still).

#include <string>

namespace cher::actor {

struct VideoOptions {
  std::string run_dir;
  std::string out;
  /// The checkpoint whose policy acts; "" is the newest good one (latest, else previous).
  std::string checkpoint;
  /// "X,Y": one of the task's evaluation targets; "" is its first.
  std::string target;
  int width = 480, height = 360;
  /// Steps to show at most (the episode is run to its end either way; 0 is all of them).
  int max_steps = 0;
};

/// Writes the file and prints one line saying what it holds. @throws cher::Error when the run
/// has no usable checkpoint, its task is not a MuJoCo one, the target is not one of the task's,
/// ffmpeg is missing or fails, or the GL context cannot be made.
void WriteVideo(const VideoOptions& options);

}  // namespace cher::actor
