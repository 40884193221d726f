#pragma once
/// @file
/// How a network's batched products multiply: in float, or on bfloat16 operands with float sums.

#include <string>

namespace cher::nn {

/// The arithmetic of an Mlp's batched products (Forward, Backward and their pieces). Biases,
/// activation derivatives, Adam, Polyak averaging, the parameters themselves and single-sample
/// Infer stay float at either.
enum class Precision {
  kFp32,  ///< float operands and sums
  kBf16,  ///< operands rounded to bfloat16 (to nearest even), products summed in float
};

/// Parses "fp32" or "bf16". @throws cher::Error naming both otherwise.
Precision ParsePrecision(const std::string& name);

/// "fp32" or "bf16".
const char* PrecisionName(Precision precision);

/// Whether kBf16 runs here: the CPU has avx512_bf16 with AVX-512 F, BW, DQ and VL, this build holds
/// the bf16 products, and CHER_NN_KERNELS=avx2 does not rule the AVX-512 kernels out.
bool Bf16Available();

/// @throws cher::Error when `precision` cannot run here, naming the CPU flag it needs
/// (avx512_bf16) and this CPU's model.
void CheckPrecisionAvailable(Precision precision);

}  // namespace cher::nn
