"""PyTorch peer of `cher-bench learner`: one worker TD3 update and one manager CHER update at
batch 128 with the Ant shapes, the same math as common/rl (our own code, written for the
comparison), and both again with the networks' passes under torch.autocast to bfloat16 (the
peers of cher's _bf16 rows). Imported by bench/torch_reference.py."""
import contextlib
import sys

import torch

OBS, CONTEXT, GOAL, ACTION, BATCH = 30, 2, 15, 8, 128
GOAL_HIGH = torch.tensor([10, 10, 0.5, 1, 1, 1, 1, 0.5, 0.3, 0.5, 0.3, 0.5, 0.3, 0.5, 0.3])
ACTION_HIGH = torch.full((ACTION,), 30.0)
GAMMA, TAU, NOISE, NOISE_CLIP, LAMBDA, EPS = 0.99, 5e-3, 0.2, 0.5, 0.005, 1e-6


class TanhScaled(torch.nn.Module):
    def __init__(self, high):
        super().__init__()
        self.register_buffer("high", high)

    def forward(self, z):
        return self.high * torch.tanh(z)


class Float(torch.nn.Module):
    """Back to float after the last Linear under autocast, so the rest of an update's math (tanh,
    targets, losses) is float as in cher."""

    def forward(self, z):
        return z.float()


def mlp(input_dim, output_dim, high=None, bf16=False):
    layers = [torch.nn.Linear(input_dim, 256), torch.nn.ReLU(),
              torch.nn.Linear(256, 256), torch.nn.ReLU(), torch.nn.Linear(256, output_dim)]
    if bf16:
        layers.append(Float())
    if high is not None:
        layers.append(TanhScaled(high))
    return torch.nn.Sequential(*layers)


class Td3:
    def __init__(self, state_dim, high, bf16=False):
        """With bf16, every forward pass of the update runs under torch.autocast to bfloat16
        (each Linear, the output layers' too, where cher keeps those float); parameters, Adam and
        Polyak stay float, as in cher."""
        self.high = high
        self.bf16 = bf16

        def make(input_dim, output_dim, high=None):
            return mlp(input_dim, output_dim, high, bf16)

        self.actor = make(state_dim, len(high), high)
        self.actor_t = make(state_dim, len(high), high)
        self.q1, self.q2 = make(state_dim + len(high), 1), make(state_dim + len(high), 1)
        self.q1_t, self.q2_t = make(state_dim + len(high), 1), make(state_dim + len(high), 1)
        for target, net in ((self.actor_t, self.actor), (self.q1_t, self.q1), (self.q2_t, self.q2)):
            target.load_state_dict(net.state_dict())
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=3e-4)
        self.q1_opt = torch.optim.Adam(self.q1.parameters(), lr=3e-4)
        self.q2_opt = torch.optim.Adam(self.q2.parameters(), lr=3e-4)

    def cast(self):
        """The context of a forward pass: autocast to bfloat16 with bf16, else nothing."""
        if self.bf16:
            return torch.autocast("cpu", dtype=torch.bfloat16)
        return contextlib.nullcontext()

    def update_critics(self, s, a, r, s2, not_done):
        with torch.no_grad(), self.cast():
            noise = (torch.randn_like(a) * NOISE * self.high).clamp(-NOISE_CLIP * self.high,
                                                                      NOISE_CLIP * self.high)
            a2 = torch.max(torch.min(self.actor_t(s2) + noise, self.high), -self.high)
            x2 = torch.cat([s2, a2], 1)
            y = r + GAMMA * not_done * torch.min(self.q1_t(x2), self.q2_t(x2))
        x = torch.cat([s, a], 1)
        for q, opt in ((self.q1, self.q1_opt), (self.q2, self.q2_opt)):
            opt.zero_grad()
            with self.cast():
                loss = torch.nn.functional.huber_loss(q(x), y)
            loss.backward()
            opt.step()

    def update_targets(self):
        with torch.no_grad():
            for target, net in ((self.actor_t, self.actor), (self.q1_t, self.q1),
                                (self.q2_t, self.q2)):
                for pt, p in zip(target.parameters(), net.parameters()):
                    pt.mul_(1 - TAU).add_(p, alpha=TAU)


