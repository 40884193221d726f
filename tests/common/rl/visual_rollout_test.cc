// Tests common/rl/rollout.cc on Visual Ant Maze: a rollout draws only the images the manager and
// the replay read (each period's first, and the next image where a period ends), and those are the
// bytes a rollout drawing every step would have sent, so the replay samples the same batches.
#include <algorithm>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "common/envs/mujoco/visual_ant_maze_env.h"
#include "common/rl/learner_core.h"
#include "common/rl/replay.h"
#include "common/rl/rollout.h"

namespace cher::rl {
namespace {

// Visual Ant Maze drawing an image after every reset and step whatever it is asked: the frames a
// rollout saw before it drew on request.
class EveryImageDrawn final : public envs::Environment {
 public:
  explicit EveryImageDrawn(const envs::EnvOptions& options) : env_(options) {}
  const envs::EnvSpec& spec() const override { return env_.spec(); }
  void Reset(uint64_t seed, envs::Observation* obs) override { env_.Reset(seed, obs); }
  envs::StepOutcome Step(std::span<const double> action, envs::Observation* obs) override {
    return env_.Step(action, obs);
  }
  std::span<const double> info() const override { return env_.info(); }
  void SetEvalTarget(int index) override { env_.SetEvalTarget(index); }
  int64_t clipped_actions() const override { return env_.clipped_actions(); }
  int64_t simulator_faults() const override { return env_.simulator_faults(); }
  void DrawImage(envs::Observation* obs) const override { env_.DrawImage(obs); }

 private:
  envs::VisualAntMazeEnv env_;
};

// Episodes of 25 steps: periods of 10, 10 and 5, so an episode's end cuts a period short.
envs::EnvOptions ShortEpisodes() {
  envs::EnvOptions options;
  options.horizon = 25;
  return options;
}

// Initialised actor networks (the authors' initialisation), so that the manager's goals depend on
// the image it reads.
WeightsVersion InitialisedActors(const RlConfig& config, const TaskSpec& task) {
  Rng rng(17);
  WeightsVersion weights;
  weights.version = 1;
  for (const auto& [name, shape] : {std::pair{"worker_actor", WorkerActorShape(config, task)},
                                    std::pair{"manager_actor", ManagerActorShape(config, task)}}) {
    nn::Mlp net(shape);
    net.Initialize(rng);
    weights.net_names.push_back(name);
    weights.net_params.emplace_back(net.params().data(), net.params().data() + net.num_params());
  }
  return weights;
}

// One acting side: an environment, CHER's acting policy at its initial weights, its chunks.
struct Side {
  std::unique_ptr<envs::Environment> env;
  RlConfig config;
  TaskSpec task;
  std::unique_ptr<ActingPolicy> policy;
  std::unique_ptr<ChunkBuilder> builder;
  std::unique_ptr<TrainingRollout> rollout;
  std::vector<TransitionChunk> chunks;

