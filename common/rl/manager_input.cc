#include "common/rl/manager_input.h"

#include <algorithm>

#include "common/rl/learner_core.h"

namespace cher::rl {

nn::ConvShape ManagerConvShape(const nn::ImageShape& image) {
  nn::ConvShape conv;
  conv.image = image;
  conv.layers.assign(3, nn::ConvLayerShape{.filters = 16, .kernel = 5, .stride = 2});
  conv.padding = nn::Padding::kSame;
  return conv;
}

std::optional<nn::ConvShape> ManagerConv(const TaskSpec& task) {
  if (task.image.size() == 0) return std::nullopt;
  return ManagerConvShape(task.image);
}

int ManagerStateDim(const TaskSpec& task) {
  return static_cast<int>(task.image.size()) + task.shape.obs_dim + task.shape.context_dim;
}

const nn::Matrix& ManagerInput(const TaskSpec& task, const nn::Matrix& state,
                               const nn::Matrix& image, nn::Matrix* workspace) {
  const auto frame = static_cast<int>(task.image.size());
  if (frame == 0 && task.manager_hidden_obs.empty()) return state;
  workspace->resize(frame + state.rows(), state.cols());
  if (frame > 0) workspace->topRows(frame) = image;
  workspace->bottomRows(state.rows()) = state;
  for (const int index : task.manager_hidden_obs) workspace->row(frame + index).setZero();
  return *workspace;
}

void ManagerInput(const TaskSpec& task, const uint8_t* image, const float* obs,
                  const float* context, float* out) {
  const auto frame = static_cast<int>(task.image.size());
  for (int j = 0; j < frame; ++j) out[j] = static_cast<float>(image[j]) * (1.0f / 255.0f);
  float* flat = out + frame;
  std::copy_n(obs, task.shape.obs_dim, flat);
  std::copy_n(context, task.shape.context_dim, flat + task.shape.obs_dim);
  for (const int index : task.manager_hidden_obs) flat[index] = 0.f;
}

}  // namespace cher::rl
