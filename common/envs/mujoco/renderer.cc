#include "common/envs/mujoco/renderer.h"

#include <GL/osmesa.h>

#include <algorithm>
#include <string>

#include "common/envs/mujoco/mujoco_environment.h"
#include "common/envs/mujoco/mujoco_sim.h"
#include "common/util/check.h"

namespace cher::envs {

struct OffscreenRenderer::Impl {
  MujocoEnvironment* env = nullptr;
  int width = 0, height = 0;
  OSMesaContext gl = nullptr;
  std::vector<uint8_t> gl_buffer;  // OSMesa's own RGBA surface (the off-screen one is drawn)
  mjvScene scene;
  mjrContext context;
  mjvOption option;
  mjvCamera camera;
  bool scene_made = false, context_made = false;
  std::vector<uint8_t> rgb, flipped;

  ~Impl() {
    if (context_made) mjr_freeContext(&context);
    if (scene_made) mjv_freeScene(&scene);
    if (gl != nullptr) OSMesaDestroyContext(gl);
  }
};

namespace {

struct MakeArgs {
  const mjModel* model;
  mjrContext* context;
};

}  // namespace

OffscreenRenderer::OffscreenRenderer(MujocoEnvironment* env, int width, int height)
    : impl_(std::make_unique<Impl>()) {
  CHER_DEMAND(env != nullptr);
  const mjModel* model = env->sim().model();
  CHER_THROW_UNLESS(width >= 16 && height >= 16 && width <= model->vis.global.offwidth &&
                        height <= model->vis.global.offheight,
                    "a frame of ", width, " x ", height, " pixels does not fit the ",
                    model->vis.global.offwidth, " x ", model->vis.global.offheight,
                    " off-screen buffer of the model (at least 16 x 16)");
  Impl& r = *impl_;
  r.env = env;
  r.width = width;
  r.height = height;
  r.gl = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  CHER_THROW_UNLESS(r.gl != nullptr, "cannot create an OSMesa GL context (libosmesa6)");
  r.gl_buffer.resize(static_cast<size_t>(width) * height * 4);
  CHER_THROW_UNLESS(
      OSMesaMakeCurrent(r.gl, r.gl_buffer.data(), GL_UNSIGNED_BYTE, width, height) == GL_TRUE,
      "cannot make the OSMesa GL context current");
  mjv_defaultScene(&r.scene);
  mjv_defaultOption(&r.option);
  mjv_defaultCamera(&r.camera);
  mjr_defaultContext(&r.context);
  mjv_makeScene(model, &r.scene, 4000);
  r.scene_made = true;
  MakeArgs args{model, &r.context};
  std::string message;
  const bool made = internal::CallCatchingMujocoErrors(
      [](void* a) {
        auto* m = static_cast<MakeArgs*>(a);
        mjr_makeContext(m->model, m->context, mjFONTSCALE_100);
        mjr_setBuffer(mjFB_OFFSCREEN, m->context);
      },
      &args, &message);
  CHER_THROW_UNLESS(made, "MuJoCo's renderer did not start on the OSMesa context: ", message);
  r.context_made = true;
  CHER_THROW_UNLESS(r.context.currentBuffer == mjFB_OFFSCREEN,
                    "MuJoCo's renderer has no off-screen buffer on this GL context");
  r.camera.type = mjCAMERA_TRACKING;
  r.camera.trackbodyid = model->nbody > 1 ? 1 : 0;
  r.camera.azimuth = 90;
  r.rgb.resize(static_cast<size_t>(width) * height * 3);
  r.flipped.resize(r.rgb.size());
}

OffscreenRenderer::~OffscreenRenderer() = default;

int OffscreenRenderer::width() const { return impl_->width; }
int OffscreenRenderer::height() const { return impl_->height; }

double OffscreenRenderer::seconds_per_step() const {
  return impl_->env->sim().model()->opt.timestep * impl_->env->frame_skip();
}

const std::vector<uint8_t>& OffscreenRenderer::Render(const std::vector<SceneMarker>& markers,
                                                      double distance, double elevation) {
  Impl& r = *impl_;
  internal::MujocoSim& sim = r.env->sim();
  r.camera.distance = distance;
  r.camera.elevation = elevation;
  mjv_updateScene(sim.model(), sim.data(), &r.option, nullptr, &r.camera, mjCAT_ALL, &r.scene);
  for (const SceneMarker& marker : markers) {
    if (r.scene.ngeom >= r.scene.maxgeom) break;
    const mjtNum size[3] = {marker.radius, marker.radius, marker.radius};
    const mjtNum pos[3] = {marker.x, marker.y, marker.z};
    mjv_initGeom(&r.scene.geoms[r.scene.ngeom++], mjGEOM_SPHERE, size, pos, nullptr, marker.rgba);
  }
  const mjrRect viewport = {0, 0, r.width, r.height};
  mjr_render(viewport, &r.scene, &r.context);
  mjr_readPixels(r.flipped.data(), nullptr, viewport, &r.context);
  // GL's rows start at the bottom
  const size_t row = static_cast<size_t>(r.width) * 3;
  for (int y = 0; y < r.height; ++y) {
    std::copy_n(r.flipped.data() + (r.height - 1 - y) * row, row, r.rgb.data() + y * row);
  }
  return r.rgb;
}

}  // namespace cher::envs
