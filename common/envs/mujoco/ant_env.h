#pragma once
/// @file
/// The ant tasks of the paper: Ant Maze, Ant Four Rooms and Ant Gather (DESIGN.md §7), and the
/// model and spec of Visual Ant Maze (whose image visual_ant_maze_env.h draws).

#include <array>
#include <string>
#include <vector>

#include "common/envs/mujoco/mujoco_environment.h"

namespace cher::envs {

/// Which ant task.
enum class AntTask { kMaze, kFourRooms, kGather };

/// The MuJoCo model of `task`: the ant and the task's walls.
std::string AntTaskXml(AntTask task);

/// Visual Ant Maze's model: Ant Maze's, but with one wall block per grid cell, each coloured
/// rgba(row / 5, col / 5, 0.4, 1) as h-baselines' ImageAntMaze does, so that a top-down image
/// tells where the ant is.
std::string VisualAntMazeXml();

/// The 8-joint ant in one of the tasks. The worker observation is the ant's own state in every
/// task — qpos (15), qvel (14), 0.001·t, and with option "contact_forces" = 1 the external contact
/// forces of its 13 bodies clipped to ±1 (78 more) — so one worker fits all three; the target (the
/// mazes) or the range sensors (Gather) are context for the manager only. Goals are qpos[0:15],
/// relative. Not final: VisualAntMazeEnv adds the image to Ant Maze.
class AntEnv : public MujocoEnvironment {
 public:
  /// Apples and bombs placed at each Gather reset.
  static constexpr int kGatherObjectsPerKind = 8;

  /// An apple or bomb of Ant Gather.
  struct GatherObject {
    double x = 0.0;          ///< world x
    double y = 0.0;          ///< world y
    bool apple = true;       ///< apple (+1) or bomb (−1)
    bool collected = false;  ///< caught this episode
  };

  /// Builds `task` with `options` (params: "contact_forces"). @throws cher::Error for a bad option.
  AntEnv(AntTask task, const EnvOptions& options);

  /// The episode's target (the mazes; (0, 0) for Gather).
  std::array<double, 2> target() const { return target_; }

  /// Gather's objects this episode.
  const std::vector<GatherObject>& objects() const { return objects_; }

  /// Test hook (Gather): replaces this episode's objects.
  void SetObjectsForTest(const std::vector<GatherObject>& objects) { objects_ = objects; }

 protected:
  /// Selects the constructor of Visual Ant Maze.
  struct VisualMaze {};

  /// Ant Maze on VisualAntMazeXml(), with Visual Ant Maze's spec (name, the 32 × 32 image, x and
  /// y hidden from the manager): for VisualAntMazeEnv, which draws the image the spec announces.
  AntEnv(VisualMaze, const EnvOptions& options);

  void ResetTask(Rng& rng) override;
  void SetControls(std::span<const double> action) override;
  void EvaluateStep(StepOutcome* out) override;
  void UpdateInfo() override;
  void WriteObservation(Observation* obs) const override;

 private:
  AntEnv(AntTask task, EnvSpec spec, std::string model_xml, const EnvOptions& options);

  void WriteSensors(std::span<double> out) const;

  AntTask task_;
  bool contact_forces_ = false;
  std::array<double, 2> target_{};
  std::vector<GatherObject> objects_;
  int apples_ = 0;
  int bombs_ = 0;
  bool fell_ = false;  // this episode ended in a fall
};

}  // namespace cher::envs
