#include "common/envs/mujoco/action_clip.h"

#include <algorithm>
#include <cmath>

#include "common/util/check.h"

namespace cher::envs {

bool ClipAction(const char* env_name, std::span<const double> action,
                const std::vector<double>& low, const std::vector<double>& high,
                std::span<double> out) {
  CHER_THROW_UNLESS(action.size() == low.size(), env_name, ": action has ", action.size(),
                    " values, expected ", low.size());
  CHER_DCHECK(out.size() == low.size());
  bool clipped = false;
  for (size_t i = 0; i < action.size(); ++i) {
    CHER_THROW_UNLESS(std::isfinite(action[i]), env_name, ": action[", i, "] is ", action[i],
                      ", expected a finite value in [", low[i], ", ", high[i], "]");
    const double value = std::clamp(action[i], low[i], high[i]);
    clipped |= value != action[i];
    out[i] = value;
  }
  return clipped;
}

}  // namespace cher::envs
