#include "bench/weights_receiver.h"

#include <algorithm>
#include <chrono>
#include <optional>
#include <sstream>

#include "common/envs/registry.h"
#include "common/rl/policy.h"
#include "common/transport/channels.h"
#include "common/transport/codec.h"
#include "common/transport/lcm_transport.h"
#include "common/transport/weights.h"
#include "common/util/check.h"
#include "common/util/process.h"

namespace cher::bench {

namespace t = cher::transport;
using Clock = std::chrono::steady_clock;

WeightsReceipts ReceiveWeights(const config::RunConfig& config, const std::string& url,
                               int max_versions, double seconds,
                               const std::function<void()>& ready) {
  const auto env = envs::MakeEnvironment(config.run.env, config.env);
  const rl::TaskSpec task = config::TaskOf(config);
  rl::ActingPolicy policy(config.algo, task, config.exploration);
  t::LcmTransport lcm(url);
  t::WeightsReassembler reassembler(t::WeightsReassembler::Options{});
  std::optional<WeightsVersion> pending;
  int64_t pending_utime = 0;
  t::Expectations expect;
  expect.run_id = config.run.run_id;
  t::SubscribeOptions options;
  options.queue_capacity = t::WeightsQueueCapacity(config.learner.weights_fragment_bytes, url);
  lcm.Subscribe(
      t::ChannelName(config.run.run_id, t::Stream::kWeights),
      [&](const std::string&, std::span<const uint8_t> bytes) {
        auto fragment = t::Decode<WeightsFragment>(bytes, expect);
        CHER_THROW_UNLESS(fragment.ok(), "weights fragment: ", fragment.error().message);
        if (auto version = reassembler.Add(fragment.value())) {
          pending = std::move(*version);
          pending_utime = fragment.value().utime;  // every fragment carries the publish time
        }
      },
      options);
  ready();

  envs::Observation obs = envs::Observation::For(env->spec());
  envs::Observation next = envs::Observation::For(env->spec());
  std::vector<float> obs_f, ctx_f, next_f, action_f(task.shape.action_dim);
  std::vector<double> action_d(action_f.size());
  Rng rng(3);
  env->Reset(rng.NextU64(), &obs);
  policy.BeginEpisode();
  WeightsReceipts receipts;
  int64_t held = 0, next_sample = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (static_cast<int>(receipts.versions.size()) < max_versions && Clock::now() < end) {
    while (lcm.HandleTimeout(0)) {
    }
    const int64_t now = NowUtime();
    if (pending) {
      policy.SetWeights(*pending);
      held = pending->version;
      receipts.versions.push_back(held);
      receipts.published_utime.push_back(pending_utime);
      receipts.applied_utime.push_back(now);
      pending.reset();
    }
    if (now >= next_sample) {
      receipts.held_utime.push_back(now);
      receipts.held_version.push_back(held);
      next_sample = now + 10000;
    }
    obs_f.assign(obs.worker.begin(), obs.worker.end());
    ctx_f.assign(obs.context.begin(), obs.context.end());
    policy.Act(obs_f.data(), ctx_f.data(), rl::ActMode::kNoisy, rng, action_f.data());
    std::copy(action_f.begin(), action_f.end(), action_d.begin());
    const envs::StepOutcome out = env->Step(action_d, &next);
    next_f.assign(next.worker.begin(), next.worker.end());
    policy.Advance(obs_f.data(), next_f.data());
    if (out.done || out.truncated) {
      env->Reset(rng.NextU64(), &obs);
      policy.BeginEpisode();
    } else {
      std::swap(obs, next);
    }
  }
  return receipts;
}

std::vector<int64_t> Latencies(const WeightsReceipts& receipts) {
  std::vector<int64_t> latencies;
  for (size_t i = 0; i < receipts.versions.size(); ++i) {
    latencies.push_back(receipts.applied_utime[i] - receipts.published_utime[i]);
  }
  return latencies;
}

double Percentile(std::vector<int64_t> values, double p) {
  CHER_THROW_UNLESS(!values.empty(), "no weights version arrived");
  std::sort(values.begin(), values.end());
  const size_t index = std::min(values.size() - 1, static_cast<size_t>(p * values.size()));
  return static_cast<double>(values[index]);
}

std::string ToLine(const WeightsReceipts& r) {
  std::ostringstream out;
  auto list = [&out](const std::vector<int64_t>& values) {
    out << values.size();
    for (const int64_t v : values) out << ' ' << v;
    out << ' ';
  };
  for (const auto* values :
       {&r.versions, &r.published_utime, &r.applied_utime, &r.held_utime, &r.held_version}) {
    list(*values);
  }
  return out.str();
}

WeightsReceipts FromLine(const std::string& line) {
  std::istringstream in(line);
  WeightsReceipts r;
  for (auto* values :
       {&r.versions, &r.published_utime, &r.applied_utime, &r.held_utime, &r.held_version}) {
    size_t count = 0;
    CHER_THROW_UNLESS(static_cast<bool>(in >> count), "a weights receiver's report is cut short");
    values->resize(count);
    for (int64_t& v : *values) {
      CHER_THROW_UNLESS(static_cast<bool>(in >> v), "a weights receiver's report is cut short");
    }
  }
  return r;
}

}  // namespace cher::bench
