#include "common/envs/mujoco/mujoco_sim.h"

#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>

#include "common/util/check.h"

namespace cher::envs::internal {
namespace {

// Where a MuJoCo error on this thread jumps to; null outside CallCatchingMujocoErrors.
thread_local std::jmp_buf* t_error_jump = nullptr;
thread_local char t_error_text[1024] = {};
thread_local char t_warning_text[1024] = {};
thread_local int64_t t_warning_count = 0;

// MuJoCo would print and exit; we return to the guarded call instead. An error outside any guard
// is a bug in cher: it is reported and aborts, as MuJoCo itself would have.
void HandleMujocoError(const char* message) {
  std::snprintf(t_error_text, sizeof t_error_text, "%s", message);
  if (t_error_jump != nullptr) std::longjmp(*t_error_jump, 1);
  std::fprintf(stderr, "cher: MuJoCo error outside a guarded call: %s\n", message);
  std::abort();
}

// MuJoCo prints warnings to stdout; we keep the text and count them instead.
void HandleMujocoWarning(const char* message) {
  std::snprintf(t_warning_text, sizeof t_warning_text, "%s", message);
  ++t_warning_count;
}

void InstallHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = &HandleMujocoError;
    mju_user_warning = &HandleMujocoWarning;
  });
}

struct LoadCall {
  const mjVFS* vfs = nullptr;
  char* error = nullptr;
  int error_size = 0;
  mjModel* model = nullptr;
  mjData* data = nullptr;
};

void LoadAndMakeData(void* arg) {
  auto* call = static_cast<LoadCall*>(arg);
  call->model = mj_loadXML("model.xml", call->vfs, call->error, call->error_size);
  if (call->model != nullptr) call->data = mj_makeData(call->model);
}

struct SimCall {
  const mjModel* model = nullptr;
  mjData* data = nullptr;
  int steps = 0;
  bool contact_forces = false;
};

void StepN(void* arg) {
  auto* call = static_cast<SimCall*>(arg);
  for (int i = 0; i < call->steps; ++i) mj_step(call->model, call->data);
  if (call->contact_forces) mj_rnePostConstraint(call->model, call->data);
}

void ForwardOnce(void* arg) {
  auto* call = static_cast<SimCall*>(arg);
  mj_forward(call->model, call->data);
}

}  // namespace

bool CallCatchingMujocoErrors(void (*fn)(void*), void* arg, std::string* message) {
  InstallHandlers();
  std::jmp_buf jump;
  std::jmp_buf* const previous = t_error_jump;
  t_error_jump = &jump;
  if (setjmp(jump) != 0) {
    t_error_jump = previous;
    if (message != nullptr) *message = t_error_text;
    return false;
  }
  fn(arg);
  t_error_jump = previous;
  return true;
}

int64_t MujocoWarningCount() { return t_warning_count; }

MujocoSim::MujocoSim(const std::string& xml, const std::string& name) : name_(name) {
  InstallHandlers();
  // the model is compiled from memory: one file in a virtual file system (large, so on the heap)
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  CHER_DEMAND(mj_makeEmptyFileVFS(vfs.get(), "model.xml", static_cast<int>(xml.size())) == 0);
  const int index = mj_findFileVFS(vfs.get(), "model.xml");
  CHER_DEMAND(index >= 0);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());

  char error[1024] = {};
  LoadCall call{vfs.get(), error, static_cast<int>(sizeof error), nullptr, nullptr};
  std::string mujoco_error;
  const bool ok = CallCatchingMujocoErrors(&LoadAndMakeData, &call, &mujoco_error);
  mj_deleteVFS(vfs.get());
  if (!ok || call.model == nullptr || call.data == nullptr) {
    if (call.data != nullptr) mj_deleteData(call.data);
    if (call.model != nullptr) mj_deleteModel(call.model);
    CHER_THROW_UNLESS(false, "MuJoCo could not load model '", name,
                      "': ", ok ? std::string(error) : mujoco_error);
  }
  model_ = call.model;
  data_ = call.data;
}

MujocoSim::~MujocoSim() {
  if (data_ != nullptr) mj_deleteData(data_);
  if (model_ != nullptr) mj_deleteModel(model_);
}

void MujocoSim::ResetData() { mj_resetData(model_, data_); }

const char* MujocoSim::Forward() {
  SimCall call{model_, data_, 0, false};
  return CheckAfter(CallCatchingMujocoErrors(&ForwardOnce, &call, &last_message_));
}

const char* MujocoSim::Step(int n, bool contact_forces) {
  SimCall call{model_, data_, n, contact_forces};
  return CheckAfter(CallCatchingMujocoErrors(&StepN, &call, &last_message_));
}

const char* MujocoSim::CheckAfter(bool call_ok) {
  const char* fault = nullptr;
  if (!call_ok) {
    fault = "simulator_error";
  } else if (data_->warning[mjWARN_BADQPOS].number > 0 ||
             data_->warning[mjWARN_BADQVEL].number > 0 ||
             data_->warning[mjWARN_BADQACC].number > 0) {
    // MuJoCo found a bad number and reset the data itself; the counters say so until our reset
    fault = "simulator_reset";
    last_message_ = t_warning_text;
  } else {
    for (int i = 0; i < model_->nq && fault == nullptr; ++i) {
      if (!std::isfinite(data_->qpos[i])) fault = "simulator_nan";
    }
    for (int i = 0; i < model_->nv && fault == nullptr; ++i) {
      if (!std::isfinite(data_->qvel[i])) fault = "simulator_nan";
    }
  }
  // other warnings (full contact or constraint buffers) keep the state usable: count, say once
  int other = 0;
  for (int k : {mjWARN_INERTIA, mjWARN_CONTACTFULL, mjWARN_CNSTRFULL}) {
    other += data_->warning[k].number;
    data_->warning[k].number = 0;
  }
  if (other > 0) {
    if (warnings_ == 0) {
      std::fprintf(stderr, "cher: MuJoCo warning in '%s': %s\n", name_.c_str(), t_warning_text);
    }
    warnings_ += other;
  }
  if (fault != nullptr) {
    std::fprintf(stderr, "cher: simulator fault in '%s' (%s): %s\n", name_.c_str(), fault,
                 last_message_.c_str());
    ResetData();
  }
  return fault;
}

}  // namespace cher::envs::internal
