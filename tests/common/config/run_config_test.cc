// Tests common/config/run_config.cc.
#include "common/config/run_config.h"

#include <sched.h>

#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "common/util/check.h"
#include "common/util/thread_pool.h"
#include "support/point_task.h"

namespace cher::config {
namespace {

// Expects `text` to be rejected with a message containing every one of `parts`.
void ExpectRejected(const std::string& text, std::initializer_list<const char*> parts) {
  try {
    ParseRunConfig(text, "my.toml");
    FAIL() << "accepted: " << text;
  } catch (const Error& e) {
    for (const char* part : parts) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "'" << e.what() << "' lacks '" << part << "'";
    }
  }
}

TEST(RunConfigTest, DefaultsWhenEmpty) {
  const RunConfig dut = ParseRunConfig("", "empty.toml");
  EXPECT_EQ(dut.run.env, "point-maze");
  EXPECT_EQ(dut.algo.algo, rl::Algo::kCher);
  EXPECT_EQ(dut.algo.meta_period, 10);
  EXPECT_EQ(dut.algo.batch_size, 128);
  EXPECT_EQ(dut.algo.buffer_transitions, 200000);
  EXPECT_EQ(dut.exploration.random_steps, 10000);
  EXPECT_FALSE(dut.lambda_set);
}

TEST(RunConfigTest, ReadsEverySection) {
  const RunConfig dut = ParseRunConfig(R"(
[run]
env = "ant-maze"
algo = "cher"
seed = 3
steps = 5000
actors = 4
[env]
horizon = 200
[env.params]
contact_forces = 1
[algo]
delta = -12.5
cg_form = "paper"
[algo.worker]
hidden = [64, 64]
gamma = 0.95
[exploration]
random_steps = 100
[learner]
credit_steps = 500
[eval]
episodes = 3
)",
                                       "full.toml");
  EXPECT_EQ(dut.run.env, "ant-maze");
  EXPECT_EQ(dut.algo.seed, 3u);
  EXPECT_EQ(dut.run.actors, 4);
  EXPECT_EQ(*dut.env.horizon, 200);
  EXPECT_EQ(dut.env.params.at("contact_forces"), 1.0);
  EXPECT_EQ(*dut.algo.delta, -12.5);
  EXPECT_EQ(dut.algo.cg_form, rl::CooperativeGradientForm::kPaper);  // the default is code
  EXPECT_EQ(dut.algo.worker.hidden, (std::vector<int>{64, 64}));
  EXPECT_FLOAT_EQ(dut.algo.worker.gamma, 0.95f);
  EXPECT_EQ(dut.exploration.random_steps, 100);
  EXPECT_EQ(dut.learner.credit_steps, 500);
  EXPECT_EQ(dut.eval.episodes, 3);
}

TEST(RunConfigTest, UnknownKeyNamesKeyAndFile) {
  ExpectRejected("[algo]\nlamda = 0.1\n", {"my.toml", "algo.lamda", "unknown key"});
  ExpectRejected("[runn]\nsteps = 1\n", {"my.toml", "runn"});
  ExpectRejected("[algo.worker]\nhiden = [1]\n", {"algo.worker.hiden"});
}

TEST(RunConfigTest, WrongTypeAndImpossibleValues) {
  ExpectRejected("[run]\nsteps = \"many\"\n", {"my.toml", "run.steps", "integer"});
  ExpectRejected("[run]\nsteps = -5\n", {"run.steps", "positive"});
  ExpectRejected("[algo]\nlambda = 0.1\ndelta = -3\n", {"algo.lambda", "algo.delta", "both"});
  ExpectRejected("[run]\nalgo = \"td3\"\n[algo]\nlambda = 0.1\n", {"cher only"});
  ExpectRejected("[run]\nalgo = \"sac\"\n", {"unknown algorithm", "sac"});
  ExpectRejected("[algo]\nbatch_size = 0\n", {"batch_size"});
  ExpectRejected("[run]\nlcm_url = \"tcp://1.2.3.4\"\n", {"run.lcm_url"});
  ExpectRejected("[run\nsteps = 1\n", {"my.toml"});  // TOML syntax error
}

