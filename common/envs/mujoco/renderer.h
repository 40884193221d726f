#pragma once
/// @file
/// MuJoCo's own renderer on an off-screen Mesa context (OSMesa): frames of a MuJoCo task with no
/// X server and no GPU, for the videos of trained policies. One renderer per thread that uses it
/// (a GL context is current on one thread); the frame buffer is sized once.

#include <cstdint>
#include <memory>
#include <vector>

namespace cher::envs {

class MujocoEnvironment;

/// A sphere drawn into the scene (the manager's goal, the task's target); not part of the model.
struct SceneMarker {
  double x = 0, y = 0, z = 0;
  double radius = 0.5;
  float rgba[4] = {1, 0, 0, 0.6f};
};

class OffscreenRenderer {
 public:
  /// Renders `env` (which must outlive the renderer) at width × height pixels, at most the
  /// model's off-screen buffer (640 × 480 unless the model says more).
  /// @throws cher::Error when the GL context or MuJoCo's renderer cannot be made (naming why).
  OffscreenRenderer(MujocoEnvironment* env, int width, int height);
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  int width() const;
  int height() const;
  /// Simulated seconds one environment step covers (the model's timestep × the frame skip): a
  /// video at 1 / this frames per second plays in real time.
  double seconds_per_step() const;

  /// The environment's current state, seen by a camera that follows the model's first body from
  /// `distance` above and behind it at `elevation` degrees, with `markers` drawn.
  /// @returns RGB bytes, rows from the top, valid until the next call (no allocation per call).
  const std::vector<uint8_t>& Render(const std::vector<SceneMarker>& markers,
                                     double distance = 12.0, double elevation = -60.0);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cher::envs
