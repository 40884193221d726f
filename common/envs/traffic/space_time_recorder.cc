#include "common/envs/traffic/space_time_recorder.h"

#include <cstdio>

#include "common/util/check.h"

namespace cher::envs::traffic {

void SpaceTimeRecorder::Start(size_t expected_samples) {
  samples_.clear();
  samples_.reserve(expected_samples);
}

void SpaceTimeRecorder::WriteCsv(const std::string& path) const {
  std::FILE* file = std::fopen(path.c_str(), "w");
  CHER_THROW_UNLESS(file != nullptr, "cannot open space-time file ", path, " for writing");
  std::fprintf(file, "time_s,vehicle,position_m,speed_mps,controlled\n");
  for (const auto& s : samples_) {
    std::fprintf(file, "%.2f,%d,%.3f,%.4f,%d\n", s.time_s, s.vehicle, s.position_m, s.speed_mps,
                 s.controlled ? 1 : 0);
  }
  const bool ok = std::ferror(file) == 0;
  CHER_THROW_UNLESS(std::fclose(file) == 0 && ok, "cannot write space-time file ", path);
}

}  // namespace cher::envs::traffic