def updates(worker, manager, replay):
    """The worker's TD3 update and the manager's CHER update on the replay's tensors, each a
    function of no argument (one call, one update)."""
    obs, next_obs, context, next_context, goal, action, reward = replay
    n = len(obs)

    def worker_update():
        i = torch.randint(0, n, (BATCH,))
        s, g, s2 = obs[i], goal[i], next_obs[i]
        g2 = s[:, :GOAL] + g - s2[:, :GOAL]
        r = -torch.sqrt(((s[:, :GOAL] + g - s2[:, :GOAL]) ** 2).sum(1, keepdim=True) + EPS)
        state, next_state = torch.cat([s, g], 1), torch.cat([s2, g2], 1)
        worker.update_critics(state, action[i], r, next_state, torch.ones(BATCH, 1))
        worker.actor_opt.zero_grad()
        with worker.cast():
            loss = -worker.q1(torch.cat([state, worker.actor(state)], 1)).mean()
        loss.backward()
        worker.actor_opt.step()
        worker.update_targets()

    def manager_update():
        p = torch.randint(0, n // 10, (BATCH,)) * 10  # period starts
        k = torch.randint(0, 10, (BATCH,))
        state = torch.cat([obs[p], context[p]], 1)
        next_state = torch.cat([next_obs[p + 9], next_context[p + 9]], 1)
        r = 0.1 * reward[p.unsqueeze(1) + torch.arange(10)].sum(1)  # scaled period reward
        manager.update_critics(state, goal[p], r, next_state, torch.ones(BATCH, 1))
        # CHER actor: −Q_m1(S, π_m(S)) − λ·[r_w(s_i, g_i, s_i') + Q_w1(s_i, g_i held, π_w(s_i, g_i))]
        manager.actor_opt.zero_grad()
        with manager.cast():
            g0 = manager.actor(state)
            s0, si, si2 = obs[p], obs[p + k], next_obs[p + k]
            gi = s0[:, :GOAL] + g0 - si[:, :GOAL]
            rw = -torch.sqrt(((si[:, :GOAL] + gi - si2[:, :GOAL]) ** 2).sum(1, keepdim=True)
                             + EPS)
            a = worker.actor(torch.cat([si, gi], 1))
            qw = worker.q1(torch.cat([si, gi.detach(), a], 1))
            loss = -manager.q1(torch.cat([state, g0], 1)).mean() - LAMBDA * (rw + qw).mean()
        loss.backward()
        manager.actor_opt.step()
        manager.update_targets()

    return worker_update, manager_update


def learner_suite(min_time_s, repetitions, median_seconds_per_call):
    torch.manual_seed(0)
    n = 20000
    # replay as tensors; each update samples a batch by index, as cher samples its buffer
    obs, next_obs = torch.rand(n, OBS) * 2 - 1, torch.rand(n, OBS) * 2 - 1
    context, next_context = torch.rand(n, CONTEXT) * 2 - 1, torch.rand(n, CONTEXT) * 2 - 1
    goal, action = torch.rand(n, GOAL) * 2 - 1, torch.rand(n, ACTION) * 2 - 1
    reward = torch.rand(n, 1) * 2 - 1
    replay = (obs, next_obs, context, next_context, goal, action, reward)
    rows = []
    for suffix, bf16 in (("", False), ("_bf16", True)):
        worker = Td3(OBS + GOAL, ACTION_HIGH, bf16)
        manager = Td3(OBS + CONTEXT, GOAL_HIGH, bf16)
        worker_update, manager_update = updates(worker, manager, replay)
        print(f"torch_reference learner: worker_update_b128{suffix}", file=sys.stderr)
        rows.append((f"worker_update_b128{suffix}",
                     1.0 / median_seconds_per_call(worker_update, min_time_s, repetitions),
                     "per_s"))
        print(f"torch_reference learner: manager_cher_update_b128{suffix}", file=sys.stderr)
        rows.append((f"manager_cher_update_b128{suffix}",
                     1.0 / median_seconds_per_call(manager_update, min_time_s, repetitions),
                     "per_s"))
    return rows
