#pragma once
/// @file
/// Visual Ant Maze (the paper's appendix task, h-baselines' ImageAntMaze): Ant Maze plus a
/// 32 × 32 top-down image whose wall colours tell the manager where the ant is. Apart from the
/// other tasks because it draws with OSMesa: only what builds this task links GL.

#include <memory>

#include "common/envs/mujoco/ant_env.h"
#include "common/envs/mujoco/renderer.h"

namespace cher::envs {

/// Ant Maze (model, worker observation, target, goals, rewards, horizon, evaluation) with its
/// walls coloured by grid cell (VisualAntMazeXml) and, in Observation::image, the view of a
/// camera 15 above the ant looking straight down (+x up the image, +y to its left), drawn after
/// every reset and step (after set_images_on_request: after resets, and when DrawImage asks).
/// The ant's x, y are hidden from the manager (spec().manager_hidden_obs).
class VisualAntMazeEnv final : public AntEnv {
 public:
  /// The camera's height above the floor, as h-baselines' viewer distance.
  static constexpr double kCameraDistance = 15.0;

  /// Builds the task (params as Ant Maze's) and its renderer, whose GL context comes from
  /// `make_context` (OffscreenRenderer's default when null).
  /// @throws cher::Error for a bad option, or naming the missing package (libosmesa6) when no GL
  /// context can be made.
  explicit VisualAntMazeEnv(const EnvOptions& options, GlContextMaker make_context = nullptr);
  ~VisualAntMazeEnv() override;

  void Reset(uint64_t seed, Observation* obs) override;
  void set_images_on_request(bool on) override { images_on_request_ = on; }
  void DrawImage(Observation* obs) const override;

 protected:
  void WriteObservation(Observation* obs) const override;

 private:
  std::unique_ptr<OffscreenRenderer> renderer_;
  bool images_on_request_ = false;
};

}  // namespace cher::envs
