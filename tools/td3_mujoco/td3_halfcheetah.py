"""TD3 trained in MuJoCo's HalfCheetah-v5 with PyTorch, written as a run folder that `agent` loads.

The algorithm is sfujim/TD3's `TD3.py` (Fujimoto et al. 2018, MIT licence) with its `main.py` protocol:
25,000 uniform random steps, then one update per step at batch 256, exploration noise 0.1, target policy
noise 0.2 clipped at 0.5, the actor and targets updated every 2nd step with tau 0.005, discount 0.99, and an
evaluation of 10 noise-free episodes every 5,000 steps. Its networks are `agent`'s (256-256 ReLU, tanh
actor; sfujim/TD3's sizes) and so are its hyper-parameters, read from `--config`, a half-cheetah run's
`config.json` written by `agent half-cheetah`.

It writes `--out` as `agent` writes a run folder: `config.json` (the one given), `progress.csv` (one row
per evaluation, `agent`'s columns) and `checkpoint.safetensors` (networks and Adam moments, named and
laid out as docs/checkpoint-format.md says), so that the policy trained here in MuJoCo is scored in the
rapier half-cheetah by `agent eval --run OUT` and in MuJoCo by `tools/mujoco_eval/eval.py --run OUT`.

    python -m venv .venv && .venv/bin/pip install -r tools/td3_mujoco/requirements.txt
    .venv/bin/python tools/td3_mujoco/td3_halfcheetah.py --config RUN/config.json --seed 0 --out OUT
"""

import argparse
import copy
import csv
import json
import os
import sys
import time

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from safetensors.torch import save_file


class Actor(nn.Module):
    def __init__(self, state_dim, action_dim, hidden, max_action):
        super().__init__()
        self.l1 = nn.Linear(state_dim, hidden[0])
        self.l2 = nn.Linear(hidden[0], hidden[1])
        self.l3 = nn.Linear(hidden[1], action_dim)
        self.max_action = max_action

    def forward(self, state):
        a = F.relu(self.l1(state))
        a = F.relu(self.l2(a))
        return self.max_action * torch.tanh(self.l3(a))


class Critic(nn.Module):
    """One Q network; TD3's twin is a second instance (`agent`'s critic1 and critic2)."""

    def __init__(self, state_dim, action_dim, hidden):
        super().__init__()
        self.l1 = nn.Linear(state_dim + action_dim, hidden[0])
        self.l2 = nn.Linear(hidden[0], hidden[1])
        self.l3 = nn.Linear(hidden[1], 1)

    def forward(self, state, action):
        q = F.relu(self.l1(torch.cat([state, action], 1)))
        q = F.relu(self.l2(q))
        return self.l3(q)


class TD3:
    def __init__(self, state_dim, action_dim, c):
        self.max_action = c["max_action"]
        self.actor = Actor(state_dim, action_dim, c["hidden"], self.max_action)
        self.actor_target = copy.deepcopy(self.actor)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=c["actor_lr"])
        self.critic1, self.critic2 = Critic(state_dim, action_dim, c["hidden"]), Critic(state_dim, action_dim, c["hidden"])
        self.critic1_target, self.critic2_target = copy.deepcopy(self.critic1), copy.deepcopy(self.critic2)
        self.critic1_optimizer = torch.optim.Adam(self.critic1.parameters(), lr=c["critic_lr"])
        self.critic2_optimizer = torch.optim.Adam(self.critic2.parameters(), lr=c["critic_lr"])
        self.discount, self.tau = c["discount"], c["tau"]
        self.policy_noise, self.noise_clip, self.policy_freq = c["policy_noise"], c["noise_clip"], c["policy_delay"]
        self.total_it = 0

    def select_action(self, state):
        with torch.no_grad():
            return self.actor(torch.as_tensor(state, dtype=torch.float32).reshape(1, -1)).numpy().flatten()

    def train(self, buffer, batch_size):
        self.total_it += 1
        state, action, next_state, reward, not_done = buffer.sample(batch_size)
        with torch.no_grad():
            noise = (torch.randn_like(action) * self.policy_noise).clamp(-self.noise_clip, self.noise_clip)
            next_action = (self.actor_target(next_state) + noise).clamp(-self.max_action, self.max_action)
            target_q = torch.min(self.critic1_target(next_state, next_action), self.critic2_target(next_state, next_action))
            target_q = reward + not_done * self.discount * target_q
        q1, q2 = self.critic1(state, action), self.critic2(state, action)
        critic_loss = F.mse_loss(q1, target_q) + F.mse_loss(q2, target_q)
        self.critic1_optimizer.zero_grad()
        self.critic2_optimizer.zero_grad()
        critic_loss.backward()
        self.critic1_optimizer.step()
        self.critic2_optimizer.step()
        actor_loss = None
        if self.total_it % self.policy_freq == 0:
            actor_loss = -self.critic1(state, self.actor(state)).mean()
            self.actor_optimizer.zero_grad()
            actor_loss.backward()
            self.actor_optimizer.step()
            for net, target in [(self.critic1, self.critic1_target), (self.critic2, self.critic2_target),
                                (self.actor, self.actor_target)]:
                for p, tp in zip(net.parameters(), target.parameters()):
                    tp.data.copy_(self.tau * p.data + (1 - self.tau) * tp.data)
        return critic_loss.item(), None if actor_loss is None else actor_loss.item(), q1.mean().item()


