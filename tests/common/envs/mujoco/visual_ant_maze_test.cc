// Tests common/envs/mujoco/visual_ant_maze_env.cc: Visual Ant Maze is Ant Maze plus a top-down
// image that is deterministic, follows the ant, and from whose wall colours a fixed decoder reads
// the ant's x, y; without a GL context the task says which package is missing.
#include "common/envs/mujoco/visual_ant_maze_env.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/envs/mujoco/ant_env.h"
#include "common/envs/mujoco/maze_layout.h"
#include "common/envs/mujoco/renderer.h"
#include "common/util/check.h"
#include "common/util/rng.h"
#include "tests/common/envs/conformance.h"

namespace cher::envs {
namespace {

constexpr int kSize = 32;
constexpr double kBlock = 8.0;         // Ant Maze's block size
constexpr double kWallTopZ = 4.0;      // its blocks are 4 tall
constexpr double kFovyDegrees = 45.0;  // MuJoCo's default vertical field of view

std::vector<std::vector<double>> RandomActions(int steps, uint64_t seed) {
  Rng rng(seed);
  std::vector<std::vector<double>> actions(steps, std::vector<double>(8));
  for (auto& action : actions) {
    for (double& a : action) a = rng.Uniform(-30.0, 30.0);
  }
  return actions;
}

// The ant's reset pose moved to (x, y), at rest.
void PlaceAnt(VisualAntMazeEnv& env, double x, double y, Observation* obs) {
  env.Reset(11, obs);
  std::vector<double> qpos(env.reset_qpos().begin(), env.reset_qpos().end());
  qpos[0] = x;
  qpos[1] = y;
  env.SetStateForTest(qpos, std::vector<double>(env.qvel().size(), 0.0), obs);
}

// What a top-down image says about where the ant is, from the palette, the camera and the maze
// map alone. A pixel is read as the top of a wall block when its blue is in the range the
// blocks' blue (0.4) takes under the headlight, well below the floor's (0.8): its red/blue and
// green/blue, which shading scales alike, pick the nearest block colour (row/5, col/5, 0.4). With
// the camera 15 above the floor looking straight down (+x up the image, +y to its left), the
// pixel sees a point of that block's top (4 above the floor) at a known offset d from the ant, so
// the ant is at that block's centre − d, give or take half a block on each axis. The estimate is
// the median of these over the pixels read (the ant itself, in the middle, is skipped).
struct Estimate {
  double x = 0.0;
  double y = 0.0;
  int pixels = 0;
};

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

std::optional<Estimate> DecodePosition(const std::vector<uint8_t>& image) {
  const MazeLayout maze = MazeLayout::UMaze(kBlock);
  const double depth = VisualAntMazeEnv::kCameraDistance - kWallTopZ;
  const double per_pixel =
      2.0 * depth * std::tan(0.5 * kFovyDegrees * std::numbers::pi / 180.0) / kSize;
  std::vector<double> xs, ys;
  for (int v = 0; v < kSize; ++v) {
    for (int u = 0; u < kSize; ++u) {
      const double up = 0.5 * kSize - (v + 0.5);    // pixels towards +x
      const double left = 0.5 * kSize - (u + 0.5);  // pixels towards +y
      if (std::hypot(up, left) < 5.0) continue;     // the ant
      const uint8_t* p = &image[(static_cast<size_t>(v) * kSize + u) * 3];
      if (p[2] < 40 || p[2] > 100) continue;  // floor, or a block's unlit side
      const double red = static_cast<double>(p[0]) / p[2];
      const double green = static_cast<double>(p[1]) / p[2];
      double best = 1e9;
      int best_row = -1, best_col = -1;
      for (int i = 0; i < static_cast<int>(maze.rows().size()); ++i) {
        for (int j = 0; j < static_cast<int>(maze.rows()[i].size()); ++j) {
          if (!maze.IsWall(i, j)) continue;
          const double d = std::hypot(red - (i / 5.0) / 0.4, green - (j / 5.0) / 0.4);
          if (d < best) best = d, best_row = i, best_col = j;
        }
      }
      if (best > 0.3) continue;  // between colours: an edge
      xs.push_back(maze.CellX(best_col) - up * per_pixel);
      ys.push_back(maze.CellY(best_row) - left * per_pixel);
    }
  }
  if (xs.size() < 10) return std::nullopt;
  return Estimate{Median(xs), Median(ys), static_cast<int>(xs.size())};
}

TEST(VisualAntMazeTest, Conformance) {
  // a short horizon, so that the random rollout ends episodes within few rendered steps
  EnvOptions options;
  options.horizon = 100;
  testing::RunConformance([options] { return std::make_unique<VisualAntMazeEnv>(options); },
                          {.determinism_steps = 50, .random_steps = 250});
}

TEST(VisualAntMazeTest, SpecIsAntMazesWithTheImageAndXyHiddenFromTheManager) {
  for (double contact : {0.0, 1.0}) {
    EnvOptions options;
    options.params["contact_forces"] = contact;
    const VisualAntMazeEnv dut(options);
    const AntEnv ant(AntTask::kMaze, options);
    const EnvSpec& s = dut.spec();
    const EnvSpec& a = ant.spec();
    EXPECT_EQ(s.name, "visual-ant-maze");
    EXPECT_EQ(s.image_height, 32);
    EXPECT_EQ(s.image_width, 32);
    EXPECT_EQ(s.image_bytes(), 32 * 32 * 3);
    EXPECT_EQ(s.manager_hidden_obs, (std::vector<int>{0, 1}));
    EXPECT_TRUE(a.manager_hidden_obs.empty());
    EXPECT_EQ(a.image_bytes(), 0);
    EXPECT_EQ(s.obs_dim, a.obs_dim);
    EXPECT_EQ(s.context_dim, a.context_dim);
    EXPECT_EQ(s.action_low, a.action_low);
    EXPECT_EQ(s.action_high, a.action_high);
    EXPECT_EQ(s.goal_indices, a.goal_indices);
    EXPECT_EQ(s.goal_low, a.goal_low);
    EXPECT_EQ(s.goal_high, a.goal_high);
    EXPECT_EQ(s.goal_mode, a.goal_mode);
    EXPECT_EQ(s.horizon, a.horizon);
    EXPECT_EQ(s.reward_scale, a.reward_scale);
    EXPECT_EQ(s.default_lambda, a.default_lambda);
    EXPECT_EQ(s.default_coop_ratio, a.default_coop_ratio);
    EXPECT_EQ(s.has_success, a.has_success);
    EXPECT_EQ(s.info_names, a.info_names);
    EXPECT_EQ(s.eval_extras, a.eval_extras);
    EXPECT_EQ(s.eval_targets, a.eval_targets);
  }
}

TEST(VisualAntMazeTest, WallsAreOneBlockPerCellColouredByItsCellAndAntMazesStayGrey) {
  const MazeLayout maze = MazeLayout::UMaze(kBlock);
  const VisualAntMazeEnv dut{EnvOptions{}};
  const std::vector<WallBox> walls = dut.WallBoxes();
  int cells = 0;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      if (!maze.IsWall(i, j)) continue;
      ++cells;
      const auto it = std::find_if(walls.begin(), walls.end(), [&](const WallBox& w) {
        return w.x == maze.CellX(j) && w.y == maze.CellY(i);
      });
      ASSERT_NE(it, walls.end()) << "no block on cell " << i << ", " << j;
      EXPECT_EQ(it->half_x, 0.5 * kBlock);
      EXPECT_EQ(it->half_y, 0.5 * kBlock);
      EXPECT_FLOAT_EQ(it->rgba[0], i / 5.0f) << i << ", " << j;
      EXPECT_FLOAT_EQ(it->rgba[1], j / 5.0f) << i << ", " << j;
      EXPECT_FLOAT_EQ(it->rgba[2], 0.4f);
      EXPECT_FLOAT_EQ(it->rgba[3], 1.0f);
    }
  }
  EXPECT_EQ(static_cast<int>(walls.size()), cells);
  const AntEnv ant(AntTask::kMaze, EnvOptions{});
  for (const WallBox& w : ant.WallBoxes()) {
    EXPECT_FLOAT_EQ(w.rgba[0], 0.4f);
    EXPECT_FLOAT_EQ(w.rgba[1], 0.4f);
    EXPECT_FLOAT_EQ(w.rgba[2], 0.5f);
  }
}

