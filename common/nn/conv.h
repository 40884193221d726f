#pragma once
/// @file
/// A stack of 2-D convolutions with ReLU, the image encoder in front of an MLP: batched forward
/// with cached activations, backward giving parameter and input gradients, single-sample
/// inference. Parameters are read from and gradients added to a flat float array the caller owns
/// (an Mlp keeps its encoder's in front of its own layers), so Adam, Polyak averaging,
/// checkpoints and the weights payload see one vector.
///
/// Layout. An image is one column of H·W·C floats, channel fastest, then x, then y (HWC, as a
/// frame buffer reads back); a layer's output is laid out the same way (H'·W'·F), so the last
/// layer's output is the flattened feature vector. Each layer's weights are a column-major
/// F × (K·K·C) matrix (row f: filter f; column c + C·(kx + K·ky)), then F biases. A convolution is
/// one product per layer over the whole batch, W · patches, whose column-major result is already
/// the HWC layout of every sample. The forward and the weight gradient read the patches in place
/// from a zero-padded copy of the layer's input (a few KiB an image, where an im2col matrix,
/// K·K·C × H'·W'·n, holds 6 floats per input float of the first visual layer), each element the
/// same bits as the products over that matrix.

#include <cstdint>
#include <span>
#include <vector>

#include "common/nn/kernels.h"
#include "common/util/rng.h"

namespace cher::nn {

/// How a layer treats the image border (TensorFlow's meaning of the names).
enum class Padding {
  kValid,  ///< no padding: H' = (H − K)/S + 1
  kSame,   ///< zero padding: H' = ceil(H/S), the padding split low-side first
};

struct ImageShape {
  int height = 0;
  int width = 0;
  int channels = 0;

  int64_t size() const { return int64_t{height} * width * channels; }
  bool operator==(const ImageShape&) const = default;
};

struct ConvLayerShape {
  int filters = 0;
  int kernel = 0;  ///< K × K
  int stride = 1;

  bool operator==(const ConvLayerShape&) const = default;
};

struct ConvShape {
  ImageShape image;
  std::vector<ConvLayerShape> layers;
  Padding padding = Padding::kValid;

  bool operator==(const ConvShape&) const = default;
};

class ConvStack {
 public:
  /// Backward takes a layer's input gradient this many floats of patch gradients at a time (or
  /// one image's, when more): a block of whole images, summed back while it is in cache.
  static constexpr int64_t kPatchGradsBlockFloats = 64 * 1024;

  /// @throws cher::Error for non-positive sizes or a layer whose output would be empty.
  explicit ConvStack(const ConvShape& shape);

  const ConvShape& shape() const { return shape_; }
  int64_t input_size() const { return shape_.image.size(); }
  /// The flattened output of the last layer (H'·W'·F).
  int64_t output_size() const { return layers_.back().out.size(); }
  ImageShape output_image() const { return layers_.back().out; }
  int64_t num_params() const { return num_params_; }

  /// variance-scaling(1/3, fan-in, uniform) weights, U(±sqrt(1/(K·K·C))), zero biases, into
  /// `params` (num_params values).
  void Initialize(std::span<float> params, Rng& rng) const;

  /// The encoder's output for n images, column j of `input` (input_size rows, leading dimension
  /// ld_input) being image j: output_size × n, column-major, valid until the next Forward.
  /// Caches what Backward needs. Once a batch size has been seen, allocates nothing at that size
  /// or below. @throws cher::Error when n < 1 or ld_input < input_size.
  const float* Forward(const float* params, const float* input, int64_t ld_input, int n);

  /// Backward for the last Forward, given dL/doutput (output_size × n, column-major): adds the
  /// parameter gradients to `grads` (num_params values) when it is not null, and returns
  /// dL/dinput (input_size × n, column-major) when `input_grads`, else null. Valid until the next
  /// Backward. @throws cher::Error before any Forward.
  const float* Backward(const float* params, const float* grad_output, float* grads,
                        bool input_grads);

  /// One image's output (output_size values), touching no cache; its scratch is a per-thread
  /// buffer grown once. Safe to call from several threads at once.
  void Infer(const float* params, const float* input, float* output) const;

 private:
  struct Layer {
    ImageShape in, out;
    int kernel = 0, stride = 1, pad_y = 0, pad_x = 0;
    ImageShape padded;                           // the input with its zero border
    internal::PatchLayout patches;               // where the patches lie in `padded`
    int64_t weight_offset = 0, bias_offset = 0;  // into the caller's params
    int64_t patch() const { return int64_t{kernel} * kernel * in.channels; }
    int64_t positions() const { return int64_t{out.height} * out.width; }
  };

  // padded (padded.size × n) = n images of `input` (ld_input apart) inside their zero borders,
  // which are left as they are (zero since the buffer was made)
  static void Pad(const Layer& layer, const float* input, int64_t ld_input, int n, float* padded);
  // image (in.size × n) = the sum of each patch column (patch × positions·n: column p +
  // positions·j for output position p of image j) back where its patch lies in the image
  static void Col2Im(const Layer& layer, const float* cols, int n, float* image);
  void Reserve(int n);
  static int BlockImages(const Layer& layer, int n);
  // weight_grads (the layer's filters × patch block) += δ·colsᵀ over the last Forward's columns
  void AccumulateWeightGrads(const Layer& layer, int columns, float* weight_grads);

  ConvShape shape_;
  std::vector<Layer> layers_;
  int64_t num_params_ = 0;
  int64_t max_image_ = 0;    // the largest image of one sample, input or output (floats)
  int64_t max_weights_ = 0;  // the largest layer's weights (floats)
  int64_t max_padded_ = 0;   // the largest padded input of one image (floats)
  // per layer, for the last Forward: its padded input (the weight gradient's patches) and its
  // output (the ReLU's mask); kept whole, so Backward may run several times after one Forward
  std::vector<std::vector<float>> padded_;
  std::vector<std::vector<float>> outputs_;
  std::vector<float> patch_grads_;     // dL/dpatches of a block of images of the layer
  std::vector<float> packed_weights_;  // the layer's Wᵀ panels, packed by a block's product
  std::vector<float> delta_;           // dL/dz of the layer being back-propagated
  std::vector<float> below_;           // dL/d(its input)
  std::vector<float> weight_grads_t_;  // a layer's weight gradient transposed (patch × filters)
  int batch_ = 0, capacity_ = 0;
};

}  // namespace cher::nn
