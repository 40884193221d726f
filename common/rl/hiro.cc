#include "common/rl/hiro.h"

#include <algorithm>

#include "common/util/check.h"

namespace cher::rl {

HiroRelabeler::HiroRelabeler(const TaskShape& shape, const GoalSpace& goals, int meta_period,
                             int candidates, std::vector<float> action_sigma)
    : shape_(shape),
      goals_(goals),
      k_(meta_period),
      candidates_(candidates),
      action_sigma_(std::move(action_sigma)),
      carry_(goals.dim()) {
  CHER_THROW_UNLESS(candidates >= 2, "HIRO needs at least 2 candidates, got ", candidates);
  CHER_THROW_UNLESS(static_cast<int>(action_sigma_.size()) == shape.action_dim, "HIRO has ",
                    action_sigma_.size(), " action σ for ", shape.action_dim, " action dimensions");
  for (float sigma : action_sigma_) {
    CHER_THROW_UNLESS(sigma > 0, "HIRO action σ must be positive, got ", sigma);
  }
}

void HiroRelabeler::Candidates(const ManagerBatch& b, int col, Rng& rng, nn::Matrix* out) const {
  const int dim = goals_.dim();
  out->resize(dim, candidates_);
  const float* start = b.state.col(col).data();     // obs_t (first obs_dim rows)
  const float* end = b.next_state.col(col).data();  // obs_{t+k}
  for (int i = 0; i < dim; ++i) {
    const int j = goals_.indices()[i];
    const float lo = goals_.low()[i];
    const float hi = goals_.high()[i];
    const float achieved = goals_.mode() == envs::GoalMode::kRelative ? end[j] - start[j] : end[j];
    const double sigma = 0.5 * 0.5 * (hi - lo);  // half of the half-width
    (*out)(i, 0) = std::clamp(b.goal(i, col), lo, hi);
    (*out)(i, 1) = std::clamp(achieved, lo, hi);
    for (int c = 2; c < candidates_; ++c) {
      (*out)(i, c) = std::clamp(static_cast<float>(achieved + sigma * rng.Normal()), lo, hi);
    }
  }
}

void HiroRelabeler::BuildStates(const ManagerBatch& b, int col, const nn::Matrix& cand) {
  const int obs_dim = shape_.obs_dim;
  const int dim = goals_.dim();
  const int length = b.period_length[col];
  const int count = static_cast<int>(cand.cols());
  state_.resize(obs_dim + dim, static_cast<int64_t>(count) * length);
  const float* obs = b.period_obs.col(col).data();
  for (int c = 0; c < count; ++c) {
    std::copy_n(cand.col(c).data(), dim, carry_.data());
    for (int i = 0; i < length; ++i) {
      const int64_t n = static_cast<int64_t>(c) * length + i;
      const float* s = obs + static_cast<int64_t>(i) * obs_dim;
      std::copy_n(s, obs_dim, state_.col(n).data());
      std::copy_n(carry_.data(), dim, state_.col(n).data() + obs_dim);
      // the same h the actor applied between its steps: g_{i+1} = h(s_i, g_i, s_{i+1})
      if (i + 1 < length) goals_.Transition(s, carry_.data(), s + obs_dim, carry_.data());
    }
  }
}

void HiroRelabeler::Score(const ManagerBatch& b, int col, const nn::Matrix& cand,
                          const WorkerPolicy& policy, std::vector<double>* scores) {
  CHER_DEMAND(static_cast<int>(b.period_length.size()) == b.goal.cols());
  BuildStates(b, col, cand);
  policy(state_, &action_);
  const int length = b.period_length[col];
  const int adim = shape_.action_dim;
  const float* stored = b.period_action.col(col).data();
  scores->assign(cand.cols(), 0.0);
  for (int c = 0; c < cand.cols(); ++c) {
    double sum = 0.0;
    for (int i = 0; i < length; ++i) {
      const int64_t n = static_cast<int64_t>(c) * length + i;
      for (int d = 0; d < adim; ++d) {
        const double z = (stored[i * adim + d] - action_(d, n)) / action_sigma_[d];
        sum += z * z;
      }
    }
    (*scores)[c] = -0.5 * sum;
  }
}

double HiroRelabeler::Relabel(ManagerBatch* b, const WorkerPolicy& policy, Rng& rng) {
  const int batch = static_cast<int>(b->goal.cols());
  int changed = 0;
  for (int col = 0; col < batch; ++col) {
    Candidates(*b, col, rng, &cand_);
    Score(*b, col, cand_, policy, &scores_);
    const auto best =
        static_cast<int>(std::max_element(scores_.begin(), scores_.end()) - scores_.begin());
    if (best != 0) ++changed;
    b->goal.col(col) = cand_.col(best);
  }
  return batch > 0 ? static_cast<double>(changed) / batch : 0.0;
}

}  // namespace cher::rl
