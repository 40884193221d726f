#include "common/config/learner_memory.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>
#include <vector>

#include "common/nn/conv.h"
#include "common/rl/manager_input.h"
#include "common/util/check.h"

namespace cher::config {
namespace {

constexpr double kFloat = sizeof(float);

// weights and biases of the dense layers input → hidden… → output
int64_t DenseParams(int64_t input, const std::vector<int>& hidden, int64_t output) {
  int64_t params = 0;
  for (const int width : hidden) {
    params += (input + 1) * width;
    input = width;
  }
  return params + (input + 1) * output;
}

// floats of one network: its parameters, its workspaces per batch column, and those of a size
// the batch leaves alone
struct NetSize {
  int64_t params = 0;
  int64_t column = 0;
  int64_t fixed = 0;
};

// an image encoder (nn::ConvStack): parameters, output features, per column its zero-padded
// input and output per layer and the backward pass's delta and input grad, and the patch
// gradients of a block of images and a layer's packed weights
NetSize Encoder(const nn::ConvShape& shape, int64_t* features) {
  NetSize size;
  nn::ImageShape in = shape.image;
  int64_t max_cols = 0, max_packed = 0;
  int64_t max_image = in.size();
  for (const nn::ConvLayerShape& layer : shape.layers) {
    const bool same = shape.padding == nn::Padding::kSame;
    // the output side and the padded input's, as ConvStack makes them
    auto side = [&](int length) {
      return same ? (length + layer.stride - 1) / layer.stride
                  : (length - layer.kernel) / layer.stride + 1;
    };
    auto padded = [&](int length, int out) {
      const int reach = (out - 1) * layer.stride + layer.kernel;
      const int low = same ? std::max(reach - length, 0) / 2 : 0;
      return std::max(low + length, reach);
    };
    const nn::ImageShape out{side(in.height), side(in.width), layer.filters};
    const int64_t patch = int64_t{layer.kernel} * layer.kernel * in.channels;
    const int64_t cols = patch * out.height * out.width;
    size.params += layer.filters * (patch + 1);
    size.column +=
        int64_t{padded(in.height, out.height)} * padded(in.width, out.width) * in.channels +
        out.size();
    const int64_t block = std::max<int64_t>(nn::ConvStack::kPatchGradsBlockFloats / cols, 1);
    max_cols = std::max(max_cols, block * cols);
    max_packed = std::max(max_packed,
                          nn::internal::PackedPanelsSize(static_cast<int>(patch), layer.filters));
    max_image = std::max(max_image, out.size());
    in = out;
  }
  size.column += 2 * max_image;
  size.fixed = max_cols + max_packed;
  *features = in.size();
  return size;
}

// an nn::Mlp: per column the first dense layer's input, each hidden output and delta, the
// output's delta, value and tanh, the input gradient (and with an encoder its own workspaces)
NetSize Net(int64_t input, const std::vector<int>& hidden, int64_t output,
            const std::optional<nn::ConvShape>& conv) {
  NetSize size;
  int64_t dense_input = input;
  if (conv) {
    int64_t features = 0;
    size = Encoder(*conv, &features);
    dense_input = input - conv->image.size() + features;
    size.column += dense_input + features;  // dL/d(dense input), dL/d(features)
  }
  const int64_t widths = std::accumulate(hidden.begin(), hidden.end(), int64_t{0});
  size.params += DenseParams(dense_input, hidden, output);
  size.column += dense_input + 2 * widths + 3 * output + input;
  return size;
}

// one rl::Td3 level, in floats
struct LevelSize {
  double held = 0;    // every network's copies and the optimizers' moments
  double saved = 0;   // what a checkpoint writes: parameters and moments
  double column = 0;  // workspaces per batch column
};

LevelSize Level(int64_t state, int64_t action, const std::vector<int>& hidden,
                const std::optional<nn::ConvShape>& conv) {
  const NetSize actor = Net(state, hidden, action, conv);
  const NetSize critic = Net(state + action, hidden, 1, conv);
  // two actors and four critics (the targets too), each params, grads and packed weights both
  // ways; Adam's m and v for the actor and the two critics
  const double nets = 2.0 * actor.params + 4.0 * critic.params;
  const double trained = 1.0 * actor.params + 2.0 * critic.params;
  LevelSize size;
  size.held = 4 * nets + 2 * trained + 2.0 * actor.fixed + 4.0 * critic.fixed;
  size.saved = nets + 2 * trained;
  // the networks' workspaces, and Td3's next action, critic inputs, targets and loss gradients
  size.column = 2.0 * actor.column + 4.0 * critic.column + 2 * state + 4 * action + 4;
  return size;
}

std::string Gib(double bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f", bytes / (1 << 30));
  return text;
}

std::string HiddenText(const std::vector<int>& hidden) {
  std::string text = "[";
  for (size_t i = 0; i < hidden.size(); ++i) text += (i ? ", " : "") + std::to_string(hidden[i]);
  return text + "]";
}

// the memory a cgroup v2 allows this process (memory.max), if it says a number
std::optional<int64_t> CgroupLimit() {
  std::ifstream groups("/proc/self/cgroup");
  std::string line;
  while (std::getline(groups, line)) {
    if (line.rfind("0::", 0) != 0) continue;
    std::ifstream max("/sys/fs/cgroup" + line.substr(3) + "/memory.max");
    int64_t bytes = 0;
    if (max >> bytes) return bytes;  // "max" reads as no number
  }
  return std::nullopt;
}

}  // namespace

std::string LearnerMemory::dominant_key() const {
  const double worker_part = worker_networks, manager_part = networks - worker_networks;
  const std::pair<double, const char*> parts[] = {
      {replay + checkpoint_replay, "algo.buffer_transitions"},
      {batches, "algo.batch_size"},
      {worker_part, "algo.worker.hidden"},
      {manager_part, "algo.manager.hidden"},
      {ingest, "learner.credit_steps"},
  };
  return std::max_element(std::begin(parts), std::end(parts))->second;
}

double LearnerMemory::dominant_bytes() const {
  const std::string key = dominant_key();
  // the networks' share of the checkpoint goes with the networks
  const double per_network = networks > 0 ? (checkpoint - checkpoint_replay) / networks : 0;
  if (key == "algo.buffer_transitions") return replay + checkpoint_replay;
  if (key == "algo.batch_size") return batches;
  if (key == "algo.worker.hidden") return worker_networks * (1 + per_network);
  if (key == "algo.manager.hidden") return (networks - worker_networks) * (1 + per_network);
  return ingest;
}

LearnerMemory EstimateLearnerMemory(const RunConfig& config) {
  const rl::TaskSpec task = TaskOf(config);
  const rl::RlConfig& a = config.algo;
  const rl::TaskShape& s = task.shape;
  const double obs = s.obs_dim, context = s.context_dim, goal = s.goal_dim, action = s.action_dim;
  const double image = static_cast<double>(task.image.size());
  const double batch = a.batch_size;
  LearnerMemory m;

  // the replay, as HierarchicalReplay's constructor sizes it
  const int64_t periods = a.buffer_transitions / a.meta_period;
  const double rows = static_cast<double>(periods) * a.meta_period;
  m.replay = rows * (kFloat * (2 * obs + 2 * context + goal + action + 2) + 3) +
             static_cast<double>(periods) * (sizeof(int) + 2 * image);

  // the worker (or flat) level, its batch and the core's worker-side workspaces
  const double worker_state = obs + (a.hierarchical() ? goal : context);
  const LevelSize worker =
      Level(static_cast<int64_t>(worker_state), s.action_dim, a.worker.hidden, std::nullopt);
  double held = worker.held, saved = worker.saved;
  double columns = batch * (worker.column + 2 * worker_state + action + 2);
  m.worker_networks = kFloat * worker.held;
  if (a.hierarchical()) {
    const int64_t manager_state = rl::ManagerStateDim(task);
    const LevelSize manager =
        Level(manager_state, s.goal_dim, a.manager.hidden, rl::ManagerConv(task));
    held += manager.held;
    saved += manager.saved;
    // HAC's critic batch adds a penalty transition per missed subgoal test: up to twice the batch
    const bool hac = a.algo == rl::Algo::kHac;
    const double manager_columns = batch * (hac ? 2 : 1);
    // two manager batches (actor's, critic's): states, goal, rewards, the worker step's
    // observations and action, two frames as floats, and HIRO's whole periods
    double sampled = 2 * (obs + context) + goal + 2 + 3 * obs + action + 2 * image;
    if (a.algo == rl::Algo::kHiro) sampled += a.meta_period * (obs + action);
    columns += 2 * batch * sampled;
    if (hac) columns += manager_columns * (2 * (obs + context) + goal + 2);
    // the core's goal, worker input, critic input and gradients, and the manager inputs
    columns += batch * (2 * goal + 2 * worker_state + 2 * action + 2 * manager_state);
    columns += manager_columns * manager.column;
  }
  m.networks = kFloat * held;
  m.batches = kFloat * columns;

  // the checkpoint's copies of the core's bytes
  m.checkpoint_replay = config.learner.checkpoint_replay ? kCheckpointCopies * m.replay : 0;
  m.checkpoint = m.checkpoint_replay + kCheckpointCopies * kFloat * saved;

  // chunks in flight
  const int64_t chunk = config.actor.chunk_steps;
  const int64_t per_actor = (config.learner.credit_steps + 2 * chunk - 1) / chunk;
  const double chunks = static_cast<double>(
      std::min<int64_t>(config.learner.ingest_queue, per_actor * config.run.actors));
  const double info = static_cast<double>(config.task.info_names.size());
  const double step_bytes = kFloat * (2 * obs + 2 * context + goal + action + 1 + info) +
                            sizeof(int32_t) + sizeof(int64_t) + 4 + 2 * image;
  m.ingest = chunks * static_cast<double>(chunk) * step_bytes;
  m.process = kLearnerProcessBytes;
  return m;
}

int64_t MachineMemoryBytes() {
  int64_t total = std::numeric_limits<int64_t>::max();
  std::ifstream meminfo("/proc/meminfo");
  std::string name;
  int64_t kib = 0;
  while (meminfo >> name >> kib) {
    if (name == "MemTotal:") {
      total = kib * 1024;
      break;
    }
    meminfo.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
  }
  if (total == std::numeric_limits<int64_t>::max()) {
    const long pages = ::sysconf(_SC_PHYS_PAGES);
    const long page = ::sysconf(_SC_PAGESIZE);
    if (pages > 0 && page > 0) total = int64_t{pages} * page;
  }
  if (const std::optional<int64_t> cgroup = CgroupLimit()) total = std::min(total, *cgroup);
  return total;
}

void CheckLearnerMemory(const RunConfig& config, int64_t limit_bytes, const std::string& source) {
  const LearnerMemory m = EstimateLearnerMemory(config);
  if (m.total() <= static_cast<double>(limit_bytes)) return;
  const std::string key = m.dominant_key();
  std::string value;
  if (key == "algo.buffer_transitions") value = std::to_string(config.algo.buffer_transitions);
  if (key == "algo.batch_size") value = std::to_string(config.algo.batch_size);
  if (key == "algo.worker.hidden") value = HiddenText(config.algo.worker.hidden);
  if (key == "algo.manager.hidden") value = HiddenText(config.algo.manager.hidden);
  if (key == "learner.credit_steps") value = std::to_string(config.learner.credit_steps);
  CHER_THROW_UNLESS(false, source, ": the learner would need about ", Gib(m.total()),
                    " GiB of memory, more than the ", Gib(static_cast<double>(limit_bytes)),
                    " GiB this machine has (MemTotal, or the cgroup's memory.max); '", key,
                    "' = ", value, " takes ", Gib(m.dominant_bytes()), " GiB of it (replay ",
                    Gib(m.replay), ", checkpoint copies ", Gib(m.checkpoint), ", networks ",
                    Gib(m.networks), ", batches ", Gib(m.batches), ", chunks in flight ",
                    Gib(m.ingest), " GiB): lower it");
}

}  // namespace cher::config