class ReplayBuffer:
    def __init__(self, state_dim, action_dim, size, rng):
        self.size, self.ptr, self.len, self.rng = size, 0, 0, rng
        self.state, self.next_state = np.zeros((size, state_dim), np.float32), np.zeros((size, state_dim), np.float32)
        self.action, self.reward = np.zeros((size, action_dim), np.float32), np.zeros((size, 1), np.float32)
        self.not_done = np.zeros((size, 1), np.float32)

    def add(self, s, a, s2, r, done):
        i = self.ptr
        self.state[i], self.action[i], self.next_state[i], self.reward[i], self.not_done[i] = s, a, s2, r, 1.0 - done
        self.ptr, self.len = (i + 1) % self.size, min(self.len + 1, self.size)

    def sample(self, n):
        idx = self.rng.integers(0, self.len, size=n)
        return tuple(torch.from_numpy(x[idx]) for x in (self.state, self.action, self.next_state, self.reward, self.not_done))


def evaluate(policy, seed, episodes=10):
    """Mean return of `episodes` noise-free episodes (sfujim/TD3's `eval_policy`: seeds `seed + 100 + i`)."""
    env, total = gym.make("HalfCheetah-v5"), 0.0
    for i in range(episodes):
        state, _ = env.reset(seed=seed + 100 + i)
        done = False
        while not done:
            state, reward, terminated, truncated, _ = env.step(policy.select_action(state))
            total += reward
            done = terminated or truncated
    return total / episodes


def adam_moments(optimizer, net):
    """Adam's first and second moments flat, in the order of the net's parameters, and its step count."""
    m, v, step = [], [], 0
    for p in net.parameters():
        state = optimizer.state[p]
        if not state:  # before the first update
            m.append(torch.zeros(p.numel()))
            v.append(torch.zeros(p.numel()))
            continue
        m.append(state["exp_avg"].flatten())
        v.append(state["exp_avg_sq"].flatten())
        step = int(state["step"])
    return torch.cat(m).contiguous(), torch.cat(v).contiguous(), step


def save_checkpoint(path, policy, config_text, env_steps, evaluations):
    tensors, metadata = {}, {"config": config_text, "total_it": str(policy.total_it), "env_steps": str(env_steps),
                             "epoch": str(evaluations), "episodes": "0", "updates": str(policy.total_it)}
    for name in ["actor", "actor_target", "critic1", "critic1_target", "critic2", "critic2_target"]:
        for key, value in getattr(policy, name).state_dict().items():
            tensors[f"{name}.{key}"] = value.detach().contiguous()
    for name in ["actor", "critic1", "critic2"]:
        m, v, step = adam_moments(getattr(policy, f"{name}_optimizer"), getattr(policy, name))
        tensors[f"adam.{name}.m"], tensors[f"adam.{name}.v"] = m, v
        metadata[f"adam.{name}.step"] = str(step)
    save_file(tensors, path + ".tmp", metadata=metadata)
    os.replace(path + ".tmp", path)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", required=True, help="a half-cheetah run's config.json (agent half-cheetah)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True, help="run folder to write (must not exist)")
    parser.add_argument("--threads", type=int, default=1, help="PyTorch threads (1)")
    args = parser.parse_args()
    with open(args.config) as f:
        config_text = f.read()
    config = json.loads(config_text)
    if config.get("task") != "half-cheetah":
        print(f"error: {args.config}: not a half-cheetah run's config (task {config.get('task')!r})", file=sys.stderr)
        return 1
    if os.path.exists(args.out):
        print(f"error: {args.out}: exists; give a new folder", file=sys.stderr)
        return 1
    os.makedirs(args.out)
    config["seed"] = args.seed
    config_text = json.dumps(config, indent=2)
    with open(os.path.join(args.out, "config.json"), "w") as f:
        f.write(config_text)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    env = gym.make("HalfCheetah-v5")
    env.action_space.seed(args.seed)
    state_dim, action_dim = env.observation_space.shape[0], env.action_space.shape[0]
    c = config["td3"]
    policy = TD3(state_dim, action_dim, c)
    buffer = ReplayBuffer(state_dim, action_dim, config["buffer_size"], rng)
    steps, random_steps, eval_every = config["steps"], config["random_steps"], config["eval_every"]
    batch, noise = config["batch_size"], c["exploration_noise"] * c["max_action"]
    start, losses, evaluations = time.perf_counter(), [], 0
    out_csv = open(os.path.join(args.out, "progress.csv"), "w", newline="")
    writer = csv.writer(out_csv)
    writer.writerow(["epoch", "env_steps", "updates", "success_rate", "mean_return", "critic_loss", "actor_loss",
                     "mean_q", "wall_s"])
    state, _ = env.reset(seed=args.seed)
    for t in range(1, steps + 1):
        if t <= random_steps:
            action = env.action_space.sample()
        else:
            action = (policy.select_action(state) + rng.normal(0, noise, size=action_dim)).clip(-c["max_action"], c["max_action"])
        next_state, reward, terminated, truncated, _ = env.step(action)
        buffer.add(state, action, next_state, reward, float(terminated))
        state = next_state
        if terminated or truncated:
            state, _ = env.reset()
        if t > random_steps:
            losses.append(policy.train(buffer, batch))
        if t % eval_every == 0:
            evaluations += 1
            ret = evaluate(policy, args.seed)
            critic = np.mean([x[0] for x in losses]) if losses else ""
            actor_l = [x[1] for x in losses if x[1] is not None]
            writer.writerow([evaluations, t, policy.total_it, "", ret, critic, np.mean(actor_l) if actor_l else "",
                             np.mean([x[2] for x in losses]) if losses else "", time.perf_counter() - start])
            out_csv.flush()
            losses = []
            save_checkpoint(os.path.join(args.out, "checkpoint.safetensors"), policy, config_text, t, evaluations)
            print(f"steps {t} mean_return {ret:.1f} wall {time.perf_counter() - start:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
