#include "common/envs/mujoco/visual_ant_maze_env.h"

#include <algorithm>
#include <vector>

#include "common/envs/mujoco/mujoco_envs.h"
#include "common/util/check.h"

namespace cher::envs {

std::unique_ptr<Environment> MakeVisualAntMaze(const EnvOptions& options) {
  return std::make_unique<VisualAntMazeEnv>(options);
}

VisualAntMazeEnv::VisualAntMazeEnv(const EnvOptions& options, GlContextMaker make_context)
    : AntEnv(VisualMaze{}, options),
      renderer_(std::make_unique<OffscreenRenderer>(this, spec_.image_width, spec_.image_height,
                                                    make_context)) {}

VisualAntMazeEnv::~VisualAntMazeEnv() = default;

void VisualAntMazeEnv::Reset(uint64_t seed, Observation* obs) {
  AntEnv::Reset(seed, obs);
  // a period starts at every reset: its image is always read
  if (images_on_request_) DrawImage(obs);
}

void VisualAntMazeEnv::WriteObservation(Observation* obs) const {
  AntEnv::WriteObservation(obs);
  if (images_on_request_) {
    std::fill(obs->image.begin(), obs->image.end(), uint8_t{0});
  } else {
    DrawImage(obs);
  }
}

void VisualAntMazeEnv::DrawImage(Observation* obs) const {
  // h-baselines moves the camera to the torso's x, y before each physics step and renders after
  // it; here the camera looks at where the torso is after the step, which differs by at most one
  // step's motion and makes a reset's image (taken before any step there) centred too. The lookat
  // is on the floor: the camera stands kCameraDistance above it.
  FreeCamera camera;
  camera.lookat = {qpos()[0], qpos()[1], 0.0};
  camera.distance = kCameraDistance;
  camera.azimuth = 0.0;
  camera.elevation = -90.0;
  static const std::vector<SceneMarker> kNoMarkers;
  const std::vector<uint8_t>& rgb = renderer_->RenderFreeCamera(camera, kNoMarkers);
  CHER_DEMAND(obs->image.size() == rgb.size());
  std::copy(rgb.begin(), rgb.end(), obs->image.begin());
}

}  // namespace cher::envs
