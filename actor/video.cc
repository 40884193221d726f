#include "actor/video.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <sstream>
#include <vector>

#include "actor/checkpointed_policy.h"
#include "common/config/run_config.h"
#include "common/envs/mujoco/mujoco_environment.h"
#include "common/envs/mujoco/renderer.h"
#include "common/envs/registry.h"
#include "common/rl/policy.h"
#include "common/rl/rollout.h"
#include "common/util/check.h"
#include "common/util/rng.h"
#include "common/util/run_program.h"

namespace cher::actor {
namespace {
namespace fs = std::filesystem;

// the index of "X,Y" among the task's evaluation targets (0 for ""); the message lists them
int TargetIndex(const envs::EnvSpec& spec, const std::string& target) {
  if (target.empty()) return spec.eval_targets.empty() ? -1 : 0;
  std::string known;
  for (size_t i = 0; i < spec.eval_targets.size(); ++i) {
    const auto& t = spec.eval_targets[i];
    std::ostringstream name;
    name << t[0] << "," << t[1];
    if (name.str() == target) return static_cast<int>(i);
    known += ' ';
    known += name.str();
  }
  CHER_THROW_UNLESS(false, "--target ", target, " is not an evaluation target of ", spec.name,
                    known.empty() ? " (it has none)" : "; its targets:" + known);
  return -1;
}

// ffmpeg reading raw RGB frames on its standard input; the extension of `out` picks the format.
// ffmpeg is started with an argument vector (run_program.h): the file's name reaches it whole,
// as the file protocol's ("file:NAME": a name with a colon is no protocol, one with a leading
// dash no option), and nothing else runs.
class Encoder {
 public:
  Encoder(const std::string& out, int width, int height, double fps) : out_(out) {
    CHER_THROW_UNLESS(FindProgram("ffmpeg").has_value(),
                      "ffmpeg is not installed; it encodes the video (apt-get install ffmpeg)");
    const std::string ext = fs::path(out).extension().string();
    std::vector<std::string> format;
    if (ext == ".mp4") {
      format = {"-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "23"};
    } else if (ext == ".gif") {
      format = {"-vf", "split[a][b];[a]palettegen[p];[b][p]paletteuse"};
    } else if (ext == ".png") {
      format = {"-update", "1", "-frames:v", "1"};  // overwritten by every frame: the last stays
    } else {
      CHER_THROW_UNLESS(false, "--out ", out, ": the extension must be .mp4, .gif or .png");
    }
    std::ostringstream size, rate;
    size << width << "x" << height;
    rate << fps;
    ProgramSpec spec;
    spec.argv = {"ffmpeg",   "-nostdin", "-loglevel", "error", "-y",
                 "-f",       "rawvideo", "-pix_fmt",  "rgb24", "-s",
                 size.str(), "-r",       rate.str(),  "-i",    "pipe:0"};
    spec.argv.insert(spec.argv.end(), format.begin(), format.end());
    spec.argv.push_back("file:" + out);
    still_ = ext == ".png";
    ffmpeg_ = std::make_unique<ProgramPipe>(spec);
  }
  // a still keeps only the newest frame, handed over at Finish
  void Add(const std::vector<uint8_t>& rgb) {
    if (still_) {
      last_ = rgb;
      return;
    }
    Write(rgb);
  }
  void Finish() {
    if (still_ && !last_.empty()) Write(last_);
    const ProgramResult result = ffmpeg_->Finish();
    CHER_THROW_UNLESS(result.ok(), "ffmpeg could not write ", out_, " (", result.Describe(), ")",
                      Said(result));
  }

 private:
  void Write(const std::vector<uint8_t>& rgb) {
    if (ffmpeg_->Write(rgb)) return;
    // ffmpeg stopped reading: it exited, saying why (most often: the file cannot be written)
    const ProgramResult result = ffmpeg_->Finish();
    CHER_THROW_UNLESS(false, "ffmpeg could not write ", out_, ": it stopped reading frames (",
                      result.Describe(), ")", Said(result));
  }
  // what ffmpeg said, if anything
  static std::string Said(const ProgramResult& result) {
    std::string text = result.output;
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
    return text.empty() ? std::string() : ": " + text;
  }
  std::string out_;
  std::unique_ptr<ProgramPipe> ffmpeg_;
  bool still_ = false;
  std::vector<uint8_t> last_;
};

}  // namespace

void WriteVideo(const VideoOptions& options) {
  CHER_THROW_UNLESS(!options.out.empty(), "--video needs --out FILE (.mp4, .gif or .png)");
  CHER_THROW_UNLESS(options.max_steps >= 0, "--max-steps must be >= 0, got ", options.max_steps);
  const config::RunConfig config = RunConfigOf(options.run_dir);
  const rl::TaskSpec task = config::TaskOf(config);
  auto env = envs::MakeEnvironment(config.run.env, config.env);
  auto* mujoco = dynamic_cast<envs::MujocoEnvironment*>(env.get());
  // the ring's picture of an episode is its space-time diagram, made by the trace instead
  CHER_THROW_UNLESS(mujoco != nullptr, "--video films the MuJoCo tasks; ", config.run.env,
                    " is a traffic task, with no scene to film",
                    config.run.env == "ring"
                        ? ": its picture of an episode is the space-time diagram, which "
                          "`cher-actor --trace RUN` records and `cher-coordinator report` draws"
                        : "");
  const envs::EnvSpec& spec = env->spec();
  const int target = TargetIndex(spec, options.target);
  const CheckpointedPolicy loaded = LoadRunPolicy(options.run_dir, options.checkpoint).policy;
  rl::ActingPolicy policy(config.algo, task, config.exploration);
  policy.SetWeights(loaded.weights);
  env->SetEvalTarget(target);
  envs::OffscreenRenderer renderer(mujoco, options.width, options.height);
  // the episode is the run's first evaluation episode of that target, as --trace's
  Rng rng(config.run.seed, rl::kEvalStream);
  uint64_t seed = 0;
  for (int t = 0; t <= std::max(target, 0); ++t) {
    seed = rng.NextU64();
    if (t < std::max(target, 0)) {
      for (int e = 1; e < config.eval.episodes; ++e) rng.NextU64();
    }
  }
  const double fps = 1.0 / renderer.seconds_per_step();
  Encoder encoder(options.out, options.width, options.height, fps);
  const bool relative = spec.goal_mode == envs::GoalMode::kRelative;
  const int gx = spec.goal_dim() ? spec.goal_indices[0] : 0;
  const int gy = spec.goal_dim() ? spec.goal_indices[1] : 1;
  std::vector<envs::SceneMarker> markers;
  int frames = 0;
  rl::EvaluationRollout rollout(env.get(), &policy);
  const rl::RolloutEpisode episode = rollout.Run(seed, rng, [&](const rl::RolloutStep& s) {
    if (options.max_steps > 0 && s.t >= options.max_steps) return;
    markers.clear();
    if (target >= 0) {
      envs::SceneMarker goal;
      goal.x = spec.eval_targets[target][0];
      goal.y = spec.eval_targets[target][1];
      goal.radius = 0.8;
      goal.rgba[0] = 0.1f, goal.rgba[1] = 0.9f, goal.rgba[2] = 0.2f, goal.rgba[3] = 0.7f;
      markers.push_back(goal);
    }
    if (s.goal.size() >= 2) {
      // the goal the manager set, in the plane (relative goals from where the agent is)
      envs::SceneMarker goal;
      goal.x = s.goal[0] + (relative ? s.observation[gx] : 0.0);
      goal.y = s.goal[1] + (relative ? s.observation[gy] : 0.0);
      goal.z = 0.5;
      goal.radius = 0.4;
      markers.push_back(goal);
    }
    encoder.Add(renderer.Render(markers));
    ++frames;
  });
  encoder.Finish();
  std::ostringstream where;
  if (target >= 0) {
    where << ", target (" << spec.eval_targets[target][0] << ", " << spec.eval_targets[target][1]
          << ")";
  }
  std::printf(
      "%s: %d frames at %.0f fps, %dx%d, policy of step %lld (%s), return %.3f over %d "
      "steps%s\n",
      options.out.c_str(), frames, fps, options.width, options.height,
      static_cast<long long>(loaded.steps), loaded.path.c_str(), episode.ret, episode.length,
      where.str().c_str());
}

}  // namespace cher::actor
