#pragma once
/// @file
/// What the manager's networks read on a task whose manager sees a frame (visual-ant-maze): the
/// frame first, as h-baselines feeds its conv model, then [obs; context] with the observation
/// values the manager is not shown (the ant's x, y) zeroed. Zeroing an input is the same network
/// as dropping it (its weights then never receive a gradient), and keeps the stored state whole
/// for HIRO's relabelling and the cooperative gradient, which read the real obs.

#include <optional>
#include <vector>

#include "common/nn/conv.h"
#include "common/nn/mlp.h"

namespace cher::rl {

struct TaskSpec;

/// h-baselines' conv model for a frame of `image` (tf_util.py create_conv, as configured for the
/// image tasks): 3 layers of 16 filters, 5 × 5, stride 2, `same` padding, ReLU.
nn::ConvShape ManagerConvShape(const nn::ImageShape& image);

/// The manager networks' encoder for `task`, or none when its manager sees no frame.
std::optional<nn::ConvShape> ManagerConv(const TaskSpec& task);

/// Values a manager network reads as its state: the frame (if any), obs and context.
int ManagerStateDim(const TaskSpec& task);

/// Builds the manager networks' input for a batch: `image` (image_bytes × B floats in [0, 1];
/// ignored without a frame) on top of `state` ([obs; context] × B) with the hidden obs rows
/// zeroed. Returns `state` itself when the task has neither a frame nor hidden obs (no copy),
/// else `*workspace`.
const nn::Matrix& ManagerInput(const TaskSpec& task, const nn::Matrix& state,
                               const nn::Matrix& image, nn::Matrix* workspace);

/// The same for one acting step: the frame as bytes (null without one), obs and context; writes
/// ManagerStateDim(task) values into `out`.
void ManagerInput(const TaskSpec& task, const uint8_t* image, const float* obs,
                  const float* context, float* out);

}  // namespace cher::rl
