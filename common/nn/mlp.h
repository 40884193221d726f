#pragma once
/// @file
/// A float32 multilayer perceptron on Eigen: batched forward with cached activations, backward
/// giving parameter and input gradients, and a flat parameter vector (what Adam, Polyak averaging,
/// checkpoints and the weights payload act on). Its batched products may run on bfloat16
/// operands with float sums (SetPrecision).

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "common/nn/conv.h"
#include "common/nn/precision.h"
#include "common/util/rng.h"

namespace cher::nn {

/// Column-major float matrix; a batch holds one sample per column.
using Matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;
using Vector = Eigen::VectorXf;

/// What the last layer does with its affine output.
enum class OutputActivation {
  kLinear,      ///< identity (critics)
  kTanhScaled,  ///< low + (tanh(z) + 1)/2·(high − low), per output (actors)
};

/// The shape of an MLP: ReLU hidden layers, then one output activation.
struct MlpShape {
  int input_dim = 0;
  std::vector<int> hidden = {256, 256};
  int output_dim = 0;
  OutputActivation output = OutputActivation::kLinear;
  std::vector<float> output_low;   ///< kTanhScaled only: per-output lower bound
  std::vector<float> output_high;  ///< kTanhScaled only: per-output upper bound
  /// An image encoder in front (h-baselines' conv model, tf_util.py create_conv): the first
  /// conv->image.size() inputs are an image (HWC, conv.h), passed through the convolutions; their
  /// flattened output divided by its size takes the image's place before the first dense layer,
  /// followed by the remaining inputs as they are.
  std::optional<ConvShape> conv;

  bool operator==(const MlpShape&) const = default;
};

/// Which gradients Backward computes.
enum BackwardFlags : unsigned {
  kParamGrads = 1u,  ///< accumulate into grads()
  kInputGrads = 2u,  ///< return dL/dinput
};

/// A multilayer perceptron. Parameters live in one contiguous vector: the image encoder's first
/// (conv.h's layout) where there is one, then layer by layer, each layer its weight matrix
/// (column-major, out × in) then its bias. Once a batch size has been seen,
/// Forward and Backward at that size allocate nothing.
class Mlp {
 public:
  /// @throws cher::Error for a non-positive size or mismatched output bounds.
  explicit Mlp(const MlpShape& shape);

  /// The authors' initialisation: hidden layers variance-scaling(1/3, fan-in, uniform), i.e.
  /// U(±sqrt(1/fan_in)), output layer U(±3e-3); biases zero.
  void Initialize(Rng& rng);

  const MlpShape& shape() const { return shape_; }
  int input_dim() const { return shape_.input_dim; }
  int output_dim() const { return shape_.output_dim; }
  int64_t num_params() const { return static_cast<int64_t>(params_.size()); }

  /// Forward pass over a batch (input_dim × batch); caches what Backward needs.
  /// @returns the output (output_dim × batch), valid until the next Forward.
  /// @throws cher::Error when input has not input_dim rows or has no column.
  const Matrix& Forward(const Eigen::Ref<const Matrix>& input);

  /// Backward pass for the last Forward, given dL/doutput (output_dim × batch). With kParamGrads
  /// the parameter gradients are added to grads(); with kInputGrads dL/dinput is returned
  /// (input_dim × batch, valid until the next Backward), otherwise the returned matrix is empty.
  /// @throws cher::Error before any Forward, or when grad_output is not output_dim × batch.
  const Matrix& Backward(const Eigen::Ref<const Matrix>& grad_output, unsigned flags = kParamGrads);

  /// Forward and Backward in pieces of columns, for a caller that runs the pieces of one batch on
  /// different threads (Td3's actor step: one net per thread, the pieces passed along). Each
  /// column comes out the same bits as the whole pass gives it. BeginForward makes the workspaces
  /// hold `batch` columns; ForwardColumns computes the output's columns [first, first + cols)
  /// from the same columns of `input` (input_dim × batch); output() is the whole batch's.
  /// BackwardColumns is Backward for those columns of the batch begun (grad_output is the whole
  /// batch's dL/doutput, only these columns read; the input gradient returned holds these columns
  /// so far). With kParamGrads the pieces must come in column order, each starting where the last
  /// ended, so every gradient adds the batch's terms in the order Backward adds them. The pieces
  /// use the weights as they were at the batch's first forward piece and at its first backward
  /// piece, the one at column 0: they are packed for the products once, at each. Calls
  /// on one Mlp must not overlap; an Mlp with an image encoder takes only the whole batch.
  /// @throws cher::Error for a batch below one, a range outside it, or mismatched sizes.
  void BeginForward(int batch);
  void ForwardColumns(const Eigen::Ref<const Matrix>& input, int first, int cols);
  const Matrix& output() const;
  const Matrix& BackwardColumns(const Eigen::Ref<const Matrix>& grad_output, int first, int cols,
                                unsigned flags);

  /// Single-sample inference that touches no cache: `input` has input_dim values, `output`
  /// output_dim. Allocates nothing (its scratch is on the stack for layers up to 4096 wide; a
  /// wider network grows a per-thread buffer once). Safe to call from several threads at once.
  /// @throws cher::Error when the sizes are not input_dim and output_dim.
  void Infer(std::span<const float> input, std::span<float> output) const;

