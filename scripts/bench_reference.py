#!/usr/bin/env python3
"""The reference implementation's way of taking a CQL step, timed: PyTorch from Python, structured
as the original COG code's trainer (rlkit `CQLTrainer.train_from_torch`, avisingh599/cog), so
that `cog bench learner` can be compared with it on the same machine at the same moment (this
machine's speed moves with its neighbours; a ratio measured side by side does not).

What makes it "rlkit-style", and what our learner saves (issue 5):
  * every Q call takes (obs, action) and runs the whole network: the image encoder and the first
    fully connected layer's state part are recomputed for each action set (Q on the dataset
    actions, on the policy's new actions, and on the three CQL proposals, per Q network);
  * random-crop augmentation inside each network call (the original's image networks crop in
    their forward);
  * the targets and the proposal policies run with autograd on (the original detaches after);
  * each Q network is stepped by its own backward over the shared graph (`retain_graph=True`),
    then the policy; Polyak averaging one parameter at a time.
The settings are COG's as our learner runs them: batch 256, one uniform and one policy action per
state for the log-sum-exp at s and at s', twin Q, automatic entropy tuning, Adam.

Run (torch from PyPI in a virtual environment; the CPU wheel needs no GPU):
    python3 -m venv /tmp/pyref && /tmp/pyref/bin/pip install torch==2.11.0 numpy
    /tmp/pyref/bin/python scripts/bench_reference.py --obs state --threads 2
Prints the median milliseconds per CQL step, as `cog bench learner` does for ours.
"""

import argparse
import statistics
import time

import torch
from torch import nn

ACT = 8
STATE_DIM = 10  # as `cog bench learner` (learn::bench::BENCH_STATE_DIM)
BATCH = 256


def mlp(sizes):
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def random_crop(x, pad=4):
    """Per-image random crop of a zero-padded NCHW batch (the augmentation of the image networks)."""
    b, c, h, w = x.shape
    xp = nn.functional.pad(x, (pad, pad, pad, pad))
    oy = torch.randint(0, 2 * pad + 1, (b,))
    ox = torch.randint(0, 2 * pad + 1, (b,))
    rows = (oy[:, None] + torch.arange(h)[None, :])[:, None, :, None].expand(b, c, h, w + 2 * pad)
    xp = torch.gather(xp, 2, rows)
    cols = (ox[:, None] + torch.arange(w)[None, :])[:, None, None, :].expand(b, c, h, w)
    return torch.gather(xp, 3, cols)


class Encoder(nn.Module):
    """The paper's image network's convolutional part (Appendix A.2), 48x48x3 -> 2304."""

    def __init__(self):
        super().__init__()
        self.c = nn.ModuleList([nn.Conv2d(3, 16, 3, padding=1), nn.Conv2d(16, 16, 3, padding=1), nn.Conv2d(16, 16, 3, padding=1)])

    def forward(self, x):
        x = random_crop(x)
        for i, conv in enumerate(self.c):
            x = conv(x)
            if i < 2:
                x = nn.functional.max_pool2d(x, 2)
            x = torch.relu(x)
        return x.flatten(1)


class QNet(nn.Module):
    def __init__(self, pixels):
        super().__init__()
        self.enc = Encoder() if pixels else None
        f = 2304 if pixels else STATE_DIM
        self.fc = mlp([f + ACT, 1024, 512, 256, 1] if pixels else [f + ACT, 256, 256, 256, 1])

    def forward(self, obs, act):
        h = self.enc(obs) if self.enc is not None else obs
        return self.fc(torch.cat([h, act], 1))


class Policy(nn.Module):
    def __init__(self, pixels):
        super().__init__()
        self.enc = Encoder() if pixels else None
        f = 2304 if pixels else STATE_DIM
        hid = [1024, 512, 256] if pixels else [256, 256, 256]
        self.trunk = nn.Sequential(mlp([f] + hid), nn.ReLU())
        self.mean = nn.Linear(hid[-1], ACT)
        self.log_std = nn.Linear(hid[-1], ACT)

    def forward(self, obs):
        h = self.enc(obs) if self.enc is not None else obs
        h = self.trunk(h)
        mean, log_std = self.mean(h), self.log_std(h).clamp(-5, 2)
        std = log_std.exp()
        u = mean + std * torch.randn_like(mean)
        a = torch.tanh(u)
        logp = (-0.5 * ((u - mean) / std) ** 2 - log_std - 0.9189385332).sum(1, keepdim=True)
        logp = logp - torch.log(1 - a * a + 1e-6).sum(1, keepdim=True)
        return a, logp


