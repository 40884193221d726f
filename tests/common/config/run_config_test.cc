// Tests common/config/run_config.cc.
#include "common/config/run_config.h"

#include <sched.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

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

TEST(RunConfigTest, ACheckpointEveryZeroStepsIsRefusedNotAHang) {
  // 0 (or less) never moved the learner's next checkpoint past its steps: a silent hang
  ExpectRejected("[learner]\ncheckpoint_every_steps = 0\n",
                 {"my.toml", "learner.checkpoint_every_steps", "[1, ", "got 0"});
  ExpectRejected("[learner]\ncheckpoint_every_steps = -20000\n",
                 {"learner.checkpoint_every_steps", "got -20000"});
  EXPECT_EQ(
      ParseRunConfig("[learner]\ncheckpoint_every_steps = 1\n", "x").learner.checkpoint_every_steps,
      1);
}

TEST(RunConfigTest, TimeoutsMustBePositiveAndFinite) {
  for (const char* bad : {"0", "-1.0", "nan", "inf"}) {
    ExpectRejected(std::string("[actor]\nlearner_timeout_s = ") + bad + "\n",
                   {"my.toml", "actor.learner_timeout_s", "(0, 86400]"});
    // a final evaluation waited for 0 s finished the run with none
    ExpectRejected(std::string("[eval]\nfinal_timeout_s = ") + bad + "\n",
                   {"my.toml", "eval.final_timeout_s", "(0, 86400]"});
  }
}

TEST(RunConfigTest, BuffersAndBatchesPastAnyMachineAreRefusedNamingTheKey) {
  // 1e11 transitions was a bare std::bad_alloc in the learner; 5e6 columns ran into the OOM killer
  ExpectRejected("[algo]\nbuffer_transitions = 100000000000\n",
                 {"my.toml", "algo.buffer_transitions", "10000000000", "got 100000000000"});
  ExpectRejected("[algo]\nbatch_size = 5000000\n", {"my.toml", "algo.batch_size", "1000000"});
  ExpectRejected("[algo]\nbatch_size = 5000000000\n", {"algo.batch_size", "out of range"});
}

TEST(RunConfigTest, LongStringsAreRefusedWithoutRepeatingThem) {
  // a megabyte URL was copied into every log line that names it
  const std::string url = "udpm://239.255.76.67:7667?" + std::string(1 << 20, 'x');
  try {
    ParseRunConfig("[run]\nlcm_url = \"" + url + "\"\n", "my.toml");
    ADD_FAILURE() << "a " << url.size() << "-character URL was accepted";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_LT(what.size(), 200u) << what.substr(0, 200);
    EXPECT_NE(what.find("run.lcm_url"), std::string::npos) << what.substr(0, 200);
    EXPECT_NE(what.find("characters long"), std::string::npos) << what.substr(0, 200);
  }
  ExpectRejected("[run]\nlcm_url = \"udpm://" + std::string(600, '1') + "\"\n",
                 {"run.lcm_url", "at most 512"});
  ExpectRejected("[run]\nenv = \"" + std::string(65, 'e') + "\"\n", {"run.env", "at most 64"});
  ExpectRejected("[run]\nenv = \"\"\n", {"run.env", "empty"});
  ExpectRejected("[run]\nrun_id = \"" + std::string(41, 'r') + "\"\n", {"run.run_id", "40"});
  ExpectRejected("[cooperation]\nreference = \"" + std::string(5000, '/') + "\"\n",
                 {"cooperation.reference", "at most 4096"});
  ExpectRejected("[env.params]\n" + std::string(70, 'k') + " = 1\n", {"env.params", "at most 64"});
}

// A value outside each key's range, and what the refusal must name. Keys the learning core's own
// check covers (lambda, delta) are named by it, under [algo].
struct BadValue {
  const char* text;
  const char* names;
};

