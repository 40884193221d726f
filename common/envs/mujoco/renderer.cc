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
  mjvCamera tracking;  // the videos' camera, following the model's first body
  mjvCamera free;      // RenderFreeCamera's
  bool scene_made = false, context_made = false;
  std::vector<uint8_t> rgb, flipped;

  // Another renderer on this thread may have made its context current since: GL calls, freeing
  // MuJoCo's textures and buffers included, go to the current context.
  bool MakeCurrent() {
    return OSMesaMakeCurrent(gl, gl_buffer.data(), GL_UNSIGNED_BYTE, width, height) == GL_TRUE;
  }

  // Draws the live state from `camera` into rgb.
  const std::vector<uint8_t>& Draw(mjvCamera* camera, const std::vector<SceneMarker>& markers) {
    CHER_THROW_UNLESS(MakeCurrent(), "cannot make the OSMesa GL context current");
    internal::MujocoSim& sim = env->sim();
    mjv_updateScene(sim.model(), sim.data(), &option, nullptr, camera, mjCAT_ALL, &scene);
    for (const SceneMarker& marker : markers) {
      if (scene.ngeom >= scene.maxgeom) break;
      const mjtNum size[3] = {marker.radius, marker.radius, marker.radius};
      const mjtNum pos[3] = {marker.x, marker.y, marker.z};
      mjv_initGeom(&scene.geoms[scene.ngeom++], mjGEOM_SPHERE, size, pos, nullptr, marker.rgba);
    }
    const mjrRect viewport = {0, 0, width, height};
    mjr_render(viewport, &scene, &context);
    mjr_readPixels(flipped.data(), nullptr, viewport, &context);
    // GL's rows start at the bottom
    const size_t row = static_cast<size_t>(width) * 3;
    for (int y = 0; y < height; ++y) {
      std::copy_n(flipped.data() + (height - 1 - y) * row, row, rgb.data() + y * row);
    }
    return rgb;
  }

  ~Impl() {
    if (context_made && MakeCurrent()) mjr_freeContext(&context);
    if (scene_made) mjv_freeScene(&scene);
    if (gl != nullptr) OSMesaDestroyContext(gl);
  }
};

namespace {

struct MakeArgs {
  const mjModel* model;
  mjrContext* context;
};

void* MakeOsMesaContext() { return OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr); }

}  // namespace

OffscreenRenderer::OffscreenRenderer(MujocoEnvironment* env, int width, int height,
                                     GlContextMaker make_context)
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
  r.gl =
      static_cast<OSMesaContext>((make_context != nullptr ? make_context : &MakeOsMesaContext)());
  CHER_THROW_UNLESS(r.gl != nullptr,
                    "cannot create an OSMesa GL context for MuJoCo's off-screen frames: Mesa's "
                    "off-screen renderer is missing or failed (Debian package libosmesa6)");
  r.gl_buffer.resize(static_cast<size_t>(width) * height * 4);
  CHER_THROW_UNLESS(r.MakeCurrent(), "cannot make the OSMesa GL context current");
  mjv_defaultScene(&r.scene);
  mjv_defaultOption(&r.option);
  mjv_defaultCamera(&r.tracking);
  mjv_defaultCamera(&r.free);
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
  r.tracking.type = mjCAMERA_TRACKING;
  r.tracking.trackbodyid = model->nbody > 1 ? 1 : 0;
  r.tracking.azimuth = 90;
  r.free.type = mjCAMERA_FREE;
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
  impl_->tracking.distance = distance;
  impl_->tracking.elevation = elevation;
  return impl_->Draw(&impl_->tracking, markers);
}

const std::vector<uint8_t>& OffscreenRenderer::RenderFreeCamera(
    const FreeCamera& camera, const std::vector<SceneMarker>& markers) {
  mjvCamera& free = impl_->free;
  for (int i = 0; i < 3; ++i) free.lookat[i] = camera.lookat[i];
  free.distance = camera.distance;
  free.azimuth = camera.azimuth;
  free.elevation = camera.elevation;
  return impl_->Draw(&free, markers);
}

}  // namespace cher::envs