  /// Sets the arithmetic of Forward, Backward and their pieces from the next batch on (the
  /// default is kFp32). At kBf16 every layer but the output layer multiplies bf16 operands with
  /// float sums; the output layer stays float (its one row, or few, leave the bf16 kernels idle,
  /// and a critic's value would carry the rounding of every weight straight into the TD error).
  /// An image encoder's convolutions stay float too. Infer is float at either. At kBf16 the
  /// pieces give the whole pass's bits as at kFp32: a weight gradient sums the batch's columns
  /// in pairs (0, 1), (2, 3), …, so a piece that ends at an odd column leaves that column to the
  /// next piece's sum (the bias gradient still takes each piece's own columns).
  /// @throws cher::Error where the precision cannot run (CheckPrecisionAvailable).
  void SetPrecision(Precision precision);
  Precision precision() const { return precision_; }

  /// Sets grads() to zero.
  void ZeroGrad() { grads_.setZero(); }

  /// The flat parameters and their gradients (same layout).
  Vector& params() { return params_; }
  const Vector& params() const { return params_; }
  Vector& grads() { return grads_; }
  const Vector& grads() const { return grads_; }

  /// Copies parameters from `flat` (num_params values). @throws cher::Error on a size mismatch.
  void SetParams(std::span<const float> flat);

 private:
  // One affine layer's place in the flat parameter vector.
  struct Layer {
    int in = 0;
    int out = 0;
    int64_t weight_offset = 0;  // into params_/grads_
    int64_t bias_offset = 0;
    int64_t forward_panels = 0;       // its weights packed for the forward product, in panels_
    int64_t backward_panels = 0;      // their transpose packed for the input-gradient product
    bool backward_packed = false;     // whether those hold the weights of this batch's backward
    bool bf16 = false;                // whether its products are bf16 (SetPrecision)
    int64_t forward_panels_bf16 = 0;  // the bf16 forms of its panels, in panels_bf16_
    int64_t backward_panels_bf16 = 0;
  };
  // Makes the internal workspaces hold at least `batch` columns (they never shrink, so
  // alternating batch sizes does not reallocate them).
  void Reserve(int batch);
  // panels_, made on first use
  float* Panels();
  // the dense layers of Forward over columns [first, first + cols), activations_[0] filled
  void ForwardLayers(int first, int cols);
  // throws unless [first, first + cols) is a range of a batch of `batch` an Mlp with this
  // encoder (or none) can take as a piece
  void CheckPiece(const char* what, int batch, int first, int cols) const;
  // the image encoder's part of Backward: dL/d(first dense layer's input) is in dense_grad_
  void BackwardEncoder(int batch, unsigned flags, Matrix* input_grad);

  MlpShape shape_;
  std::optional<ConvStack> encoder_;
  int64_t image_size_ = 0;   // inputs the encoder reads (0 without one)
  int64_t features_ = 0;     // its output, the first dense layer's first inputs
  float feature_scale_ = 1;  // 1/features_: h-baselines divides the flattened output by its size
  std::vector<Layer> layers_;
  Vector params_;
  Vector grads_;
  Vector panels_;  // every layer's packed weights (kernels.h GemmNNPanels), once in pieces
  int64_t panels_size_ = 0;      // the floats panels_ takes once made
  bool forward_packed_ = false;  // whether panels_ hold this batch's forward weights
  Precision precision_ = Precision::kFp32;
  // the bf16 layers' packed weights (kernels.h GemmNNPanelsBf16), for every batch at kBf16
  Eigen::Matrix<uint16_t, Eigen::Dynamic, 1> panels_bf16_;
  Vector out_scale_;                 // (high − low)/2 per output, kTanhScaled
  Vector out_center_;                // (high + low)/2 per output, kTanhScaled
  std::vector<Matrix> activations_;  // activations_[0] = the first dense layer's input, then
                                     // each hidden layer's output
  Matrix dense_grad_;                // with an encoder: dL/d(first dense layer's input)
  Matrix feature_grad_;              // with an encoder: dL/d(its output), contiguous
  std::vector<Matrix> deltas_;       // backward workspaces: dL/dz per layer
  Matrix out_tanh_;                  // tanh(z) of the output layer, kTanhScaled
  // exactly-sized results, one per batch size seen (a few), so that alternating batch sizes
  // reallocates nothing either
  std::vector<Matrix> outputs_;
  std::vector<Matrix> input_grads_;
  Matrix* output_ = nullptr;  // the result of the batch begun, one of outputs_
  Matrix empty_;
  int batch_ = 0;      // columns of the last Forward; 0 before the first
  int capacity_ = 0;   // columns the workspaces hold
  int max_width_ = 0;  // widest layer, for Infer's scratch
};

/// Whether every value is finite (no ±inf, no NaN).
bool AllFinite(const Eigen::Ref<const Vector>& values);

/// target ← τ·source + (1 − τ)·target, parameter by parameter.
/// @throws cher::Error when the two networks differ in size.
void PolyakUpdate(const Mlp& source, float tau, Mlp* target);

}  // namespace cher::nn