TEST(RunConfigTest, EveryNumericKeyIsBoundedNamingTheKey) {
  const BadValue rows[] = {
      {"[run]\nseed = 4294967296", "run.seed"},
      {"[run]\nsteps = 0", "run.steps"},
      {"[run]\nactors = 65", "run.actors"},
      {"[env]\nhorizon = 0", "env.horizon"},
      {"[env]\nhorizon = 2000000", "env.horizon"},
      {"[env]\nreward_scale = 0", "env.reward_scale"},
      {"[env]\nreward_scale = nan", "env.reward_scale"},
      {"[env.params]\nwall = inf", "env.params.wall"},
      {"[algo]\nmeta_period = 0", "algo.meta_period"},
      {"[algo]\nmeta_period = 1001", "algo.meta_period"},
      {"[algo]\nbatch_size = 0", "algo.batch_size"},
      {"[algo]\nbuffer_transitions = 5", "algo.buffer_transitions"},
      {"[algo]\nlearning_starts = -1", "algo.learning_starts"},
      {"[algo]\nupdates_per_step = 0", "algo.updates_per_step"},
      {"[algo]\nupdates_per_step = inf", "algo.updates_per_step"},
      {"[algo]\nupdates_per_step = 1000", "algo.updates_per_step"},
      {"[algo]\nworker_actor_every = 0", "algo.worker_actor_every"},
      {"[algo]\nmanager_critic_every = 0", "algo.manager_critic_every"},
      {"[algo]\nmanager_actor_every = 2000000", "algo.manager_actor_every"},
      {"[algo]\nlambda = -1", "[algo] lambda"},
      {"[algo]\ndelta = 1e13", "algo.delta"},
      {"[algo]\nlambda_log_init = nan", "algo.lambda_log_init"},
      {"[algo]\nlambda_lr = 0", "algo.lambda_lr"},
      {"[algo]\nlambda_start_updates = -5", "algo.lambda_start_updates"},
      {"[algo]\nhiro_candidates = 1", "algo.hiro_candidates"},
      {"[algo]\nhiro_candidates = 100000", "algo.hiro_candidates"},
      {"[algo]\nhac_test_rate = 1.5", "algo.hac_test_rate"},
      {"[algo]\nhac_threshold = inf", "algo.hac_threshold"},
      {"[algo]\nhac_hindsight_goal_fraction = nan", "algo.hac_hindsight_goal_fraction"},
      {"[algo.worker]\nhidden = []", "algo.worker.hidden"},
      {"[algo.manager]\nhidden = [256, 0]", "algo.manager.hidden"},
      {"[algo.worker]\nhidden = [100000]", "algo.worker.hidden"},
      {"[algo.worker]\nactor_lr = 0", "algo.worker.actor_lr"},
      {"[algo.manager]\ncritic_lr = nan", "algo.manager.critic_lr"},
      {"[algo.worker]\ngamma = 0", "algo.worker.gamma"},
      {"[algo.manager]\ngamma = 1.5", "algo.manager.gamma"},
      {"[algo.worker]\ntau = 2", "algo.worker.tau"},
      {"[algo.manager]\ntarget_noise = -0.1", "algo.manager.target_noise"},
      {"[algo.worker]\ntarget_noise = inf", "algo.worker.target_noise"},
      {"[algo.worker]\ntarget_noise_clip = nan", "algo.worker.target_noise_clip"},
      {"[algo.manager]\nhuber_delta = 0", "algo.manager.huber_delta"},
      {"[exploration]\nrandom_steps = -1", "exploration.random_steps"},
      {"[exploration]\nnoise = 0", "exploration.noise"},
      {"[exploration]\nnoise = 100", "exploration.noise"},
      {"[actor]\nchunk_steps = 0", "actor.chunk_steps"},
      {"[actor]\nheartbeat_period_s = 0", "actor.heartbeat_period_s"},
      {"[actor]\nheartbeat_period_s = nan", "actor.heartbeat_period_s"},
      {"[actor]\nlearner_timeout_s = -60", "actor.learner_timeout_s"},
      {"[learner]\nweights_every_updates = 0", "learner.weights_every_updates"},
      {"[learner]\nweights_resend_s = 0", "learner.weights_resend_s"},
      {"[learner]\nweights_resend_s = inf", "learner.weights_resend_s"},
      {"[learner]\ncheckpoint_every_steps = 0", "learner.checkpoint_every_steps"},
      {"[learner]\nlog_interval_s = inf", "learner.log_interval_s"},
      {"[learner]\ncredit_steps = 10", "learner.credit_steps"},
      {"[learner]\ncredit_steps = 100000000", "learner.credit_steps"},
      {"[learner]\ningest_queue = 8", "learner.ingest_queue"},
      {"[learner]\ningest_queue = 100000000", "learner.ingest_queue"},
      {"[learner]\nthreads = 5000", "learner.threads"},
      {"[eval]\nevery_steps = 0", "eval.every_steps"},
      {"[eval]\nepisodes = 0", "eval.episodes"},
      {"[eval]\nepisodes = 100000", "eval.episodes"},
      {"[eval]\nstop_success = 1.5", "eval.stop_success"},
      {"[eval]\nstop_success = nan", "eval.stop_success"},
      {"[eval]\nfinal_timeout_s = 0", "eval.final_timeout_s"},
      {"[cooperation]\ncoop_ratio = -0.5", "cooperation.coop_ratio"},
      {"[cooperation]\nreference_j = nan", "cooperation.reference_j"},
  };
  for (const BadValue& row : rows) {
    SCOPED_TRACE(row.text);
    ExpectRejected(std::string(row.text) + "\n", {"my.toml", row.names});
  }
}

