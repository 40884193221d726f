// Tests that common/nn/mlp.cc and common/nn/adam.cc allocate nothing in their hot calls.
//
// This executable replaces malloc and its relatives (which operator new, Eigen and the standard
// library all end in) with counting wrappers around glibc's own allocator, so every heap
// allocation anywhere in the process is seen.
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/nn/adam.h"
#include "common/nn/mlp.h"
#include "common/nn/pipeline.h"
#include "common/nn/threads.h"
#include "common/util/rng.h"

extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t count, size_t size);
void* __libc_realloc(void* ptr, size_t size);
void* __libc_memalign(size_t alignment, size_t size);
void __libc_free(void* ptr);
}

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
void Count() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
}
}  // namespace

extern "C" {
void* malloc(size_t size) {
  Count();
  return __libc_malloc(size);
}
void* calloc(size_t count, size_t size) {
  Count();
  return __libc_calloc(count, size);
}
void* realloc(void* ptr, size_t size) {
  Count();
  return __libc_realloc(ptr, size);
}
void* memalign(size_t alignment, size_t size) {
  Count();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(size_t alignment, size_t size) {
  Count();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, size_t alignment, size_t size) {
  Count();
  *out = __libc_memalign(alignment, size);
  return *out ? 0 : ENOMEM;
}
void free(void* ptr) { __libc_free(ptr); }
}

namespace cher::nn {
namespace {

// Allocations made while `fn` runs.
template <typename Fn>
long AllocationsDuring(Fn fn) {
  g_allocations = 0;
  g_counting = true;
  fn();
  g_counting = false;
  return g_allocations.load();
}

Matrix Filled(int rows, int cols, Rng& rng) {
  Matrix m(rows, cols);
  for (int64_t i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.Uniform(-1, 1));
  return m;
}

TEST(NoAllocCounterTest, CounterSeesAllocations) {
  // proves the wrappers are in place, so a zero below means something
  const long seen = AllocationsDuring([] {
    auto* v = new std::vector<float>(1000);
    asm volatile("" : : "g"(v) : "memory");
    delete v;
    Eigen::MatrixXf big(300, 300);
    asm volatile("" : : "g"(big.data()) : "memory");
  });
  EXPECT_GE(seen, 2);
}

// at 1 thread, and split across 2 (the pool is created before counting starts)
class NoAllocTest : public testing::TestWithParam<int> {
 protected:
  void SetUp() override { SetThreads(GetParam()); }
  void TearDown() override { SetThreads(1); }
};

INSTANTIATE_TEST_SUITE_P(Threads, NoAllocTest, testing::Values(1, 2));

TEST_P(NoAllocTest, ForwardBackwardInferAdamPolyakAllocateNothingOnceSized) {
  Rng rng(1);
  // a critic, an actor, and a critic with the visual task's image encoder in front
  for (const char* kind : {"critic", "actor", "image critic"}) {
    const bool tanh_scaled = std::string(kind) == "actor";
    MlpShape shape;
    shape.input_dim = 38;
    if (std::string(kind) == "image critic") {
      shape.conv = ConvShape{{32, 32, 3}, {{16, 5, 2}, {16, 5, 2}, {16, 5, 2}}, Padding::kSame};
      shape.input_dim = 32 * 32 * 3 + 38;
    }
    const int in_dim = shape.input_dim;
    shape.output_dim = tanh_scaled ? 8 : 1;
    if (tanh_scaled) {
      shape.output = OutputActivation::kTanhScaled;
      shape.output_low.assign(8, -1.0f);
      shape.output_high.assign(8, 1.0f);
    }
    Mlp dut(shape), target(shape);
    dut.Initialize(rng);
    Adam adam(dut.num_params());
    const Matrix x128 = Filled(in_dim, 128, rng), g128 = Filled(shape.output_dim, 128, rng);
    const Matrix x256 = Filled(in_dim, 256, rng), g256 = Filled(shape.output_dim, 256, rng);
    std::vector<float> in(in_dim), out(shape.output_dim);
    dut.Infer(in, out);  // grows this thread's inference scratch once
    // size once at both batch sizes
    dut.Forward(x256);
    dut.Backward(g256, kParamGrads | kInputGrads);
    dut.Forward(x128);
    dut.Backward(g128, kParamGrads | kInputGrads);
    const long seen = AllocationsDuring([&] {
      for (int i = 0; i < 3; ++i) {
        dut.ZeroGrad();
        dut.Forward(x128);
        dut.Backward(g128, kParamGrads);
        dut.Backward(g128, kInputGrads);
        dut.Backward(g128, kParamGrads | kInputGrads);
        adam.Step(dut.grads(), dut.params());
        PolyakUpdate(dut, 5e-3f, &target);
        dut.Infer(in, out);
      }
      // alternating batch sizes already seen allocates nothing either
      dut.Forward(x256);
      dut.Backward(g256, kParamGrads | kInputGrads);
      dut.Forward(x128);
      dut.Backward(g128, kParamGrads | kInputGrads);
    });
    EXPECT_EQ(seen, 0) << kind;
  }
}

TEST_P(NoAllocTest, PiecesInAPipelineAllocateNothingOnceSized) {
  // Td3's actor step in small: one net's forward pieces beside another's, then the first's
  // backward pieces, as a pipeline; the kept panels are made on the first pieces
  Rng rng(2);
  MlpShape shape;
  shape.input_dim = 38;
  shape.output_dim = 8;
  Mlp actor(shape), critic(shape);
  actor.Initialize(rng);
  critic.Initialize(rng);
  const Matrix x = Filled(38, 128, rng), g = Filled(8, 128, rng);
  auto forward = [&](int p) { actor.ForwardColumns(x, 32 * p, 32); };
  auto other = [&](int p) { critic.ForwardColumns(x, 32 * p, 32); };
  auto backward = [&](int p) { actor.BackwardColumns(g, 32 * p, 32, kParamGrads | kInputGrads); };
  const PipelineStage stages[] = {Stage(0, forward), Stage(1, other), Stage(0, backward)};
  const auto step = [&] {
    actor.BeginForward(128);
    critic.BeginForward(128);
    actor.ZeroGrad();
    RunPipeline(stages, 4);
  };
  step();  // sizes the workspaces and makes the panels
  EXPECT_EQ(AllocationsDuring([&] {
              for (int i = 0; i < 3; ++i) step();
            }),
            0);
}

TEST_P(NoAllocTest, Bf16PassesAndPiecesAllocateNothingOnceSized) {
  // the bf16 panels are made by SetPrecision, the rest on the stack
  if (!Bf16Available()) GTEST_SKIP() << "this CPU or build has no bf16 products";
  Rng rng(3);
  MlpShape shape;
  shape.input_dim = 38;
  shape.output_dim = 1;
  Mlp dut(shape);
  dut.Initialize(rng);
  dut.SetPrecision(Precision::kBf16);
  const Matrix x = Filled(38, 128, rng), g = Filled(1, 128, rng);
  const auto passes = [&] {
    dut.ZeroGrad();
    dut.Forward(x);
    dut.Backward(g, kParamGrads | kInputGrads);
    dut.BeginForward(128);
    for (int p = 0; p < 4; ++p) dut.ForwardColumns(x, 32 * p, 32);
    for (int p = 0; p < 4; ++p) dut.BackwardColumns(g, 32 * p, 32, kParamGrads | kInputGrads);
  };
  passes();
  EXPECT_EQ(AllocationsDuring(passes), 0);
}

}  // namespace
}  // namespace cher::nn
