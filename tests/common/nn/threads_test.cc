// Tests common/util/thread_pool.cc and the nn products split across it (common/nn/kernels.cc):
// every part runs once, and every result is bit-identical to one thread's.
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "common/nn/adam.h"
#include "common/nn/mlp.h"
#include "common/nn/pipeline.h"
#include "common/nn/threads.h"
#include "common/util/check.h"
#include "common/util/rng.h"
#include "common/util/thread_pool.h"

namespace cher::nn {
namespace {

TEST(ThreadPoolTest, EveryPartRunsOnceInEveryCall) {
  ThreadPool pool(3);
  ASSERT_EQ(pool.threads(), 3);
  std::vector<std::atomic<int>> runs(3);
  // calls of changing width back to back: a worker still reading one call's fields while the
  // next is written would run a part twice or miss one
  for (int call = 0; call < 600; ++call) {
    const int parts = 1 + call % 3;
    for (auto& r : runs) r.store(0);
    auto part = [&](int t) { runs[t].fetch_add(1); };
    pool.Run(parts, part);
    for (int t = 0; t < 3; ++t) ASSERT_EQ(runs[t].load(), t < parts ? 1 : 0) << "call " << call;
  }
}

TEST(ThreadPoolTest, ACallFromASecondThreadRunsAloneAndCompletely) {
  ThreadPool pool(2);
  std::atomic<int> total{0};
  auto many = [&] {
    for (int i = 0; i < 2000; ++i) {
      auto part = [&](int) { total.fetch_add(1); };
      pool.Run(2, part);
    }
  };
  std::thread other(many);
  many();
  other.join();
  EXPECT_EQ(total.load(), 2 * 2000 * 2);
}

// Caps this process's address space just above what it uses, so a new thread's stack cannot be
// mapped (a thread-count limit would not hold: CI runs as root), starts a pool of 2 and exits 0
// when that fails with the error a learner's start would print.
[[noreturn]] void StartAPoolWithNoRoomForAThread() {
  long pages = 0;
  std::FILE* statm = std::fopen("/proc/self/statm", "r");
  if (statm == nullptr || std::fscanf(statm, "%ld", &pages) != 1) std::_Exit(3);
  std::fclose(statm);
  const rlim_t used = static_cast<rlim_t>(pages) * static_cast<rlim_t>(sysconf(_SC_PAGESIZE));
  rlimit cap;
  cap.rlim_cur = cap.rlim_max = used + (rlim_t{2} << 20);
  if (setrlimit(RLIMIT_AS, &cap) != 0) std::_Exit(4);
  try {
    ThreadPool pool(2);
  } catch (const Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    std::_Exit(std::strstr(e.what(), "cannot start learner thread 2 of 2: ") != nullptr ? 0 : 2);
  }
  std::_Exit(1);  // the pool started: the cap did not hold, or no error was raised
}

TEST(ThreadPoolTest, AThreadThatCannotBeCreatedIsAClearError) {
  // the child re-runs this test alone: forked from a process whose earlier tests ended threads,
  // it could start the pool on a thread stack the C library kept, and the cap would not hold
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(StartAPoolWithNoRoomForAThread(), ::testing::ExitedWithCode(0),
              "cannot start learner thread 2 of 2");
}

TEST(ThreadPoolTest, AvailableCpusIsTheAffinityMask) {
  EXPECT_GE(AvailableCpus(), 1);
  EXPECT_LE(AvailableCpus(), static_cast<int>(std::thread::hardware_concurrency()));
}

MlpShape Critic(int in, std::vector<int> hidden) {
  MlpShape shape;
  shape.input_dim = in;
  shape.hidden = std::move(hidden);
  shape.output_dim = 1;
  return shape;
}

// The outputs, input gradients and parameters after `steps` Adam steps of an Mlp at `threads`,
// and those of a Polyak-averaged copy of it (Adam and Polyak split across the threads too).
std::vector<float> TrainedBits(const MlpShape& shape, int batch, int threads, int steps) {
  SetThreads(threads);
  Rng rng(21);
  Mlp net(shape);
  net.Initialize(rng);
  Mlp target = net;
  Adam adam(net.num_params());
  std::vector<float> bits;
  for (int s = 0; s < steps; ++s) {
    Matrix x(shape.input_dim, batch);
    for (int64_t i = 0; i < x.size(); ++i) x.data()[i] = static_cast<float>(rng.Uniform(-2, 2));
    const Matrix y = net.Forward(x);
    net.ZeroGrad();
    const Matrix dx = net.Backward(y.array() - 1.0f, kParamGrads | kInputGrads);
    adam.Step(net.grads(), net.params());
    PolyakUpdate(net, 0.3f, &target);
    bits.insert(bits.end(), y.data(), y.data() + y.size());
    bits.insert(bits.end(), dx.data(), dx.data() + dx.size());
  }
  bits.insert(bits.end(), net.params().data(), net.params().data() + net.params().size());
  bits.insert(bits.end(), target.params().data(), target.params().data() + target.params().size());
  SetThreads(1);
  return bits;
}

TEST(NnThreadsTest, ProductsAreBitIdenticalAtOneTwoAndThreeThreads) {
  // the TD3 width, and widths whose row blocks split unevenly (300 = 9 blocks of 32 + 12); both
  // have more parameters than an elementwise pass splits at (43 283 = an uneven third), so
  // Adam and Polyak split too
  for (const MlpShape& shape : {Critic(60, {256, 256}), Critic(45, {300, 97})}) {
    const std::vector<float> one = TrainedBits(shape, 128, 1, 5);
    for (int threads : {2, 3}) {
      const std::vector<float> many = TrainedBits(shape, 128, threads, 5);
      ASSERT_EQ(many.size(), one.size());
      EXPECT_EQ(std::memcmp(many.data(), one.data(), one.size() * sizeof(float)), 0)
          << threads << " threads, first hidden width " << shape.hidden[0];
    }
  }
}

TEST(NnThreadsTest, SideBySideTasksRunOnceEachWithTheirProductsUnsplit) {
  for (int threads : {1, 2, 3}) {
    SetThreads(threads);
    // a task's products, split or not, give the same bits; the task's net is its own
    const MlpShape shape = Critic(45, {300, 97});
    Rng rng(5);
    Mlp nets[2] = {Mlp(shape), Mlp(shape)};
    for (Mlp& net : nets) net.Initialize(rng);
    const Matrix x = Matrix::Constant(45, 128, 0.25f);
    std::atomic<int> runs[2] = {0, 0};
    Matrix out[2];
    auto task = [&](int t) {
      runs[t].fetch_add(1);
      out[t] = nets[t].Forward(x);
    };
    RunSideBySide(2, task);
    EXPECT_EQ(runs[0].load(), 1) << threads << " threads";
    EXPECT_EQ(runs[1].load(), 1) << threads << " threads";
    SetThreads(1);
    for (int t = 0; t < 2; ++t) {
      const Matrix alone = nets[t].Forward(x);
      EXPECT_EQ(std::memcmp(alone.data(), out[t].data(), alone.size() * sizeof(float)), 0)
          << "task " << t << " at " << threads << " threads";
    }
  }
}

TEST(NnThreadsTest, ASideBySideTasksExceptionReachesTheCallerAfterEveryTaskEnded) {
  for (int threads : {1, 2}) {
    SetThreads(threads);
    std::atomic<int> finished{0};
    auto task = [&](int t) {
      if (t == 1) throw Error("task 1 failed");
      finished.fetch_add(1);
    };
    try {
      RunSideBySide(2, task);
      ADD_FAILURE() << "no exception at " << threads << " threads";
    } catch (const Error& e) {
      EXPECT_STREQ(e.what(), "task 1 failed");
    }
    EXPECT_EQ(finished.load(), 1) << threads << " threads";
  }
  SetThreads(1);
}

// A pipeline of three stages (the actor step's: tasks 0, 1, 0) over `pieces`, each piece
// checking that it runs once, in order, after the piece it needs; `throw_at` makes stage 1
// throw at that piece. Returns the pieces each stage ran (also in *ran_out, when it throws).
std::vector<int> RunCheckedPipeline(int pieces, const int (&tasks)[3], int throw_at = -1,
                                    std::vector<int>* ran_out = nullptr) {
  std::atomic<int> ran[3] = {0, 0, 0};
  std::atomic<int> faults{0};
  auto piece = [&](int s, int p) {
    if (ran[s].load() != p) faults.fetch_add(1);               // its own stage's pieces in order
    if (s > 0 && ran[s - 1].load() <= p) faults.fetch_add(1);  // the stage before it is ahead
    if (s == 1 && p == throw_at) CHER_THROW_UNLESS(false, "stage 1 failed at piece ", p);
    ran[s].store(p + 1);
  };
  auto s0 = [&](int p) { piece(0, p); };
  auto s1 = [&](int p) { piece(1, p); };
  auto s2 = [&](int p) { piece(2, p); };
  const PipelineStage stages[] = {Stage(tasks[0], s0), Stage(tasks[1], s1), Stage(tasks[2], s2)};
  const auto counts = [&] { return std::vector<int>{ran[0].load(), ran[1].load(), ran[2].load()}; };
  try {
    RunPipeline(stages, pieces);
  } catch (...) {
    if (ran_out != nullptr) *ran_out = counts();
    throw;
  }
  EXPECT_EQ(faults.load(), 0);
  return counts();
}

TEST(NnThreadsTest, PipelineStagesRunEachPieceOnceInOrderAfterThePieceTheyNeed) {
  const std::vector<int> all(3, 5);
  for (const int threads : {1, 2, 3}) {
    SetThreads(threads);
    for (int round = 0; round < 300; ++round) {
      ASSERT_EQ(RunCheckedPipeline(5, {0, 1, 0}), all) << threads << " threads";
      // the first stage meant for the second task: the first, run alone before it (one
      // thread), must take it over to go on
      ASSERT_EQ(RunCheckedPipeline(5, {1, 0, 0}), all) << threads << " threads";
    }
  }
  // inside a side-by-side task the pool is busy: each pipeline runs whole on its thread
  SetThreads(2);
  std::vector<int> ran[2];
  auto task = [&](int t) { ran[t] = RunCheckedPipeline(4, {0, 1, 0}); };
  RunSideBySide(2, task);
  SetThreads(1);
  EXPECT_EQ(ran[0], std::vector<int>(3, 4));
  EXPECT_EQ(ran[1], std::vector<int>(3, 4));
}

TEST(NnThreadsTest, PipelineStagesWaitForTheStageTheyName) {
  // Td3's critic step: stage 1 needs nothing, stages 2 and 3 wait for stage 0, stage 4 for
  // stage 1
  for (const int threads : {1, 2}) {
    SetThreads(threads);
    for (int round = 0; round < 300; ++round) {
      std::atomic<int> ran[5] = {0, 0, 0, 0, 0};
      std::atomic<int> faults{0};
      const int after[5] = {kAfterNothing, kAfterNothing, 0, 0, 1};
      auto piece = [&](int s, int p) {
        if (ran[s].load() != p) faults.fetch_add(1);
        if (after[s] >= 0 && ran[after[s]].load() <= p) faults.fetch_add(1);
        ran[s].store(p + 1);
      };
      auto s0 = [&](int p) { piece(0, p); };
      auto s1 = [&](int p) { piece(1, p); };
      auto s2 = [&](int p) { piece(2, p); };
      auto s3 = [&](int p) { piece(3, p); };
      auto s4 = [&](int p) { piece(4, p); };
      const PipelineStage stages[] = {Stage(0, s0, after[0]), Stage(1, s1, after[1]),
                                      Stage(1, s2, after[2]), Stage(0, s3, after[3]),
                                      Stage(0, s4, after[4])};
      RunPipeline(stages, 3);
      ASSERT_EQ(faults.load(), 0) << threads << " threads, round " << round;
      for (const auto& r : ran) ASSERT_EQ(r.load(), 3);
    }
  }
  SetThreads(1);
  auto nothing = [](int) {};
  const PipelineStage ahead[] = {Stage(0, nothing, 1), Stage(0, nothing)};
  EXPECT_THROW(RunPipeline(ahead, 2), Error);
  const PipelineStage itself[] = {Stage(0, nothing), Stage(0, nothing, 1)};
  EXPECT_THROW(RunPipeline(itself, 2), Error);
}

TEST(NnThreadsTest, APipelineStagesExceptionStopsTheStagesAfterItAndReachesTheCaller) {
  for (const int threads : {1, 2}) {
    SetThreads(threads);
    std::vector<int> ran;
    try {
      RunCheckedPipeline(6, {0, 1, 0}, /*throw_at=*/2, &ran);
      ADD_FAILURE() << "expected the stage's error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("stage 1 failed at piece 2"), std::string::npos)
          << e.what();
    }
    // stage 1 ended at piece 2, so stage 2 ran no piece past it (stage 0 may have run on)
    ASSERT_EQ(ran.size(), 3u);
    EXPECT_EQ(ran[1], 2) << threads << " threads";
    EXPECT_LE(ran[2], 2) << threads << " threads";
  }
  SetThreads(1);
  auto nothing = [](int) {};
  const std::vector<PipelineStage> nine(9, Stage(0, nothing));
  EXPECT_THROW(RunPipeline(nine, 2), Error);
  const PipelineStage stray[] = {Stage(kMaxSideBySideTasks, nothing)};
  EXPECT_THROW(RunPipeline(stray, 2), Error);
}

double CpuSeconds(clockid_t clock) {
  timespec t{};
  clock_gettime(clock, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

TEST(NnThreadsTest, InsideAScopedOneThreadEveryCallRunsOnTheCallerAlone) {
  const MlpShape shape = Critic(60, {256, 256});
  const std::vector<float> one = TrainedBits(shape, 128, 1, 40);
  SetThreads(2);
  const std::thread::id caller = std::this_thread::get_id();
  std::vector<float> scoped;
  double others_s = 0;  // CPU time of this process's threads but the caller
  {
    ScopedOneThread outer;
    {
      ScopedOneThread inner;  // scopes nest: leaving this one keeps the outer's
    }
    // side-by-side tasks and pipeline stages all on the caller
    for (int round = 0; round < 50; ++round) {
      std::thread::id ran_on[2];
      auto task = [&](int t) { ran_on[t] = std::this_thread::get_id(); };
      RunSideBySide(2, task);
      ASSERT_EQ(ran_on[0], caller);
      ASSERT_EQ(ran_on[1], caller);
      std::thread::id staged_on[2];
      auto first = [&](int) { staged_on[0] = std::this_thread::get_id(); };
      auto second = [&](int) { staged_on[1] = std::this_thread::get_id(); };
      const PipelineStage stages[] = {Stage(0, first), Stage(1, second)};
      RunPipeline(stages, 2);
      ASSERT_EQ(staged_on[0], caller);
      ASSERT_EQ(staged_on[1], caller);
    }
    // products, Adam and Polyak unsplit, the pool's thread asleep (its spin after the last call
    // is over long before 20 ms), and the bits of one thread
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const double process0 = CpuSeconds(CLOCK_PROCESS_CPUTIME_ID);
    const double caller0 = CpuSeconds(CLOCK_THREAD_CPUTIME_ID);
    scoped = TrainedBits(shape, 128, 2, 40);  // keeps the pool of 2, then ends it
    others_s = (CpuSeconds(CLOCK_PROCESS_CPUTIME_ID) - process0) -
               (CpuSeconds(CLOCK_THREAD_CPUTIME_ID) - caller0);
  }
  ASSERT_EQ(scoped.size(), one.size());
  EXPECT_EQ(std::memcmp(scoped.data(), one.data(), one.size() * sizeof(float)), 0);
  // split, the pool's thread would take about half of ≈ 40 ms of products
  EXPECT_LT(others_s, 3e-3) << "the pool's thread worked inside the scope";
}

TEST(NnThreadsTest, ThreadCountsBelowOneAreRefused) {
  EXPECT_THROW(SetThreads(0), Error);
  EXPECT_THROW(SetThreads(-2), Error);
  EXPECT_EQ(Threads(), 1);
  SetThreads(2);
  EXPECT_EQ(Threads(), 2);
  SetThreads(1);
  EXPECT_EQ(Threads(), 1);
}

}  // namespace
}  // namespace cher::nn