// The resolved config of the point task, as config.toml holds it.
std::string PointTaskToml() {
  RunConfig c = ParseRunConfig("[run]\nenv = \"point-task\"\n", "x");
  Resolve(support::PointTask().spec(), &c);
  return ToToml(c);
}

TEST(RunConfigTest, TheTasksFactsAreBounded) {
  const std::string text = PointTaskToml();
  EXPECT_NO_THROW(ParseRunConfig(text, "config.toml"));
  const BadValue rows[] = {
      {"obs_dim = 2\n|obs_dim = 0\n", "task.obs_dim"},
      {"context_dim = 2\n|context_dim = 1000000000\n", "task.context_dim"},
      {"action_high = [1.0, 1.0]\n|action_high = [1.0]\n", "task.action_high"},
      {"action_low = [-1.0, -1.0]\n|action_low = [-1.0, nan]\n", "task.action_low"},
      {"goal_indices = [0, 1]\n|goal_indices = [0, 7]\n", "task.goal_indices"},
      {"goal_high = [1.0, 1.0]\n|goal_high = [1.0, 1.0, 1.0]\n", "task.goal_high"},
      {"name = \"point-task\"\n|name = "
       "\"a-name-longer-than-sixty-four-characters-that-no-environment-has-x\"\n",
       "task.name"},
      {"horizon = 50\n|horizon = 0\n", "task.horizon"},
      {"reward_scale = 1.0\n|reward_scale = inf\n", "task.reward_scale"},
      {"default_coop_ratio = 0.25\n|default_coop_ratio = 2.0\n", "task.default_coop_ratio"},
      {"eval_targets = [[0.6, 0.6]|eval_targets = [[inf, 0.6]", "task.eval_targets"},
  };
  for (const BadValue& row : rows) {
    SCOPED_TRACE(row.text);
    const std::string edit = row.text;
    const std::string from = edit.substr(0, edit.find('|'));
    const size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << "no '" << from << "' in\n" << text;
    std::string bad = text;
    bad.replace(at, from.size(), edit.substr(edit.find('|') + 1));
    ExpectRejected(bad, {"my.toml", row.names});
  }
}