TEST(VisualAntMazeTest, StepsAsAntMazeDoes) {
  VisualAntMazeEnv dut{EnvOptions{}};
  AntEnv ant(AntTask::kMaze, EnvOptions{});
  Observation o = Observation::For(dut.spec());
  Observation a = Observation::For(ant.spec());
  dut.Reset(3, &o);
  ant.Reset(3, &a);
  EXPECT_EQ(o.worker, a.worker);
  EXPECT_EQ(o.context, a.context);
  for (const auto& action : RandomActions(100, 4)) {
    const StepOutcome so = dut.Step(action, &o);
    const StepOutcome sa = ant.Step(action, &a);
    ASSERT_EQ(o.worker, a.worker);
    ASSERT_EQ(o.context, a.context);
    ASSERT_EQ(so.reward, sa.reward);
    ASSERT_EQ(so.done, sa.done);
    ASSERT_EQ(so.truncated, sa.truncated);
    ASSERT_TRUE(std::equal(dut.info().begin(), dut.info().end(), ant.info().begin()));
  }
}

TEST(VisualAntMazeTest, SameStateGivesTheSameImage) {
  VisualAntMazeEnv dut{EnvOptions{}};
  VisualAntMazeEnv twin{EnvOptions{}};
  Observation first = Observation::For(dut.spec());
  Observation second = Observation::For(dut.spec());
  Observation other = Observation::For(dut.spec());
  dut.Reset(5, &first);
  dut.Reset(5, &second);
  EXPECT_EQ(first.image, second.image) << "one instance, the same seed";
  twin.Reset(5, &other);
  EXPECT_EQ(first.image, other.image) << "two instances, the same seed";
  for (const auto& action : RandomActions(30, 6)) {
    dut.Step(action, &first);
    twin.Step(action, &other);
    ASSERT_EQ(first.image, other.image) << "the same actions";
  }
  EXPECT_NE(first.image, second.image) << "thirty steps did not change the image";
}