  explicit Side(std::unique_ptr<envs::Environment> e) : env(std::move(e)) {
    config.algo = Algo::kCher;
    task = TaskFromSpec(env->spec(), Algo::kCher);
    policy = std::make_unique<ActingPolicy>(config, task, ExplorationConfig{});
    policy->SetWeights(InitialisedActors(config, task));
    TransitionChunk header;
    header.run_id = "visual-rollout-test";
    header.actor_incarnation = 1;
    header.env_name = env->spec().name;
    header.obs_dim = task.shape.obs_dim;
    header.context_dim = task.shape.context_dim;
    header.goal_dim = task.shape.goal_dim;
    header.action_dim = task.shape.action_dim;
    header.image_bytes = env->spec().image_bytes();
    builder = std::make_unique<ChunkBuilder>(header, env->spec().info_names, 20);
    rollout = std::make_unique<TrainingRollout>(env.get(), policy.get(), builder.get());
  }
  void Run(int steps, uint64_t seed) {
    Rng rng(seed);
    for (int i = 0; i < steps; ++i) {
      // noisy acting runs the manager's encoder on each period's first image
      if (rollout->Step(ActMode::kNoisy, rng).chunk_full) {
        chunks.push_back(builder->chunk());
        builder->Clear();
      }
    }
    if (!builder->empty()) chunks.push_back(builder->chunk());  // the last, partial one
  }
};

bool AllZero(const std::vector<uint8_t>& bytes, int64_t at, int count) {
  return std::all_of(bytes.begin() + at, bytes.begin() + at + count,
                     [](uint8_t b) { return b == 0; });
}

bool SameBytes(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b, int64_t at,
               int count) {
  return std::equal(a.begin() + at, a.begin() + at + count, b.begin() + at);
}

TEST(VisualRolloutTest, OnlyTheImagesTheReplayReadsAreDrawnAndTheyAreThoseOfEveryStepDrawn) {
  Side on_request(std::make_unique<envs::VisualAntMazeEnv>(ShortEpisodes()));
  Side every(std::make_unique<EveryImageDrawn>(ShortEpisodes()));
  constexpr int kSteps = 100;  // four episodes
  on_request.Run(kSteps, 7);
  every.Run(kSteps, 7);
  ASSERT_EQ(on_request.chunks.size(), every.chunks.size());
  ASSERT_FALSE(on_request.chunks.empty());
  const int bytes = on_request.env->spec().image_bytes();
  // the steps in order, over the chunks (a chunk of frames holds fewer than 20 steps: its budget)
  struct At {
    size_t chunk;
    int t;
  };
  std::vector<At> stream;
  for (size_t c = 0; c < every.chunks.size(); ++c) {
    const TransitionChunk& lazy = on_request.chunks[c];
    const TransitionChunk& full = every.chunks[c];
    ASSERT_EQ(lazy.obs, full.obs) << "chunk " << c;
    ASSERT_EQ(lazy.action, full.action) << "chunk " << c;
    ASSERT_EQ(lazy.goal, full.goal) << "chunk " << c;
    ASSERT_EQ(lazy.period_start, full.period_start) << "chunk " << c;
    for (int t = 0; t < lazy.num_steps; ++t) stream.push_back({c, t});
  }
  int drawn = 0, left = 0;
  for (size_t i = 0; i < stream.size(); ++i) {
    const auto [c, t] = stream[i];
    const TransitionChunk& lazy = on_request.chunks[c];
    const TransitionChunk& full = every.chunks[c];
    const int64_t at = int64_t{t} * bytes;
    ASSERT_FALSE(AllZero(full.image, at, bytes)) << "every step of the reference has an image";
    if (lazy.period_start[t]) {
      EXPECT_TRUE(SameBytes(lazy.image, full.image, at, bytes)) << "chunk " << c << " step " << t;
      ++drawn;
    } else {
      EXPECT_TRUE(AllZero(lazy.image, at, bytes)) << "chunk " << c << " step " << t;
      ++left;
    }
    // a period ends where the episode does or where the next step starts one
    const bool ends = lazy.done[t] || lazy.truncated[t] ||
                      (i + 1 < stream.size() &&
                       on_request.chunks[stream[i + 1].chunk].period_start[stream[i + 1].t] != 0);
    if (ends) {
      EXPECT_TRUE(SameBytes(lazy.next_image, full.next_image, at, bytes))
          << "chunk " << c << " step " << t;
    } else {
      EXPECT_TRUE(AllZero(lazy.next_image, at, bytes)) << "chunk " << c << " step " << t;
    }
  }
  ASSERT_EQ(stream.size(), 100u);
  // 100 steps in episodes of 25: 12 periods start; the other 88 steps' images are not drawn
  EXPECT_EQ(drawn, 12);
  EXPECT_EQ(left, kSteps - 12);

  // the manager's batches are the same bits either way
  const TaskSpec& task = on_request.task;
  auto replay = [&](const Side& side) {
    auto r = std::make_unique<HierarchicalReplay>(task.shape, task.goals, 10, 10000, 0.1,
                                                  WorkerSampling{}, bytes);
    for (const TransitionChunk& c : side.chunks) EXPECT_EQ(r->Ingest(c), IngestStatus::kAccepted);
    return r;
  };
  const auto lazy_replay = replay(on_request), full_replay = replay(every);
  ASSERT_EQ(lazy_replay->size_periods(), 12);
  Rng rng_a(3), rng_b(3);
  ManagerBatch a, b;
  lazy_replay->SampleManager(64, rng_a, &a);
  full_replay->SampleManager(64, rng_b, &b);
  EXPECT_EQ(a.image, b.image);
  EXPECT_EQ(a.next_image, b.next_image);
  EXPECT_EQ(a.state, b.state);
  EXPECT_EQ(a.next_state, b.next_state);
}

TEST(VisualRolloutTest, AnEvaluationDrawsEachPeriodsFirstImageAsEveryStepDrawnWould) {
  envs::VisualAntMazeEnv on_request(ShortEpisodes());
  EveryImageDrawn every(ShortEpisodes());
  RlConfig config;
  config.algo = Algo::kCher;
  const TaskSpec task = TaskFromSpec(on_request.spec(), Algo::kCher);
  ActingPolicy policy_a(config, task, ExplorationConfig{}), policy_b(config, task, {});
  policy_a.SetWeights(InitialisedActors(config, task));
  policy_b.SetWeights(InitialisedActors(config, task));
  EvaluationRollout lazy(&on_request, &policy_a), full(&every, &policy_b);
  Rng rng_a(2), rng_b(2);
  // the goals the manager chose from its images, step by step
  std::vector<std::vector<float>> goals_a, goals_b;
  lazy.Run(5, rng_a,
           [&](const RolloutStep& s) { goals_a.emplace_back(s.goal.begin(), s.goal.end()); });
  full.Run(5, rng_b,
           [&](const RolloutStep& s) { goals_b.emplace_back(s.goal.begin(), s.goal.end()); });
  ASSERT_EQ(goals_a.size(), 25u);
  EXPECT_EQ(goals_a, goals_b);
  // and they were read from the images: the three periods' goals differ
  EXPECT_NE(goals_a[0], goals_a[10]);
  EXPECT_NE(goals_a[10], goals_a[20]);
}

}  // namespace
}  // namespace cher::rl