TEST(RunConfigTest, EveryShippedConfigLoads) {
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(CHER_SOURCE_DIR "/configs")) {
    if (entry.path().extension() != ".toml") continue;
    EXPECT_NO_THROW(LoadRunConfig(entry.path().string())) << entry.path();
    ++files;
  }
  EXPECT_EQ(files, 32);
}

TEST(RunConfigTest, ResolveRefusesALearnerLargerThanTheMachine) {
  // 10¹⁰ point-task transitions are some 550 GiB: more than any machine these tests run on
  RunConfig dut = ParseRunConfig(
      "[run]\nenv = \"point-task\"\n[algo]\nbuffer_transitions = 10000000000\n", "x.toml");
  try {
    Resolve(support::PointTask().spec(), &dut);
    ADD_FAILURE() << "a learner of 10^10 transitions was resolved";
  } catch (const Error& e) {
    const std::string what = e.what();
    for (const char* part : {"algo.buffer_transitions", "= 10000000000", "GiB", "lower it"}) {
      EXPECT_NE(what.find(part), std::string::npos) << what;
    }
  }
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

TEST(RunConfigTest, PrecisionIsFp32OrBf16AndOnlyBf16IsWrittenOut) {
  EXPECT_EQ(ParseRunConfig("", "x").nn.precision, "fp32");
  const RunConfig bf16 = ParseRunConfig("[nn]\nprecision = \"bf16\"\n", "x");
  EXPECT_EQ(bf16.nn.precision, "bf16");
  // both levels' networks take it (the learner builds them from algo)
  EXPECT_EQ(bf16.algo.worker.precision, nn::Precision::kBf16);
  EXPECT_EQ(bf16.algo.manager.precision, nn::Precision::kBf16);
  EXPECT_EQ(ParseRunConfig("", "x").algo.manager.precision, nn::Precision::kFp32);
  ExpectRejected("[nn]\nprecision = \"fp16\"\n", {"my.toml", "nn.precision", "\"bf16\"", "fp16"});
  ExpectRejected("[nn]\nprecision = 16\n", {"nn.precision"});
  ExpectRejected("[nn]\nthreads = 2\n", {"unknown key", "nn.threads"});
  // config.toml records bf16 and reads it back; an fp32 config has no [nn] section at all, so it
  // is (and hashes) as configs were before the choice existed
  EXPECT_NE(ToToml(bf16).find("\n[nn]\nprecision = \"bf16\"\n"), std::string::npos);
  EXPECT_EQ(ParseRunConfig(ToToml(bf16), "x").nn.precision, "bf16");
  const RunConfig fp32 = ParseRunConfig("[nn]\nprecision = \"fp32\"\n", "x");
  EXPECT_EQ(ToToml(fp32).find("[nn]"), std::string::npos);
  EXPECT_EQ(ConfigHash(fp32), ConfigHash(ParseRunConfig("", "x")));
  EXPECT_NE(ConfigHash(bf16), ConfigHash(fp32));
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

// A point-task config with `learner` as its [learner] section, resolved as a run's would be.
RunConfig ResolvedWithLearner(const std::string& learner) {
  support::PointTask env;
  RunConfig c = ParseRunConfig("[run]\nenv = \"point-task\"\n[learner]\n" + learner, "z.toml");
  Resolve(env.spec(), &c);
  c.run.run_id = MakeRunId(c, 1);
  return c;
}

TEST(RunConfigTest, TheSilentActorsStopIsWrittenOnlyWhenSetAndNeverNegative) {
  // the default waits, and its config.toml (and hash) is what it was before the key existed
  const RunConfig waits = ResolvedWithLearner("");
  EXPECT_EQ(waits.learner.silent_actors_stop_s, 0.0);
  EXPECT_EQ(ToToml(waits).find("silent_actors_stop_s"), std::string::npos);
  const RunConfig stops = ResolvedWithLearner("silent_actors_stop_s = 600\n");
  const std::string text = ToToml(stops);
  EXPECT_NE(text.find("silent_actors_stop_s = 600"), std::string::npos);
  EXPECT_EQ(ParseRunConfig(text, "config.toml").learner.silent_actors_stop_s, 600.0);
  EXPECT_NE(ConfigHash(stops), ConfigHash(waits));
  try {
    ResolvedWithLearner("silent_actors_stop_s = -1\n");
    FAIL() << "a negative limit was taken";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'learner.silent_actors_stop_s' must be finite in [0"),
              std::string::npos)
        << e.what();
  }
}

TEST(RunConfigTest, TheWeightsFragmentsAreAutoUnlessSetAndWrittenOnlyWhenSet) {
  // "auto" (0) by default and when asked, and its config.toml (and hash) is as before the keys
  const RunConfig automatic = ResolvedWithLearner("");
  EXPECT_EQ(automatic.learner.weights_fragment_bytes, 0);
  EXPECT_EQ(automatic.learner.weights_resend_copies, 0);
  EXPECT_EQ(ToToml(automatic).find("weights_fragment_bytes"), std::string::npos);
  EXPECT_EQ(ToToml(automatic).find("weights_resend_copies"), std::string::npos);
  const RunConfig asked =
      ResolvedWithLearner("weights_fragment_bytes = \"auto\"\nweights_resend_copies = \"auto\"\n");
  EXPECT_EQ(ConfigHash(asked), ConfigHash(automatic));
  const RunConfig set =
      ResolvedWithLearner("weights_fragment_bytes = 8000\nweights_resend_copies = 4\n");
  const RunConfig back = ParseRunConfig(ToToml(set), "config.toml");
  EXPECT_EQ(back.learner.weights_fragment_bytes, 8000);
  EXPECT_EQ(back.learner.weights_resend_copies, 4);
  for (const char* wrong : {"weights_fragment_bytes = 100\n", "weights_fragment_bytes = 60001\n",
                            "weights_resend_copies = 11\n", "weights_fragment_bytes = -5\n"}) {
    try {
      ResolvedWithLearner(wrong);
      ADD_FAILURE() << "taken: " << wrong;
    } catch (const Error& e) {
      const std::string key = std::string(wrong).substr(0, std::string(wrong).find(' '));
      EXPECT_NE(std::string(e.what()).find("'learner." + key + "'"), std::string::npos) << e.what();
    }
  }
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

namespace cher::config {
namespace {

std::vector<std::string> LinesOf(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// A journal carries the hash of its run's config as ToToml wrote it then; a newer build must
// write the parsed file back with every line it had, unchanged and in order, or that run's
// journal no longer replays. Keys a later build added are the one allowed difference (a run
// from before the key existed cannot replay its journal: its hash covered fewer lines).
TEST(RunConfigTest, EveryCommittedRunsConfigWritesBackEveryLineItHad) {
  int checked = 0;
  int identical = 0;
  for (const auto& entry :
       std::filesystem::recursive_directory_iterator(CHER_SOURCE_DIR "/results")) {
    if (entry.path().filename() != "config.toml") continue;
    std::ifstream in(entry.path());
    std::stringstream text;
    text << in.rdbuf();
    const std::string rewritten = ToToml(ParseRunConfig(text.str(), entry.path().string()));
    const auto before = LinesOf(text.str());
    const auto after = LinesOf(rewritten);
    size_t next = 0;
    for (const auto& line : after) {
      if (next < before.size() && line == before[next]) ++next;
    }
    EXPECT_EQ(next, before.size()) << entry.path() << ": line " << next + 1 << " ("
                                   << (next < before.size() ? before[next] : "") << ") is lost";
    if (rewritten == text.str()) ++identical;
    ++checked;
  }
  EXPECT_GT(checked, 30);
  // the runs written since every key of today's config existed come back byte for byte
  EXPECT_GE(identical, 13);
}

}  // namespace
}  // namespace cher::config
