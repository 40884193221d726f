#include "common/nn/precision.h"

#include <fstream>

#include "common/nn/kernels.h"
#include "common/util/check.h"

namespace cher::nn {
namespace {

// The CPU's model as /proc/cpuinfo names it, or "this CPU" where it says nothing.
std::string CpuModel() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  const std::string key = "model name";
  for (std::string line; std::getline(cpuinfo, line);) {
    const size_t colon = line.find(':');
    if (line.compare(0, key.size(), key) == 0 && colon != std::string::npos) {
      const size_t start = line.find_first_not_of(" \t", colon + 1);
      if (start != std::string::npos) return line.substr(start);
    }
  }
  return "this CPU";
}

}  // namespace

Precision ParsePrecision(const std::string& name) {
  if (name == "fp32") return Precision::kFp32;
  CHER_THROW_UNLESS(name == "bf16", "nn precision must be fp32 or bf16, got '", name, "'");
  return Precision::kBf16;
}

const char* PrecisionName(Precision precision) {
  return precision == Precision::kBf16 ? "bf16" : "fp32";
}

bool Bf16Available() { return internal::Bf16Available(); }

void CheckPrecisionAvailable(Precision precision) {
  if (precision == Precision::kFp32) return;
  const char* why = internal::Bf16Unavailable();
  CHER_THROW_UNLESS(why == nullptr,
                    "nn precision bf16 needs the CPU flag avx512_bf16 (with AVX-512 F, BW, DQ "
                    "and VL) on ",
                    CpuModel(), ": ", why, "; use fp32");
}

}  // namespace cher::nn