TEST(VisualAntMazeTest, ImagesOnRequestAreTheImagesOfEveryStepDrawnWhereAskedAndZeroElsewhere) {
  VisualAntMazeEnv dut{EnvOptions{}};
  VisualAntMazeEnv every{EnvOptions{}};
  dut.set_images_on_request(true);
  Observation o = Observation::For(dut.spec());
  Observation e = Observation::For(dut.spec());
  const std::vector<uint8_t> zero(o.image.size(), 0);
  dut.Reset(5, &o);
  every.Reset(5, &e);
  EXPECT_EQ(o.image, e.image) << "a reset draws its image";
  int step = 0;
  for (const auto& action : RandomActions(12, 6)) {
    dut.Step(action, &o);
    every.Step(action, &e);
    ASSERT_EQ(o.worker, e.worker);
    ASSERT_EQ(o.image, zero) << "step " << step << " was not asked for";
    if (++step % 4 == 0) {
      dut.DrawImage(&o);
      ASSERT_EQ(o.image, e.image) << "step " << step;
    }
  }
  dut.set_images_on_request(false);
  dut.Step(RandomActions(1, 8)[0], &o);
  every.Step(RandomActions(1, 8)[0], &e);
  EXPECT_EQ(o.image, e.image) << "every step drawn again";
}

