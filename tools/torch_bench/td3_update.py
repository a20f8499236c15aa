"""TD3 updates per second in PyTorch on CPU: the side-by-side baseline for `agent bench updates`.

The update is sfujim/TD3's `TD3.train` (twin critics in one module with one Adam, target policy
smoothing, actor and Polyak updates every 2nd call) at the shapes `agent bench updates` uses:
input 28 (FetchPickAndPlace observation 25 + goal 3), action 4, hidden 256x256, random data.

    .venv/bin/python tools/torch_bench/td3_update.py --batch 256 --threads 2
"""
import argparse
import copy
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


class Actor(nn.Module):
    def __init__(self, obs_dim, action_dim, hidden):
        super().__init__()
        self.l1, self.l2, self.l3 = nn.Linear(obs_dim, hidden), nn.Linear(hidden, hidden), nn.Linear(hidden, action_dim)

    def forward(self, s):
        return torch.tanh(self.l3(F.relu(self.l2(F.relu(self.l1(s))))))


class Critic(nn.Module):
    def __init__(self, obs_dim, action_dim, hidden):
        super().__init__()
        self.q1 = nn.Sequential(nn.Linear(obs_dim + action_dim, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1))
        self.q2 = copy.deepcopy(self.q1)
        for m in self.q2:
            if isinstance(m, nn.Linear):
                m.reset_parameters()

    def forward(self, s, a):
        sa = torch.cat([s, a], 1)
        return self.q1(sa), self.q2(sa)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--obs-dim", type=int, default=28)
    parser.add_argument("--action-dim", type=int, default=4)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    actor = Actor(args.obs_dim, args.action_dim, 256)
    critic = Critic(args.obs_dim, args.action_dim, 256)
    actor_t, critic_t = copy.deepcopy(actor), copy.deepcopy(critic)
    actor_opt = torch.optim.Adam(actor.parameters(), lr=3e-4)
    critic_opt = torch.optim.Adam(critic.parameters(), lr=3e-4)
    n = args.batch
    s, s2 = torch.randn(n, args.obs_dim), torch.randn(n, args.obs_dim)
    a = torch.rand(n, args.action_dim) * 2 - 1
    r, not_done = torch.randn(n, 1), torch.ones(n, 1)
    total_it = 0

    def update():
        nonlocal total_it
        total_it += 1
        with torch.no_grad():
            noise = (torch.randn_like(a) * 0.2).clamp(-0.5, 0.5)
            a2 = (actor_t(s2) + noise).clamp(-1, 1)
            q1_t, q2_t = critic_t(s2, a2)
            y = r + not_done * 0.99 * torch.min(q1_t, q2_t)
        q1, q2 = critic(s, a)
        critic_loss = F.mse_loss(q1, y) + F.mse_loss(q2, y)
        critic_opt.zero_grad()
        critic_loss.backward()
        critic_opt.step()
        if total_it % 2 == 0:
            actor_loss = -critic.q1(torch.cat([s, actor(s)], 1)).mean()
            actor_opt.zero_grad()
            actor_loss.backward()
            actor_opt.step()
            with torch.no_grad():
                for net, target in ((critic, critic_t), (actor, actor_t)):
                    for p, tp in zip(net.parameters(), target.parameters()):
                        tp.mul_(0.995).add_(p, alpha=0.005)

    for _ in range(20):
        update()
    start, count = time.perf_counter(), 0
    while time.perf_counter() - start < args.seconds or count < 10:
        update()
        count += 1
    rate = count / (time.perf_counter() - start)
    print(f"torch: {torch.__version__}")
    print(f"batch: {n}")
    print(f"threads: {args.threads}")
    print(f"updates_per_sec: {rate:.1f}")


if __name__ == "__main__":
    main()
