#include "common/nn/mlp.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "common/nn/kernels.h"
#include "common/util/check.h"

namespace cher::nn {
namespace {

using internal::Epilogue;

// Infer keeps its two hidden-activation buffers on the stack up to this width; wider networks use
// a per-thread buffer that grows once.
constexpr int kInferStackWidth = 4096;

// Distinct batch sizes whose exactly-sized results are kept (TD3 uses two or three).
constexpr size_t kSizedResults = 8;

// The matrix of `cache` with `cols` columns, made on first use; once the cache is full, the
// oldest is resized instead.
Matrix& SizedFor(std::vector<Matrix>& cache, int rows, int cols) {
  for (Matrix& m : cache) {
    if (m.cols() == cols) return m;
  }
  if (cache.size() < kSizedResults) {
    cache.emplace_back(rows, cols);
    return cache.back();
  }
  std::rotate(cache.begin(), cache.begin() + 1, cache.end());
  cache.back().resize(rows, cols);
  return cache.back();
}

}  // namespace

Mlp::Mlp(const MlpShape& shape) : shape_(shape) {
  CHER_THROW_UNLESS(shape.input_dim > 0, "Mlp input_dim must be positive, got ", shape.input_dim);
  CHER_THROW_UNLESS(shape.output_dim > 0, "Mlp output_dim must be positive, got ",
                    shape.output_dim);
  for (size_t i = 0; i < shape.hidden.size(); ++i) {
    CHER_THROW_UNLESS(shape.hidden[i] > 0, "Mlp hidden layer ", i,
                      " must have a positive width, got ", shape.hidden[i]);
  }
  if (shape.output == OutputActivation::kTanhScaled) {
    const size_t n = static_cast<size_t>(shape.output_dim);
    CHER_THROW_UNLESS(shape.output_low.size() == n && shape.output_high.size() == n,
                      "Mlp kTanhScaled output needs ", n, " lower and upper bounds, got ",
                      shape.output_low.size(), " and ", shape.output_high.size());
    out_scale_.resize(shape.output_dim);
    out_center_.resize(shape.output_dim);
    for (size_t i = 0; i < n; ++i) {
      const float lo = shape.output_low[i], hi = shape.output_high[i];
      CHER_THROW_UNLESS(std::isfinite(lo) && std::isfinite(hi) && lo < hi,
                        "Mlp output bounds must be finite with low < high; output ", i, " has [",
                        lo, ", ", hi, "]");
      out_scale_[i] = (hi - lo) / 2;
      out_center_[i] = (hi + lo) / 2;
    }
  } else {
    CHER_THROW_UNLESS(shape.output_low.empty() && shape.output_high.empty(),
                      "Mlp output bounds are for kTanhScaled only; a kLinear output got ",
                      shape.output_low.size(), " and ", shape.output_high.size(), " bounds");
  }

  // lay the layers out in one flat vector: the encoder's, then weights (out × in,
  // column-major) and biases
  int64_t offset = 0;
  int dense_input = shape.input_dim;
  if (shape.conv) {
    encoder_.emplace(*shape.conv);
    image_size_ = encoder_->input_size();
    CHER_THROW_UNLESS(image_size_ <= shape.input_dim, "Mlp input_dim (", shape.input_dim,
                      ") must hold its encoder's image (", image_size_, " values)");
    features_ = encoder_->output_size();
    feature_scale_ = 1.0f / static_cast<float>(features_);
    dense_input = static_cast<int>(features_ + (shape.input_dim - image_size_));
    offset = encoder_->num_params();
  }
  std::vector<int> widths = {dense_input};
  widths.insert(widths.end(), shape.hidden.begin(), shape.hidden.end());
  widths.push_back(shape.output_dim);
  for (size_t l = 0; l + 1 < widths.size(); ++l) {
    Layer layer;
    layer.in = widths[l];
    layer.out = widths[l + 1];
    layer.weight_offset = offset;
    layer.bias_offset = offset + static_cast<int64_t>(layer.in) * layer.out;
    offset = layer.bias_offset + layer.out;
    layers_.push_back(layer);
  }
  max_width_ = *std::max_element(widths.begin(), widths.end());
  for (Layer& layer : layers_) {
    layer.forward_panels = panels_size_;
    panels_size_ += internal::PackedPanelsSize(layer.out, layer.in);
    layer.backward_panels = panels_size_;
    panels_size_ += internal::PackedPanelsSize(layer.in, layer.out);
  }
  params_ = Vector::Zero(offset);
  grads_ = Vector::Zero(offset);
  activations_.resize(layers_.size());
  deltas_.resize(layers_.size());
}

void Mlp::Initialize(Rng& rng) {
  if (encoder_)
    encoder_->Initialize({params_.data(), static_cast<size_t>(encoder_->num_params())}, rng);
  for (size_t l = 0; l < layers_.size(); ++l) {
    const Layer& layer = layers_[l];
    const bool last = l + 1 == layers_.size();
    const double limit = last ? 3e-3 : std::sqrt(1.0 / layer.in);
    const int64_t count = static_cast<int64_t>(layer.in) * layer.out;
    for (int64_t i = 0; i < count; ++i) {
      params_[layer.weight_offset + i] = static_cast<float>(rng.Uniform(-limit, limit));
    }
    params_.segment(layer.bias_offset, layer.out).setZero();
  }
}

void Mlp::SetPrecision(Precision precision) {
  CheckPrecisionAvailable(precision);
  precision_ = precision;
  int64_t size = 0;
  for (size_t l = 0; l < layers_.size(); ++l) {
    Layer& layer = layers_[l];
    // the output layer stays float (mlp.h); the bf16 kernels take depths up to kMaxBf16Depth
    layer.bf16 = precision == Precision::kBf16 && l + 1 < layers_.size() &&
                 std::max(layer.in, layer.out) <= internal::kMaxBf16Depth;
    if (!layer.bf16) continue;
    layer.forward_panels_bf16 = size;
    size += internal::PackedPanelsSizeBf16(layer.out, layer.in);
    layer.backward_panels_bf16 = size;
    size += internal::PackedPanelsSizeBf16(layer.in, layer.out);
  }
  panels_bf16_.resize(size);
  // the next pieces pack their panels again, in the new form
  forward_packed_ = false;
  for (Layer& layer : layers_) layer.backward_packed = false;
}

void Mlp::Reserve(int batch) {
  if (batch <= capacity_) return;
  activations_[0].resize(layers_[0].in, batch);
  if (encoder_) {
    dense_grad_.resize(layers_[0].in, batch);
    feature_grad_.resize(features_, batch);
  }
  for (size_t l = 0; l < layers_.size(); ++l) {
    if (l + 1 < layers_.size()) activations_[l + 1].resize(layers_[l].out, batch);
    deltas_[l].resize(layers_[l].out, batch);
  }
  if (shape_.output == OutputActivation::kTanhScaled) out_tanh_.resize(shape_.output_dim, batch);
  capacity_ = batch;
}

void Mlp::BeginForward(int batch) {
  CHER_THROW_UNLESS(batch > 0, "Mlp::BeginForward needs at least one column, got ", batch);
  Reserve(batch);
  output_ = &SizedFor(outputs_, shape_.output_dim, batch);
  batch_ = batch;
  forward_packed_ = false;
  for (Layer& layer : layers_) layer.backward_packed = false;
}

const Matrix& Mlp::output() const {
  CHER_THROW_UNLESS(output_ != nullptr, "Mlp::output needs a Forward or BeginForward first");
  return *output_;
}

void Mlp::CheckPiece(const char* what, int batch, int first, int cols) const {
  CHER_THROW_UNLESS(batch > 0, "Mlp::", what, " needs a batch begun (a Forward first)");
  CHER_THROW_UNLESS(first >= 0 && cols > 0 && first + cols <= batch, "Mlp::", what, " columns [",
                    first, ", ", first + cols, ") are not within the batch of ", batch);
  CHER_THROW_UNLESS(!encoder_ || (first == 0 && cols == batch), "Mlp::", what,
                    " with an image encoder takes the whole batch only, got columns [", first, ", ",
                    first + cols, ") of ", batch);
}

const Matrix& Mlp::Forward(const Eigen::Ref<const Matrix>& input) {
  CHER_THROW_UNLESS(input.rows() == shape_.input_dim && input.cols() > 0,
                    "Mlp::Forward expects input_dim (", shape_.input_dim,
                    ") rows and at least one column, got ", input.rows(), " × ", input.cols());
  const int batch = static_cast<int>(input.cols());
  BeginForward(batch);
  ForwardColumns(input, 0, batch);
  return *output_;
}

void Mlp::ForwardColumns(const Eigen::Ref<const Matrix>& input, int first, int cols) {
  CheckPiece("ForwardColumns", batch_, first, cols);
  CHER_THROW_UNLESS(input.rows() == shape_.input_dim && input.cols() == batch_,
                    "Mlp::ForwardColumns expects the batch's input, ", shape_.input_dim, " × ",
                    batch_, ", got ", input.rows(), " × ", input.cols());
  if (encoder_) {
    const float* features =
        encoder_->Forward(params_.data(), input.data(), input.outerStride(), batch_);
    const int64_t flat = shape_.input_dim - image_size_;
    activations_[0].topRows(features_).leftCols(batch_) =
        Eigen::Map<const Matrix>(features, features_, batch_) * feature_scale_;
    activations_[0].bottomRows(flat).leftCols(batch_) = input.bottomRows(flat);
  } else {
    activations_[0].middleCols(first, cols) = input.middleCols(first, cols);
  }
  ForwardLayers(first, cols);
}

float* Mlp::Panels() {
  // made on the first pieces, so an Mlp that never runs in pieces keeps the memory (and its
  // arrays the places) it had
  if (panels_.size() == 0) panels_ = Vector::Zero(panels_size_);
  return panels_.data();
}

void Mlp::ForwardLayers(int first, int cols) {
  // A pass over the whole batch packs each layer's weights into one small buffer as it goes,
  // which stays in cache; pieces keep them in panels_, packed by the first piece, read by the
  // rest. The same bits either way.
  const bool whole = first == 0 && cols == batch_;
  const bool pack = !forward_packed_;
  if (!whole) forward_packed_ = true;
  const int last = static_cast<int>(layers_.size()) - 1;
  for (int l = 0; l <= last; ++l) {
    const Layer& layer = layers_[l];
    const float* w = params_.data() + layer.weight_offset;
    const float* b = params_.data() + layer.bias_offset;
    const float* x = activations_[l].data() + int64_t{first} * layer.in;
    const auto product = [&](float* out, Epilogue epilogue) {
      float* c = out + int64_t{first} * layer.out;
      if (layer.bf16) {
        // packed by the batch's first pass over the layer, whole or a piece
        internal::GemmNNPanelsBf16(pack, layer.out, cols, layer.in, w, layer.out,
                                   panels_bf16_.data() + layer.forward_panels_bf16, x, layer.in, c,
                                   layer.out, epilogue, b, 0);
      } else if (whole) {
        internal::GemmNN(layer.out, cols, layer.in, w, layer.out, x, layer.in, c, layer.out,
                         epilogue, b, 0);
      } else {
        internal::GemmNNPanels(pack, layer.out, cols, layer.in, w, layer.out,
                               Panels() + layer.forward_panels, x, layer.in, c, layer.out, epilogue,
                               b, 0);
      }
    };
    if (l < last) {
      product(activations_[l + 1].data(), Epilogue::kBiasRelu);
    } else if (shape_.output == OutputActivation::kLinear) {
      product(output_->data(), Epilogue::kBias);
    } else {
      product(out_tanh_.data(), Epilogue::kBias);
      auto t = out_tanh_.middleCols(first, cols).array();
      t = t.tanh();
      output_->middleCols(first, cols).array() =
          (t.colwise() * out_scale_.array()).colwise() + out_center_.array();
    }
  }
}

const Matrix& Mlp::Backward(const Eigen::Ref<const Matrix>& grad_output, unsigned flags) {
  CHER_THROW_UNLESS(batch_ > 0, "Mlp::Backward needs a Forward first");
  return BackwardColumns(grad_output, 0, batch_, flags);
}

const Matrix& Mlp::BackwardColumns(const Eigen::Ref<const Matrix>& grad_output, int first, int cols,
                                   unsigned flags) {
  CheckPiece("Backward", batch_, first, cols);
  CHER_THROW_UNLESS(grad_output.rows() == shape_.output_dim && grad_output.cols() == batch_,
                    "Mlp::Backward expects dL/doutput of ", shape_.output_dim, " × ", batch_,
                    " (the last Forward's output), got ", grad_output.rows(), " × ",
                    grad_output.cols());
  CHER_THROW_UNLESS((flags & ~(kParamGrads | kInputGrads)) == 0u,
                    "Mlp::Backward flags must combine kParamGrads and kInputGrads, got ", flags);
  const int batch = batch_;
  const int last = static_cast<int>(layers_.size()) - 1;
  // where column `first` of a matrix of `rows` rows starts
  const auto at = [first](const Matrix& m, int rows) { return m.data() + int64_t{first} * rows; };
  const auto at_mut = [first](Matrix& m, int rows) { return m.data() + int64_t{first} * rows; };

  // dL/dz of the output layer
  auto delta_out = deltas_[last].middleCols(first, cols);
  if (shape_.output == OutputActivation::kLinear) {
    delta_out = grad_output.middleCols(first, cols);
  } else {
    auto t = out_tanh_.middleCols(first, cols).array();
    delta_out.array() = grad_output.middleCols(first, cols).array() *
                        ((1.0f - t.square()).colwise() * out_scale_.array());
  }

  const bool want_input = (flags & kInputGrads) != 0u;
  Matrix* input_grad = nullptr;
  const bool want_params = (flags & kParamGrads) != 0u;
  // the batch's first backward piece packs each layer's transposed weights as it reaches them
  if (first == 0) {
    for (Layer& layer : layers_) layer.backward_packed = false;
  }
  for (int l = last; l >= 0; --l) {
    Layer& layer = layers_[l];
    const float* w = params_.data() + layer.weight_offset;
    const float* delta = at(deltas_[l], layer.out);
    // Wᵀ·δ into `out` (ld = layer.in), through `epilogue`
    // (the whole batch packs as it goes, as the forward pass does)
    const auto input_product = [&](int n, float* out, Epilogue epilogue, const float* mask) {
      if (layer.bf16) {
        internal::GemmTNPanelsBf16(!layer.backward_packed, layer.in, n, layer.out, w, layer.out,
                                   panels_bf16_.data() + layer.backward_panels_bf16, delta,
                                   layer.out, out, layer.in, epilogue, mask, layer.in);
        layer.backward_packed = true;
        return;
      }
      if (n == batch) {
        internal::GemmTN(layer.in, n, layer.out, w, layer.out, delta, layer.out, out, layer.in,
                         epilogue, mask, layer.in);
        return;
      }
      internal::GemmTNPanels(!layer.backward_packed, layer.in, n, layer.out, w, layer.out,
                             Panels() + layer.backward_panels, delta, layer.out, out, layer.in,
                             epilogue, mask, layer.in);
      layer.backward_packed = true;
    };
    if (want_params && layer.bf16) {
      // the products pair the batch's columns (0, 1), (2, 3), …: a piece that ends at an odd
      // column leaves it to the next, whose δ and input it still finds in the workspaces
      const int pairs_first = first / 2 * 2;
      const int pairs_end = first + cols == batch ? batch : (first + cols) / 2 * 2;
      const int64_t from = pairs_first;
      internal::GemmNTAccumulateBf16(layer.out, layer.in, pairs_end - pairs_first,
                                     deltas_[l].data() + from * layer.out, layer.out,
                                     activations_[l].data() + from * layer.in, layer.in,
                                     grads_.data() + layer.weight_offset, layer.out,
                                     grads_.data() + layer.bias_offset, delta, cols);
    } else if (want_params) {
      internal::GemmNTAccumulate(
          layer.out, layer.in, cols, delta, layer.out, at(activations_[l], layer.in), layer.in,
          grads_.data() + layer.weight_offset, layer.out, grads_.data() + layer.bias_offset);
    }
    // the encoder below the first dense layer needs its gradient for its own parameters too
    const bool want_below = want_input || (encoder_ && want_params);
    if (l == 0 && !want_below) break;
    if (l > 0 && !want_below && !want_params) break;
    // dL/da of this layer's input = Wᵀ·δ, through the ReLU of the layer below
    if (l > 0) {
      input_product(cols, at_mut(deltas_[l - 1], layer.in), Epilogue::kReluMask,
                    at(activations_[l], layer.in));
    } else if (!encoder_) {
      input_grad = &SizedFor(input_grads_, shape_.input_dim, batch);
      input_product(cols, at_mut(*input_grad, layer.in), Epilogue::kNone, nullptr);
    } else {
      input_product(batch, dense_grad_.data(), Epilogue::kNone, nullptr);
      if (want_input) input_grad = &SizedFor(input_grads_, shape_.input_dim, batch);
      BackwardEncoder(batch, flags, input_grad);
    }
  }
  return input_grad != nullptr ? *input_grad : empty_;
}

void Mlp::BackwardEncoder(int batch, unsigned flags, Matrix* input_grad) {
  auto features = feature_grad_.leftCols(batch);
  features = dense_grad_.topRows(features_).leftCols(batch) * feature_scale_;
  const float* image_grad = encoder_->Backward(
      params_.data(), features.data(), (flags & kParamGrads) != 0u ? grads_.data() : nullptr,
      input_grad != nullptr);
  if (input_grad == nullptr) return;
  const int64_t flat = shape_.input_dim - image_size_;
  input_grad->topRows(image_size_) = Eigen::Map<const Matrix>(image_grad, image_size_, batch);
  input_grad->bottomRows(flat) = dense_grad_.bottomRows(flat).leftCols(batch);
}

void Mlp::Infer(std::span<const float> input, std::span<float> output) const {
  CHER_THROW_UNLESS(static_cast<int>(input.size()) == shape_.input_dim &&
                        static_cast<int>(output.size()) == shape_.output_dim,
                    "Mlp::Infer expects ", shape_.input_dim, " inputs and ", shape_.output_dim,
                    " outputs, got ", input.size(), " and ", output.size());
  alignas(64) float stack[2][kInferStackWidth];
  float* buffers[2] = {stack[0], stack[1]};
  if (max_width_ > kInferStackWidth) {
    thread_local std::vector<float> wide;
    if (wide.size() < 2 * static_cast<size_t>(max_width_)) wide.resize(2 * max_width_);
    buffers[0] = wide.data();
    buffers[1] = wide.data() + max_width_;
  }

  const float* x = input.data();
  if (encoder_) {
    // the first dense layer's input in buffers[1] (layer 0 writes buffers[0])
    float* dense_in = buffers[1];
    encoder_->Infer(params_.data(), input.data(), dense_in);
    for (int64_t i = 0; i < features_; ++i) dense_in[i] *= feature_scale_;
    std::copy(input.begin() + image_size_, input.end(), dense_in + features_);
    x = dense_in;
  }
  const int last = static_cast<int>(layers_.size()) - 1;
  for (int l = 0; l <= last; ++l) {
    const Layer& layer = layers_[l];
    const float* w = params_.data() + layer.weight_offset;
    const float* b = params_.data() + layer.bias_offset;
    float* y =
        (l == last && shape_.output == OutputActivation::kLinear) ? output.data() : buffers[l % 2];
    internal::Gemv(layer.out, layer.in, w, layer.out, x, b, l < last, y);
    x = y;
  }
  if (shape_.output == OutputActivation::kTanhScaled) {
    for (int i = 0; i < shape_.output_dim; ++i) {
      output[i] = out_center_[i] + out_scale_[i] * std::tanh(x[i]);
    }
  }
}

void Mlp::SetParams(std::span<const float> flat) {
  CHER_THROW_UNLESS(static_cast<int64_t>(flat.size()) == num_params(), "Mlp::SetParams expects ",
                    num_params(), " values, got ", flat.size());
  std::copy(flat.begin(), flat.end(), params_.data());
}

void PolyakUpdate(const Mlp& source, float tau, Mlp* target) {
  CHER_THROW_UNLESS(target != nullptr, "PolyakUpdate needs a target network");
  CHER_THROW_UNLESS(source.num_params() == target->num_params(),
                    "PolyakUpdate needs networks of the same size: source has ",
                    source.num_params(), " parameters, target ", target->num_params());
  const float* s = source.params().data();
  float* t = target->params().data();
  const float keep = 1.0f - tau;
  auto average = [=](int64_t begin, int64_t end) {  // by value: see Adam::Step
    for (int64_t i = begin; i < end; ++i) t[i] = tau * s[i] + keep * t[i];
  };
  internal::SplitElementwise(source.num_params(), average);
}

bool AllFinite(const Eigen::Ref<const Vector>& values) {
  // a float is finite unless its exponent bits are all set; an integer test the compiler
  // vectorises, where Eigen's allFinite goes value by value
  const float* x = values.data();
  const int64_t n = values.size();
  uint32_t non_finite = 0;
  for (int64_t i = 0; i < n; ++i) {
    uint32_t bits;
    std::memcpy(&bits, x + i, sizeof bits);
    non_finite |= static_cast<uint32_t>((bits & 0x7f800000u) == 0x7f800000u);
  }
  return non_finite == 0;
}

}  // namespace cher::nn