class Trainer:
    def __init__(self, pixels):
        self.pi, self.q1, self.q2 = Policy(pixels), QNet(pixels), QNet(pixels)
        self.t1, self.t2 = QNet(pixels), QNet(pixels)
        self.t1.load_state_dict(self.q1.state_dict())
        self.t2.load_state_dict(self.q2.state_dict())
        self.log_alpha = torch.zeros(1, requires_grad=True)
        self.o_pi = torch.optim.Adam(self.pi.parameters(), lr=1e-4)
        self.o_q1 = torch.optim.Adam(self.q1.parameters(), lr=3e-4)
        self.o_q2 = torch.optim.Adam(self.q2.parameters(), lr=3e-4)
        self.o_alpha = torch.optim.Adam([self.log_alpha], lr=1e-4)
        self.mse = nn.MSELoss()

    def step(self, obs, act, rew, done, next_obs):
        new_a, logp = self.pi(obs)
        alpha_loss = -(self.log_alpha * (logp + -ACT).detach()).mean()
        self.o_alpha.zero_grad()
        alpha_loss.backward()
        self.o_alpha.step()
        alpha = self.log_alpha.exp()
        q_new = torch.min(self.q1(obs, new_a), self.q2(obs, new_a))
        policy_loss = (alpha * logp - q_new).mean()

        q1_pred, q2_pred = self.q1(obs, act), self.q2(obs, act)
        next_a, _ = self.pi(next_obs)
        self.pi(obs)  # the original draws this sample too and never uses it (its cost is the point)
        target = torch.min(self.t1(next_obs, next_a), self.t2(next_obs, next_a))
        y = (rew + (1.0 - done) * 0.99 * target).detach()
        q1_loss, q2_loss = self.mse(q1_pred, y), self.mse(q2_pred, y)

        rand_a = torch.empty(BATCH, ACT).uniform_(-1, 1)
        prop_curr_a, prop_curr_logp = self.pi(obs)
        prop_next_a, prop_next_logp = self.pi(next_obs)
        density = ACT * torch.log(torch.tensor(0.5))

        def cql(q, pred):
            cat = torch.cat([q(obs, rand_a) - density, q(obs, prop_next_a) - prop_next_logp.detach(),
                             q(obs, prop_curr_a) - prop_curr_logp.detach()], 1)
            return torch.logsumexp(cat, 1).mean() - pred.mean()

        q1_loss = q1_loss + cql(self.q1, q1_pred)
        q2_loss = q2_loss + cql(self.q2, q2_pred)
        # The original steps each optimiser right after its backward; PyTorch >= 1.5 refuses that
        # (the policy loss's graph holds the Q weights the Q step changed in place: the error in
        # the public code's issue threads). So: the Q backwards, the policy's gradients taken onto
        # its own parameters only (which skips the Q weight gradients the original's
        # `policy_loss.backward()` also computed: if anything this makes the reference faster),
        # then the three steps.
        for o in (self.o_q1, self.o_q2):
            o.zero_grad()
        q1_loss.backward(retain_graph=True)
        q2_loss.backward(retain_graph=True)
        params = list(self.pi.parameters())
        for p, g in zip(params, torch.autograd.grad(policy_loss, params)):
            p.grad = g
        for o in (self.o_q1, self.o_q2, self.o_pi):
            o.step()
        with torch.no_grad():
            for q, t in ((self.q1, self.t1), (self.q2, self.t2)):
                for p, tp in zip(q.parameters(), t.parameters()):
                    tp.data.copy_(tp.data * (1 - 0.005) + p.data * 0.005)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--obs", choices=["state", "pixels"], default="state")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=20)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    pixels = args.obs == "pixels"
    tr = Trainer(pixels)
    n = 4096
    if pixels:
        data_obs = torch.randint(0, 256, (n, 48, 48, 3), dtype=torch.uint8)
        data_next = torch.randint(0, 256, (n, 48, 48, 3), dtype=torch.uint8)
    else:
        data_obs, data_next = torch.rand(n, STATE_DIM) * 2 - 1, torch.rand(n, STATE_DIM) * 2 - 1
    data_act = torch.rand(n, ACT) * 1.8 - 0.9
    data_rew = (torch.rand(n, 1) < 0.1).float()

    def batch():
        i = torch.randint(0, n, (BATCH,))
        o, o2 = data_obs[i], data_next[i]
        if pixels:  # rlkit's replay buffer hands the trainer float images, NCHW
            o = o.float().div(255).permute(0, 3, 1, 2).contiguous()
            o2 = o2.float().div(255).permute(0, 3, 1, 2).contiguous()
        return o, data_act[i], data_rew[i], torch.zeros(BATCH, 1), o2

    for _ in range(3):
        tr.step(*batch())
    times = []
    for _ in range(args.steps):
        b = batch()
        t0 = time.perf_counter()
        tr.step(*b)
        times.append((time.perf_counter() - t0) * 1e3)
    print(f"| CQL (reference way, Python) | {args.obs} | {args.threads} | {statistics.median(times):.1f} |")


if __name__ == "__main__":
    main()