TEST(VisualAntMazeTest, ImageMovesWithTheAnt) {
  VisualAntMazeEnv dut{EnvOptions{}};
  Observation here = Observation::For(dut.spec());
  Observation there = Observation::For(dut.spec());
  PlaceAnt(dut, 0.0, 0.0, &here);
  PlaceAnt(dut, 0.0, 0.0, &there);
  EXPECT_EQ(here.image, there.image);
  PlaceAnt(dut, 1.0, 0.0, &there);
  EXPECT_NE(here.image, there.image) << "one unit along x";
  PlaceAnt(dut, 0.0, 1.0, &there);
  EXPECT_NE(here.image, there.image) << "one unit along y";
}

TEST(VisualAntMazeTest, WallColoursTellWhereTheAntIs) {
  VisualAntMazeEnv dut{EnvOptions{}};
  Observation obs = Observation::For(dut.spec());
  // the seven free cells' centres and a point off the centre in several of them
  const double places[][2] = {{0, 0},  {8, 0},    {16, 0},   {16, 8},    {16, 16}, {8, 16},
                              {0, 16}, {2.5, -2}, {13, 2.5}, {18.5, 10}, {10, 18}, {-2.5, 13.5}};
  double worst = 0.0;
  for (const auto& place : places) {
    PlaceAnt(dut, place[0], place[1], &obs);
    const std::optional<Estimate> estimate = DecodePosition(obs.image);
    ASSERT_TRUE(estimate.has_value()) << "no wall read at " << place[0] << ", " << place[1];
    const double error = std::hypot(estimate->x - place[0], estimate->y - place[1]);
    EXPECT_LT(error, kBlock) << "at " << place[0] << ", " << place[1] << " read " << estimate->x
                             << ", " << estimate->y << " from " << estimate->pixels << " pixels";
    worst = std::max(worst, error);
  }
  RecordProperty("worst_error", std::to_string(worst));
  std::printf("worst decoding error %.2f (a block is %.0f)\n", worst, kBlock);
}

TEST(VisualAntMazeTest, AnotherRendererOnTheThreadLeavesTheImagesAlone) {
  // the images of an episode with no other renderer about
  const auto actions = RandomActions(20, 9);
  std::vector<std::vector<uint8_t>> expected;
  {
    VisualAntMazeEnv alone{EnvOptions{}};
    Observation obs = Observation::For(alone.spec());
    alone.Reset(8, &obs);
    expected.push_back(obs.image);
    for (const auto& action : actions) {
      alone.Step(action, &obs);
      expected.push_back(obs.image);
    }
  }
  // the same episode while a video of the task draws between the steps with its own renderer
  // (actor/video.cc), which is made after the task's and goes half way through
  VisualAntMazeEnv filmed{EnvOptions{}};
  Observation obs = Observation::For(filmed.spec());
  auto video = std::make_unique<OffscreenRenderer>(&filmed, 96, 64);
  filmed.Reset(8, &obs);
  EXPECT_EQ(obs.image, expected[0]);
  for (size_t t = 0; t < actions.size(); ++t) {
    filmed.Step(actions[t], &obs);
    ASSERT_EQ(obs.image, expected[t + 1]) << "step " << t;
    if (video != nullptr) {
      EXPECT_EQ(video->Render({}).size(), 96u * 64u * 3u);
    }
    if (t == 10) video.reset();  // its context goes; the task's must not
  }
}

TEST(VisualAntMazeTest, WithoutAGlContextTheErrorNamesThePackage) {
  std::string message;
  try {
    VisualAntMazeEnv dut(EnvOptions{}, []() -> void* { return nullptr; });
  } catch (const Error& e) {
    message = e.what();
  }
  EXPECT_NE(message.find("OSMesa"), std::string::npos) << message;
  EXPECT_NE(message.find("libosmesa6"), std::string::npos) << message;
}

}  // namespace
}  // namespace cher::envs
