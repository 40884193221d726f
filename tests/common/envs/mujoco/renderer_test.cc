// Tests common/envs/mujoco/renderer.cc: MuJoCo's renderer on an OSMesa context draws the task
// and the markers where they are, into a buffer sized once.
#include "common/envs/mujoco/renderer.h"

#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "common/envs/mujoco/point_maze_env.h"
#include "common/util/check.h"

namespace cher::envs {
namespace {

struct Rgb {
  int r, g, b;
};

Rgb Pixel(const std::vector<uint8_t>& rgb, int width, int x, int y) {
  const size_t i = (static_cast<size_t>(y) * width + x) * 3;
  return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

TEST(RendererTest, AMarkerOnTheTrackedAgentFillsTheMiddleOfTheFrame) {
  PointMazeEnv env{EnvOptions{}};
  Observation obs = Observation::For(env.spec());
  env.Reset(3, &obs);
  OffscreenRenderer renderer(&env, 96, 64);
  // the camera looks at the agent: a red ball around it covers the frame's middle
  SceneMarker ball;
  ball.x = obs.worker[0];
  ball.y = obs.worker[1];
  ball.z = 0.0;
  ball.radius = 1.5;
  ball.rgba[0] = 1.0f, ball.rgba[1] = 0.0f, ball.rgba[2] = 0.0f, ball.rgba[3] = 1.0f;
  const std::vector<uint8_t> plain = renderer.Render({});
  ASSERT_EQ(plain.size(), 96u * 64u * 3u);
  const std::vector<uint8_t>& marked = renderer.Render({ball});
  const Rgb middle = Pixel(marked, 96, 48, 32);
  EXPECT_GT(middle.r, 2 * middle.g + 20) << middle.r << "," << middle.g << "," << middle.b;
  EXPECT_GT(middle.r, 2 * middle.b + 20) << middle.r << "," << middle.g << "," << middle.b;
  const Rgb before = Pixel(plain, 96, 48, 32);
  EXPECT_FALSE(before.r > 2 * before.g + 20 && before.r > 2 * before.b + 20)
      << "the middle was red without the marker";
  // the corner is far from the ball: the same with and without it
  EXPECT_EQ(Pixel(marked, 96, 1, 1).r, Pixel(plain, 96, 1, 1).r);
  // the scene itself is drawn: not one flat colour
  int differing = 0;
  for (int y = 0; y < 64; y += 4) {
    for (int x = 0; x < 96; x += 4) differing += Pixel(plain, 96, x, y).r != before.r;
  }
  EXPECT_GT(differing, 10);
  // the buffer is the renderer's own, reused
  EXPECT_EQ(&renderer.Render({}), &marked);
  EXPECT_GT(renderer.seconds_per_step(), 0.0);
}

TEST(RendererTest, AFrameLargerThanTheOffscreenBufferIsRefused) {
  PointMazeEnv env{EnvOptions{}};
  EXPECT_THROW(OffscreenRenderer(&env, 4000, 64), Error);
  EXPECT_THROW(OffscreenRenderer(&env, 8, 8), Error);
}

}  // namespace
}  // namespace cher::envs