TEST(RunConfigTest, NonFiniteAndAbsurdValuesAreRefusedNamingTheKey) {
  ExpectRejected("[algo]\nlambda = inf\n", {"my.toml", "lambda must be finite", "inf"});
  ExpectRejected("[algo]\nlambda = nan\n", {"lambda must be finite"});
  ExpectRejected("[algo]\nlambda = 1e999\n", {"my.toml"});  // TOML itself: out of range
  ExpectRejected("[algo]\ndelta = -inf\n", {"delta must be finite", "-inf"});
  ExpectRejected("[algo]\ndelta = nan\n", {"delta must be finite"});
  ExpectRejected("[algo]\nlambda = 1e6\n", {"lambda must be finite in [0, 1000]"});
  ExpectRejected("[algo.worker]\nactor_lr = 5.0\n", {"learning rates must be in (0, 1]"});
  ExpectRejected("[algo]\nlambda_lr = nan\n", {"lambda_lr"});
  ExpectRejected("[run]\nsteps = 9000000000000000000\n", {"run.steps", "at most"});
  ExpectRejected("[cooperation]\ncoop_ratio = nan\n", {"cooperation.coop_ratio"});
  ExpectRejected("[cooperation]\ncoop_ratio = 1.5\n", {"cooperation.coop_ratio", "[0, 1)"});
  ExpectRejected("[cooperation]\nreference_j = inf\n", {"cooperation.reference_j"});
  ExpectRejected("[exploration]\nnoise = inf\n", {"exploration.noise"});
}

TEST(RunConfigTest, LearnerThreadsAreAutoOrACountTheCpusAllow) {
  EXPECT_EQ(ParseRunConfig("", "x").learner.threads, 0);  // auto
  EXPECT_EQ(ParseRunConfig("[learner]\nthreads = \"auto\"\n", "x").learner.threads, 0);
  EXPECT_EQ(ParseRunConfig("[learner]\nthreads = 1\n", "x").learner.threads, 1);
  ExpectRejected("[learner]\nthreads = 0\n", {"my.toml", "learner.threads", "\"auto\""});
  ExpectRejected("[learner]\nthreads = -2\n", {"learner.threads", "positive integer"});
  ExpectRejected("[learner]\nthreads = \"all\"\n", {"learner.threads"});
  ExpectRejected("[learner]\nthreads = 1.5\n", {"learner.threads"});
  // more than the affinity mask holds is refused, naming the key and the CPUs there are
  const int cpus = AvailableCpus();
  RunConfig too_many =
      ParseRunConfig("[learner]\nthreads = " + std::to_string(cpus + 1) + "\n", "x");
  try {
    CheckLearnerThreads(too_many);
    ADD_FAILURE() << "accepted " << cpus + 1 << " threads on " << cpus << " CPUs";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("learner.threads"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(std::to_string(cpus) + " CPU"), std::string::npos)
        << e.what();
  }
  too_many.learner.threads = cpus;
  EXPECT_NO_THROW(CheckLearnerThreads(too_many));
  // auto: the CPUs divided among the runs sharing them, at least 1, at most the cap
  EXPECT_EQ(AutoLearnerThreads(1), std::min(cpus, kMaxAutoLearnerThreads));
  EXPECT_EQ(AutoLearnerThreads(cpus), 1);
  EXPECT_EQ(AutoLearnerThreads(4 * cpus), 1);
  // config.toml records the count
  RunConfig two = ParseRunConfig("[learner]\nthreads = 2\n", "x");
  EXPECT_NE(ToToml(two).find("threads = 2\n"), std::string::npos);
  EXPECT_NE(ToToml(ParseRunConfig("", "x")).find("threads = \"auto\"\n"), std::string::npos);
}

