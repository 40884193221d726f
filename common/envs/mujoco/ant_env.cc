#include "common/envs/mujoco/ant_env.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

#include "common/envs/mujoco/maze_layout.h"
#include "common/envs/mujoco/model_xml.h"
#include "common/envs/mujoco/mujoco_sim.h"
#include "common/util/check.h"
#include "common/util/rng.h"

namespace cher::envs {
namespace {

constexpr int kFrameSkip = 5;
constexpr int kOwnState = 30;  // qpos 15 + qvel 14 + 0.001·t
constexpr int kBodies = 13;    // torso and, per leg, the fixed hip, thigh and foot (not the world)
// wall heights and the Gather arena as h-baselines builds them (docs/FIDELITY.md): Ant Maze's
// blocks are 4 tall, Four Rooms' 1; Gather's four walls stand at ±(activity range 6 + 1)
constexpr double kMazeWallHalfHeight = 2.0;
constexpr double kFourRoomsWallHalfHeight = 0.5;
constexpr double kGatherWallHalfHeight = 1.0;
constexpr double kMazeSuccessRadius = 5.0;
constexpr double kGatherArenaWall = 7.0;
constexpr double kGatherCatchRange = 1.0;
constexpr int kSensorBins = 10;
constexpr double kSensorRange = 6.0;
constexpr double kSensorSpan = 2.0 * std::numbers::pi;
constexpr double kFallLow = 0.3;
constexpr double kFallHigh = 1.0;
constexpr double kResetPositionNoise = 0.1;
constexpr double kResetVelocityNoise = 0.1;
// Gather's ant is rllab's: it starts from the model's init_qpos numeric (torso at 0.55, ankles
// at ±1 rad), with N(0, 0.01) on qpos and N(0, 0.1) on qvel
constexpr double kGatherStartHeight = 0.55;
constexpr double kGatherStartAnkle = 1.0;
constexpr double kGatherResetPositionNoise = 0.01;
// Visual Ant Maze (docs/FIDELITY.md): 32 x 32 images; a wall cell's red and green are its row
// and column over 5 (h-baselines' constant, the U-maze's size), blue 0.4
constexpr int kVisualImageSize = 32;
constexpr double kVisualColourCells = 5.0;
constexpr double kVisualBlue = 0.4;
constexpr double kMazeBlockSize = 8.0;

// info layout: "success" first, then per-task values
enum MazeInfo { kMazeSuccess, kMazeDistance };
enum GatherInfo { kGatherSuccess, kGatherApples, kGatherBombs, kGatherFell };

std::vector<WallBox> GatherWalls() {
  const double w = kGatherArenaWall;
  return {{w, 0.0, 0.5, w + 0.5},
          {-w, 0.0, 0.5, w + 0.5},
          {0.0, w, w + 0.5, 0.5},
          {0.0, -w, w + 0.5, 0.5}};
}

const char* TaskName(AntTask task) {
  switch (task) {
    case AntTask::kMaze:
      return "ant-maze";
    case AntTask::kFourRooms:
      return "ant-four-rooms";
    case AntTask::kGather:
      return "ant-gather";
  }
  return "ant";
}

EnvSpec AntSpec(AntTask task, bool contact_forces) {
  EnvSpec spec;
  spec.name = TaskName(task);
  spec.obs_dim = kOwnState + (contact_forces ? 6 * kBodies : 0);
  spec.context_dim = task == AntTask::kGather ? 2 * kSensorBins : 2;
  spec.action_low.assign(8, -30.0);
  spec.action_high.assign(8, 30.0);
  // relative goals over qpos[0:15]: x, y, z, quaternion, then hip/ankle pairs (paper app. C)
  for (int i = 0; i < 15; ++i) spec.goal_indices.push_back(i);
  spec.goal_high = {10, 10, 0.5, 1, 1, 1, 1, 0.5, 0.3, 0.5, 0.3, 0.5, 0.3, 0.5, 0.3};
  for (double h : spec.goal_high) spec.goal_low.push_back(-h);
  spec.goal_mode = GoalMode::kRelative;
  spec.horizon = 500;
  switch (task) {
    case AntTask::kMaze:
      spec.reward_scale = 0.1;
      spec.default_lambda = 0.005;
      spec.info_names = {"success", "distance"};
      spec.eval_extras = {"distance"};
      spec.eval_targets = {{16, 0}, {16, 16}, {0, 16}};
      spec.reward_bound = MazeLayout::UMaze(kMazeBlockSize).Diagonal();
      break;
    case AntTask::kFourRooms:
      spec.reward_scale = 0.1;
      spec.default_lambda = 0.005;
      spec.info_names = {"success", "distance"};
      spec.eval_extras = {"distance"};
      spec.eval_targets = {{0, 20}, {20, 0}, {20, 20}};
      spec.reward_bound = MazeLayout::FourRooms(2.0).Diagonal();
      break;
    case AntTask::kGather:
      spec.reward_scale = 10.0;
      spec.default_lambda = 0.01;
      spec.default_coop_ratio = 0.75;
      spec.has_success = false;  // scored by its return
      spec.info_names = {"success", "apples", "bombs", "fell"};
      spec.eval_extras = {"apples", "bombs", "fell"};
      // every object caught in one step, at most
      spec.reward_bound = 2.0 * AntEnv::kGatherObjectsPerKind;
      break;
  }
  return spec;
}

// The manager reads x, y from the image: they are hidden from it, the worker keeps them.
EnvSpec VisualAntMazeSpec(bool contact_forces) {
  EnvSpec spec = AntSpec(AntTask::kMaze, contact_forces);
  spec.name = "visual-ant-maze";
  spec.image_height = kVisualImageSize;
  spec.image_width = kVisualImageSize;
  spec.manager_hidden_obs = {0, 1};
  return spec;
}

// One box per wall cell (not merged into runs as Ant Maze's are): each cell has its own colour.
std::vector<WallBox> VisualMazeWalls() {
  const MazeLayout layout = MazeLayout::UMaze(kMazeBlockSize);
  const double h = 0.5 * layout.block_size();
  std::vector<WallBox> walls;
  for (int i = 0; i < static_cast<int>(layout.rows().size()); ++i) {
    for (int j = 0; j < static_cast<int>(layout.rows()[i].size()); ++j) {
      if (!layout.IsWall(i, j)) continue;
      WallBox box{layout.CellX(j), layout.CellY(i), h, h};
      box.rgba = {i / kVisualColourCells, j / kVisualColourCells, kVisualBlue, 1.0};
      walls.push_back(box);
    }
  }
  return walls;
}

bool ContactForcesOption(const EnvOptions& options) {
  const auto it = options.params.find("contact_forces");
  if (it == options.params.end()) return false;
  CHER_THROW_UNLESS(it->second == 0.0 || it->second == 1.0,
                    "option contact_forces must be 0 or 1, got ", it->second);
  return it->second == 1.0;
}

}  // namespace

std::string AntTaskXml(AntTask task) {
  switch (task) {
    case AntTask::kMaze:
      return AntXml(MazeLayout::UMaze(kMazeBlockSize).WallBoxes(), kMazeWallHalfHeight);
    case AntTask::kFourRooms:
      return AntXml(MazeLayout::FourRooms(2.0).WallBoxes(), kFourRoomsWallHalfHeight);
    case AntTask::kGather:
      return AntXml(GatherWalls(), kGatherWallHalfHeight);
  }
  return {};
}

std::string VisualAntMazeXml() {
  std::string xml = AntXml(VisualMazeWalls(), kMazeWallHalfHeight);
  // No multisampling for the task's frames: on Mesa's CPU renderer resolving 4 samples took
  // 3.1 of the 5.4 ms a 32 x 32 frame cost (mujoco-py renders with the model's default 4; the
  // difference is the blending of edge pixels, FIDELITY.md)
  const std::string open = "<mujoco model=\"ant\">\n";
  CHER_DEMAND(xml.compare(0, open.size(), open) == 0);
  xml.insert(open.size(), "  <visual><quality offsamples=\"0\"/></visual>\n");
  return xml;
}

AntEnv::AntEnv(AntTask task, const EnvOptions& options)
    : AntEnv(task, AntSpec(task, ContactForcesOption(options)), AntTaskXml(task), options) {}

AntEnv::AntEnv(VisualMaze, const EnvOptions& options)
    : AntEnv(AntTask::kMaze, VisualAntMazeSpec(ContactForcesOption(options)), VisualAntMazeXml(),
             options) {}

AntEnv::AntEnv(AntTask task, EnvSpec spec, std::string model_xml, const EnvOptions& options)
    : MujocoEnvironment(std::move(spec), std::move(model_xml), kFrameSkip,
                        {{"contact_forces", 0.0}}, options),
      task_(task),
      contact_forces_(ContactForcesOption(options)) {
  CHER_DEMAND(sim().model()->nq == 15 && sim().model()->nv == 14);
  CHER_DEMAND(sim().model()->nbody == kBodies + 1);
  set_contact_forces(contact_forces_);
  objects_.resize(task_ == AntTask::kGather ? 2 * kGatherObjectsPerKind : 0);
}

void AntEnv::ResetTask(Rng& rng) {
  const mjModel* m = sim().model();
  mjData* d = sim().data();
  // the model's initial pose with noise (Gather: rllab's pose); the quaternion is renormalised
  if (task_ == AntTask::kGather) {
    for (int i = 0; i < m->nq; ++i) {
      double base = m->qpos0[i];
      if (i == 2) base = kGatherStartHeight;
      // ankles (qpos 8, 10, 12, 14) of legs 1 and 4 bend down at +1 rad, of legs 2 and 3 at −1
      if (i >= 7 && (i - 7) % 2 == 1)
        base = (i == 8 || i == 14) ? kGatherStartAnkle : -kGatherStartAnkle;
      d->qpos[i] = base + rng.Normal(0.0, kGatherResetPositionNoise);
    }
  } else {
    for (int i = 0; i < m->nq; ++i) {
      d->qpos[i] = m->qpos0[i] + rng.Uniform(-kResetPositionNoise, kResetPositionNoise);
    }
  }
  const double norm = std::sqrt(d->qpos[3] * d->qpos[3] + d->qpos[4] * d->qpos[4] +
                                d->qpos[5] * d->qpos[5] + d->qpos[6] * d->qpos[6]);
  for (int i = 3; i < 7; ++i) d->qpos[i] /= norm;
  for (int i = 0; i < m->nv; ++i) d->qvel[i] = rng.Normal(0.0, kResetVelocityNoise);

  switch (task_) {
    case AntTask::kMaze:
      if (eval_index() >= 0) {
        target_ = {spec_.eval_targets[eval_index()][0], spec_.eval_targets[eval_index()][1]};
      } else {
        target_ = {rng.Uniform(-4.0, 20.0), rng.Uniform(-4.0, 20.0)};
      }
      break;
    case AntTask::kFourRooms: {
      const int i = eval_index() >= 0 ? eval_index() : static_cast<int>(rng.Below(3));
      target_ = {spec_.eval_targets[i][0], spec_.eval_targets[i][1]};
      break;
    }
    case AntTask::kGather: {
      // distinct even coordinates in {−6, …, 4}² (rllab's randint(−3, 3)·2, whose upper end is
      // exclusive), none within 2 of the ant's start; apples first, then bombs
      int placed = 0;
      while (placed < 2 * kGatherObjectsPerKind) {
        const double x = 2.0 * static_cast<double>(rng.Below(6)) - 6.0;
        const double y = 2.0 * static_cast<double>(rng.Below(6)) - 6.0;
        if (x * x + y * y < 4.0) continue;
        bool taken = false;
        for (int k = 0; k < placed; ++k) taken |= objects_[k].x == x && objects_[k].y == y;
        if (taken) continue;
        objects_[placed] = {x, y, placed < kGatherObjectsPerKind, false};
        ++placed;
      }
      apples_ = 0;
      fell_ = false;
      bombs_ = 0;
      break;
    }
  }
}

void AntEnv::SetControls(std::span<const double> action) {
  mjData* d = sim().data();
  for (size_t i = 0; i < action.size(); ++i) d->ctrl[i] = action[i];
}

void AntEnv::EvaluateStep(StepOutcome* out) {
  const double* qpos = sim().data()->qpos;
  if (task_ != AntTask::kGather) {
    // the ant's own termination is ignored in the mazes
    out->reward = -std::hypot(qpos[0] - target_[0], qpos[1] - target_[1]);
    UpdateInfo();
    return;
  }
  // Gather: a fall ends the episode with no reward for that step
  const double z = qpos[2];
  if (z < kFallLow || z > kFallHigh) {
    out->done = true;
    fell_ = true;
    UpdateInfo();
    return;
  }
  double reward = 0.0;
  for (GatherObject& object : objects_) {
    if (object.collected) continue;
    if (std::hypot(qpos[0] - object.x, qpos[1] - object.y) < kGatherCatchRange) {
      object.collected = true;
      reward += object.apple ? 1.0 : -1.0;
      ++(object.apple ? apples_ : bombs_);
    }
  }
  out->reward = reward;
  // rllab's GatherEnv also ends the episode once every object is caught
  out->done = apples_ + bombs_ == static_cast<int>(objects_.size());
  UpdateInfo();
}

void AntEnv::UpdateInfo() {
  const double* qpos = sim().data()->qpos;
  if (task_ != AntTask::kGather) {
    const double distance = std::hypot(qpos[0] - target_[0], qpos[1] - target_[1]);
    info_[kMazeDistance] = distance;
    info_[kMazeSuccess] = distance <= kMazeSuccessRadius ? 1.0 : 0.0;
  } else {
    // Gather is scored by its return; "success" marks a positive net catch so far
    info_[kGatherApples] = apples_;
    info_[kGatherBombs] = bombs_;
    info_[kGatherSuccess] = apples_ > bombs_ ? 1.0 : 0.0;
    info_[kGatherFell] = fell_ ? 1.0 : 0.0;
  }
}

void AntEnv::WriteObservation(Observation* obs) const {
  const mjData* d = sim().data();
  double* w = obs->worker.data();
  for (int i = 0; i < 15; ++i) w[i] = d->qpos[i];
  for (int i = 0; i < 14; ++i) w[15 + i] = d->qvel[i];
  w[29] = 0.001 * elapsed_steps();
  if (contact_forces_) {
    for (int i = 0; i < 6 * kBodies; ++i) {
      w[kOwnState + i] = std::clamp(d->cfrc_ext[6 + i], -1.0, 1.0);
    }
  }
  if (task_ == AntTask::kGather) {
    WriteSensors(obs->context);
  } else {
    obs->context[0] = target_[0];
    obs->context[1] = target_[1];
  }
}

// Range sensors in the torso's heading frame: per kind, 10 bins over the span; a bin holds
// 1 − distance/range of its nearest object within range.
void AntEnv::WriteSensors(std::span<double> out) const {
  const double* qpos = sim().data()->qpos;
  const double qw = qpos[3], qx = qpos[4], qy = qpos[5], qz = qpos[6];
  const double yaw = std::atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz));
  std::fill(out.begin(), out.end(), 0.0);
  const double bin_width = kSensorSpan / kSensorBins;
  for (const GatherObject& object : objects_) {
    if (object.collected) continue;
    const double dx = object.x - qpos[0];
    const double dy = object.y - qpos[1];
    const double distance = std::hypot(dx, dy);
    if (distance > kSensorRange) continue;
    const double angle = std::remainder(std::atan2(dy, dx) - yaw, 2.0 * std::numbers::pi);
    if (std::abs(angle) > 0.5 * kSensorSpan) continue;
    const int bin =
        std::min(static_cast<int>((angle + 0.5 * kSensorSpan) / bin_width), kSensorBins - 1);
    const int slot = (object.apple ? 0 : kSensorBins) + bin;
    out[slot] = std::max(out[slot], 1.0 - distance / kSensorRange);
  }
}

}  // namespace cher::envs
