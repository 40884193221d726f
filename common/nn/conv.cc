#include "common/nn/conv.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "common/nn/kernels.h"
#include "common/util/check.h"

namespace cher::nn {
namespace {

using internal::Epilogue;

// the output size along one axis and the padding before it (TensorFlow's rules)
std::pair<int, int> OutputAndPadding(int in, int kernel, int stride, Padding padding) {
  if (padding == Padding::kValid) return {in >= kernel ? (in - kernel) / stride + 1 : 0, 0};
  const int out = (in + stride - 1) / stride;
  const int total = std::max((out - 1) * stride + kernel - in, 0);
  return {out, total / 2};
}

}  // namespace

ConvStack::ConvStack(const ConvShape& shape) : shape_(shape) {
  const ImageShape& image = shape.image;
  CHER_THROW_UNLESS(image.height > 0 && image.width > 0 && image.channels > 0,
                    "ConvStack image must have positive height, width and channels, got ",
                    image.height, " x ", image.width, " x ", image.channels);
  CHER_THROW_UNLESS(!shape.layers.empty(), "ConvStack needs at least one layer");
  ImageShape in = image;
  int64_t offset = 0;
  max_image_ = in.size();
  for (size_t l = 0; l < shape.layers.size(); ++l) {
    const ConvLayerShape& s = shape.layers[l];
    CHER_THROW_UNLESS(s.filters > 0 && s.kernel > 0 && s.stride > 0, "ConvStack layer ", l,
                      " needs positive filters, kernel and stride, got ", s.filters, ", ", s.kernel,
                      ", ", s.stride);
    Layer layer;
    layer.in = in;
    layer.kernel = s.kernel;
    layer.stride = s.stride;
    const auto [out_h, pad_y] = OutputAndPadding(in.height, s.kernel, s.stride, shape.padding);
    const auto [out_w, pad_x] = OutputAndPadding(in.width, s.kernel, s.stride, shape.padding);
    CHER_THROW_UNLESS(out_h > 0 && out_w > 0, "ConvStack layer ", l, ": a ", s.kernel, " x ",
                      s.kernel, " kernel does not fit its ", in.height, " x ", in.width, " input");
    layer.out = {out_h, out_w, s.filters};
    layer.pad_y = pad_y;
    layer.pad_x = pad_x;
    // the padded input holds every pixel a kernel position reads: from -pad to the last
    // position's far edge, or the image's own, whichever is further
    const int padded_h = std::max(pad_y + in.height, (out_h - 1) * s.stride + s.kernel);
    const int padded_w = std::max(pad_x + in.width, (out_w - 1) * s.stride + s.kernel);
    layer.padded = {padded_h, padded_w, in.channels};
    internal::PatchLayout& p = layer.patches;
    p.out_h = out_h;
    p.out_w = out_w;
    p.image_stride = layer.padded.size();
    p.row_stride = int64_t{padded_w} * in.channels;
    p.y_stride = p.row_stride * s.stride;
    p.x_stride = int64_t{s.stride} * in.channels;
    p.runs = s.kernel;
    p.run = s.kernel * in.channels;
    max_padded_ = std::max(max_padded_, layer.padded.size());
    layer.weight_offset = offset;
    layer.bias_offset = offset + s.filters * layer.patch();
    offset = layer.bias_offset + s.filters;
    max_weights_ = std::max(max_weights_, layer.patch() * s.filters);
    max_image_ = std::max(max_image_, layer.out.size());
    layers_.push_back(layer);
    in = layer.out;
  }
  num_params_ = offset;
  weight_grads_t_.resize(static_cast<size_t>(max_weights_));
  int64_t packed = 0;
  for (const Layer& layer : layers_) {
    packed = std::max(
        packed, internal::PackedPanelsSize(static_cast<int>(layer.patch()), layer.out.channels));
  }
  packed_weights_.resize(static_cast<size_t>(packed));
  padded_.resize(layers_.size());
  outputs_.resize(layers_.size());
}

void ConvStack::Initialize(std::span<float> params, Rng& rng) const {
  CHER_THROW_UNLESS(static_cast<int64_t>(params.size()) == num_params_, "ConvStack::Initialize ",
                    "expects ", num_params_, " parameters, got ", params.size());
  for (const Layer& layer : layers_) {
    const double limit = std::sqrt(1.0 / static_cast<double>(layer.patch()));
    for (int64_t i = layer.weight_offset; i < layer.bias_offset; ++i) {
      params[static_cast<size_t>(i)] = static_cast<float>(rng.Uniform(-limit, limit));
    }
    std::fill(params.begin() + layer.bias_offset,
              params.begin() + layer.bias_offset + layer.out.channels, 0.0f);
  }
}

namespace {

// The kernel columns [first, last) of a kernel row that fall inside the image when the
// kernel's left edge is at x0: the ones between are a contiguous run of pixels in both the image
// and the patch, so each kernel row is one copy (or one sum) and the rest padding.
std::pair<int, int> InsideColumns(int x0, int kernel, int width) {
  const int first = std::clamp(-x0, 0, kernel);
  const int last = std::clamp(width - x0, first, kernel);
  return {first, last};
}

}  // namespace

void ConvStack::Pad(const Layer& layer, const float* input, int64_t ld_input, int n,
                    float* padded) {
  const int64_t row = int64_t{layer.in.width} * layer.in.channels;
  const int64_t padded_row = layer.patches.row_stride;
  const int64_t skip = int64_t{layer.pad_x} * layer.in.channels;
  for (int j = 0; j < n; ++j) {
    const float* image = input + ld_input * j;
    float* out = padded + layer.patches.image_stride * j + padded_row * layer.pad_y + skip;
    for (int y = 0; y < layer.in.height; ++y, image += row, out += padded_row) {
      std::copy(image, image + row, out);
    }
  }
}

void ConvStack::Col2Im(const Layer& layer, const float* cols, int n, float* image_out) {
  const int c = layer.in.channels, k = layer.kernel;
  const int64_t row = int64_t{c} * k;
  const int64_t patch = layer.patch(), size = layer.in.size();
  std::fill(image_out, image_out + size * n, 0.0f);
  const float* col = cols;
  for (int j = 0; j < n; ++j) {
    float* image = image_out + size * j;
    for (int oy = 0; oy < layer.out.height; ++oy) {
      for (int ox = 0; ox < layer.out.width; ++ox, col += patch) {
        const int x0 = ox * layer.stride - layer.pad_x;
        const auto [first, last] = InsideColumns(x0, k, layer.in.width);
        const int64_t run = int64_t{c} * (last - first);
        if (run == 0) continue;  // the kernel lies wholly in the padding
        for (int ky = 0; ky < k; ++ky) {
          const int iy = oy * layer.stride + ky - layer.pad_y;
          if (iy < 0 || iy >= layer.in.height) continue;
          const float* src = col + row * ky + int64_t{c} * first;
          float* dst = image + int64_t{c} * (x0 + first + int64_t{layer.in.width} * iy);
          for (int64_t i = 0; i < run; ++i) dst[i] += src[i];
        }
      }
    }
  }
}

// how many images' patch gradients go through Col2Im at once
int ConvStack::BlockImages(const Layer& layer, int n) {
  const int64_t per_image = layer.patch() * layer.positions();
  return static_cast<int>(std::clamp<int64_t>(kPatchGradsBlockFloats / per_image, 1, n));
}

void ConvStack::Reserve(int n) {
  if (n <= capacity_) return;
  for (size_t l = 0; l < layers_.size(); ++l) {
    // growing keeps the images there and zeroes the new ones: every border stays zero
    padded_[l].resize(static_cast<size_t>(layers_[l].padded.size() * n));
    outputs_[l].resize(static_cast<size_t>(layers_[l].out.size() * n));
  }
  int64_t patch_grads = 0;
  for (const Layer& layer : layers_) {
    patch_grads = std::max(patch_grads, layer.patch() * layer.positions() * BlockImages(layer, n));
  }
  patch_grads_.resize(static_cast<size_t>(patch_grads));
  delta_.resize(static_cast<size_t>(max_image_ * n));
  below_.resize(static_cast<size_t>(max_image_ * n));
  capacity_ = n;
}

const float* ConvStack::Forward(const float* params, const float* input, int64_t ld_input, int n) {
  CHER_THROW_UNLESS(n >= 1 && ld_input >= input_size(), "ConvStack::Forward needs at least one ",
                    "image and a leading dimension of at least ", input_size(), ", got ", n,
                    " and ", ld_input);
  Reserve(n);
  const float* x = input;
  int64_t ld = ld_input;
  for (size_t l = 0; l < layers_.size(); ++l) {
    const Layer& layer = layers_[l];
    const int filters = layer.out.channels;
    const auto columns = static_cast<int>(layer.positions() * n);
    Pad(layer, x, ld, n, padded_[l].data());
    internal::GemmPatches(filters, columns, params + layer.weight_offset, filters,
                          padded_[l].data(), layer.patches, outputs_[l].data(), filters,
                          Epilogue::kBiasRelu, params + layer.bias_offset);
    x = outputs_[l].data();
    ld = layer.out.size();
  }
  batch_ = n;
  return outputs_.back().data();
}

void ConvStack::AccumulateWeightGrads(const Layer& layer, int columns, float* weight_grads) {
  // dW (filters × patch) += δ·colsᵀ sums over every output position of the batch. Computed as
  // its transpose, dWᵀ += cols·δᵀ, the product's vectors run down the patches (long, contiguous
  // in cols) instead of the 16 filters, and δ's column for a position is one cache line of
  // broadcasts (with the depth passes, the weight gradient's time in the visual critic's update
  // fell from ≈ 4.4 to ≈ 3.1 ms, perf; docs/history/PERFORMANCE-history.md). Each element adds
  // the same products in the same order either way, so the bits are those of the direct product.
  const int filters = layer.out.channels;
  const auto patch = static_cast<int>(layer.patch());
  const size_t l = static_cast<size_t>(&layer - layers_.data());
  float* transposed = weight_grads_t_.data();
  for (int f = 0; f < filters; ++f) {
    for (int p = 0; p < patch; ++p)
      transposed[p + int64_t{patch} * f] = weight_grads[f + int64_t{filters} * p];
  }
  internal::GemmPatchesNTAccumulate(0, patch, filters, columns, padded_[l].data(), layer.patches,
                                    delta_.data(), filters, transposed, patch);
  for (int p = 0; p < patch; ++p) {
    for (int f = 0; f < filters; ++f)
      weight_grads[f + int64_t{filters} * p] = transposed[p + int64_t{patch} * f];
  }
}

const float* ConvStack::Backward(const float* params, const float* grad_output, float* grads,
                                 bool input_grads) {
  CHER_THROW_UNLESS(batch_ > 0, "ConvStack::Backward needs a Forward first");
  const int n = batch_;
  const float* upstream = grad_output;  // dL/d(output of layer l)
  for (int l = static_cast<int>(layers_.size()) - 1; l >= 0; --l) {
    const Layer& layer = layers_[static_cast<size_t>(l)];
    const int filters = layer.out.channels;
    const auto patch = static_cast<int>(layer.patch());
    const auto columns = static_cast<int>(layer.positions() * n);
    // through this layer's ReLU: dL/dz = dL/doutput where the output is positive
    const float* out = outputs_[static_cast<size_t>(l)].data();
    const int64_t size = layer.out.size() * n;
    for (int64_t i = 0; i < size; ++i) delta_[i] = out[i] > 0.0f ? upstream[i] : 0.0f;
    if (grads != nullptr) {
      AccumulateWeightGrads(layer, columns, grads + layer.weight_offset);
      internal::AddRowSums(filters, columns, delta_.data(), filters, grads + layer.bias_offset);
    }
    if (l == 0 && !input_grads) return nullptr;
    // the patches' gradients Wᵀ·δ, a block of images at a time, each block summed back per
    // pixel while it is still in cache (the whole batch's is 13 MB for the second visual layer);
    // every element the same bits as one product over the batch, and each image's sums the same
    const int block = BlockImages(layer, n);
    const int64_t positions = layer.positions();
    for (int j = 0; j < n; j += block) {
      const int images = std::min(block, n - j);
      internal::GemmTNPanels(j == 0, patch, static_cast<int>(positions * images), filters,
                             params + layer.weight_offset, filters, packed_weights_.data(),
                             delta_.data() + filters * positions * j, filters, patch_grads_.data(),
                             patch, Epilogue::kNone, nullptr, 0);
      Col2Im(layer, patch_grads_.data(), images, below_.data() + layer.in.size() * j);
    }
    upstream = below_.data();
  }
  return below_.data();
}

void ConvStack::Infer(const float* params, const float* input, float* output) const {
  thread_local std::vector<float> scratch;
  const auto need = static_cast<size_t>(max_padded_ + 2 * max_image_);
  if (scratch.size() < need) scratch.resize(need);
  float* padded = scratch.data();
  float* images[2] = {padded + max_padded_, padded + max_padded_ + max_image_};
  const float* x = input;
  for (size_t l = 0; l < layers_.size(); ++l) {
    const Layer& layer = layers_[l];
    const int filters = layer.out.channels;
    // the buffer serves every layer (and every stack on this thread): its border is zeroed here
    std::fill(padded, padded + layer.padded.size(), 0.0f);
    Pad(layer, x, layer.in.size(), 1, padded);
    float* y = l + 1 == layers_.size() ? output : images[l % 2];
    internal::GemmPatches(filters, static_cast<int>(layer.positions()),
                          params + layer.weight_offset, filters, padded, layer.patches, y, filters,
                          Epilogue::kBiasRelu, params + layer.bias_offset);
    x = y;
  }
}

}  // namespace cher::nn