// Runs `fn` on a thread of its own whose affinity mask holds only the first CPU of this one's, as
// under `taskset -c 0` or a one-CPU batch allocation (a mask is per thread: the test's stays).
template <typename Fn>
void OnOneCpu(Fn fn) {
  std::thread narrowed([&] {
    cpu_set_t mask;
    CPU_ZERO(&mask);
    ASSERT_EQ(sched_getaffinity(0, sizeof(mask), &mask), 0);
    int first = 0;
    while (!CPU_ISSET(first, &mask)) ++first;
    CPU_ZERO(&mask);
    CPU_SET(first, &mask);
    ASSERT_EQ(sched_setaffinity(0, sizeof(mask), &mask), 0);
    fn();
  });
  narrowed.join();
}

TEST(RunConfigTest, AutoOnAOneCpuAffinityMaskIsOneThread) {
  int cpus = 0;
  int auto_threads = 0;
  std::string refusal;
  OnOneCpu([&] {
    cpus = AvailableCpus();
    auto_threads = AutoLearnerThreads(1);
    try {
      CheckLearnerThreads(ParseRunConfig("[learner]\nthreads = 2\n", "x"));
    } catch (const Error& e) {
      refusal = e.what();
    }
  });
  EXPECT_EQ(cpus, 1);
  EXPECT_EQ(auto_threads, 1);
  EXPECT_NE(refusal.find("1 CPU"), std::string::npos) << "2 threads on a 1-CPU mask: " << refusal;
}

TEST(RunConfigTest, ResolveAppliesEnvironmentDefaultsAndTask) {
  RunConfig dut = ParseRunConfig("[run]\nenv = \"point-task\"\n", "x.toml");
  support::PointTask env;
  envs::EnvSpec spec = env.spec();
  spec.default_lambda = 0.005;
  spec.reward_scale = 0.1;
  Resolve(spec, &dut);
  EXPECT_EQ(dut.algo.lambda, 0.005);
  EXPECT_EQ(dut.algo.reward_scale, 0.1);
  EXPECT_EQ(dut.task.obs_dim, 2);
  const rl::TaskSpec task = TaskOf(dut);
  EXPECT_EQ(task.shape.goal_dim, 2);
  // a given λ wins over the default
  RunConfig fixed = ParseRunConfig("[run]\nenv = \"point-task\"\n[algo]\nlambda = 0.2\n", "y");
  Resolve(spec, &fixed);
  EXPECT_EQ(fixed.algo.lambda, 0.2);
}

TEST(RunConfigTest, ResolvedTomlRoundTripsExactly) {
  RunConfig dut = ParseRunConfig(
      "[run]\nenv = \"point-task\"\nseed = 9\n[algo]\ndelta = -1.25\n"
      "[env.params]\nwall = 2.5\n",
      "z.toml");
  support::PointTask env;
  Resolve(env.spec(), &dut);
  dut.run.run_id = MakeRunId(dut, 42);
  const std::string text = ToToml(dut);
  const RunConfig back = ParseRunConfig(text, "config.toml");
  EXPECT_EQ(ToToml(back), text);
  EXPECT_EQ(ConfigHash(back), ConfigHash(dut));
  EXPECT_EQ(back.task.eval_targets, env.spec().eval_targets);
  EXPECT_EQ(back.task.goal_mode, envs::GoalMode::kRelative);
  // the run id does not change the hash; a different value does
  RunConfig other = back;
  other.run.run_id = "another";
  EXPECT_EQ(ConfigHash(other), ConfigHash(back));
  other.algo.batch_size = 64;
  EXPECT_NE(ConfigHash(other), ConfigHash(back));
}

TEST(RunConfigTest, RunIdFormat) {
  RunConfig dut;
  dut.run.env = "ant-four-rooms";
  dut.run.algo = "cher";
  dut.run.seed = 12;
  const std::string id = MakeRunId(dut, 7);
  EXPECT_EQ(id.rfind("ant-four-rooms-cher-s12-", 0), 0u);
  EXPECT_EQ(id.size(), std::string("ant-four-rooms-cher-s12-").size() + 6);
  EXPECT_NE(MakeRunId(dut, 8), id);
}

}  // namespace
}  // namespace cher::config
