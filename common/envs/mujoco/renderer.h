#pragma once
/// @file
/// MuJoCo's own renderer on an off-screen Mesa context (OSMesa): frames of a MuJoCo task with no
/// X server and no GPU, for the videos of trained policies and Visual Ant Maze's observations.
/// A renderer is used on one thread (a GL context is current on one thread at a time); several
/// may share that thread, since each makes its own context current when it draws. The frame
/// buffer is sized once.

#include <array>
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

/// A camera at a fixed place, not tied to a body (MuJoCo's free camera): it looks at `lookat`
/// from `distance` away, turned `azimuth` degrees about z and tilted `elevation` degrees (−90 looks
/// straight down, with +x up the frame and +y to its left).
struct FreeCamera {
  std::array<double, 3> lookat = {0.0, 0.0, 0.0};  ///< world point at the frame's centre
  double distance = 15.0;                          ///< from the camera to `lookat`
  double azimuth = 0.0;                            ///< degrees about z
  double elevation = -90.0;                        ///< degrees above the horizontal
};

/// Makes the GL context a renderer draws in: an OSMesaContext, opaque here so that this header
/// needs no GL, or null when none can be made. The seam by which a test takes the path of a
/// machine where OSMesa cannot give a context.
using GlContextMaker = void* (*)();

class OffscreenRenderer {
 public:
  /// Renders `env` (which must outlive the renderer) at width × height pixels, at most the
  /// model's off-screen buffer (640 × 480 unless the model says more). The context comes from
  /// `make_context`, by default a new OSMesa RGBA context.
  /// @throws cher::Error when the GL context or MuJoCo's renderer cannot be made (naming why and,
  /// for the context, the package that provides it).
  OffscreenRenderer(MujocoEnvironment* env, int width, int height,
                    GlContextMaker make_context = nullptr);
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

  /// The environment's current state seen by `camera`, with `markers` drawn. The same bytes as
  /// Render otherwise: RGB, rows from the top, valid until the next call, no allocation.
  const std::vector<uint8_t>& RenderFreeCamera(const FreeCamera& camera,
                                               const std::vector<SceneMarker>& markers);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cher::envs
