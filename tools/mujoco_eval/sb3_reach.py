"""Stable-Baselines3's TD3 + HerReplayBuffer learns fetch_rapier/FetchReach-v4, and the learnt policy is
then scored in fetch_rapier and in gymnasium-robotics' MuJoCo FetchReach-v4.

    python tools/mujoco_eval/sb3_reach.py [--steps 12000] [--seed 0] [--episodes 100] [--save model.zip]

Kept out of .ci/run because it needs torch (a large install). Training uses SB3's own classes and the
registered env as any SB3 user would (`gym.make`, `HerReplayBuffer` calling the env's batched
`compute_reward`); evaluation runs the deterministic policy for `--episodes` episodes with seeds
`10**6 + i` in both simulators, success counted at the last step. The last lines are
`rapier_success_rate: X` and `mujoco_success_rate: X`.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import fetch_rapier  # noqa: F401  (registers fetch_rapier/FetchReach-v4)


def success_rate(model, env, episodes: int, seed: int) -> float:
    """Share of `episodes` seeded episodes that end within 5 cm of the goal."""
    successes = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        terminated = truncated = False
        while not (terminated or truncated):
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
        successes.append(float(info["is_success"]))
    return float(np.mean(successes))


def main() -> None:
    """Trains, evaluates in both simulators and prints the success rates."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=12000, help="environment steps to train")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=100, help="evaluation episodes in each simulator")
    parser.add_argument("--save", default=None, help="also save the SB3 model here")
    args = parser.parse_args()

    import torch
    from stable_baselines3 import TD3, HerReplayBuffer
    from stable_baselines3.common.noise import NormalActionNoise

    torch.set_num_threads(1)
    env = gym.make("fetch_rapier/FetchReach-v4")
    model = TD3(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_rate=1e-3,
        buffer_size=100_000,
        learning_starts=1000,
        batch_size=256,
        tau=0.05,
        gamma=0.95,
        action_noise=NormalActionNoise(np.zeros(4), 0.1 * np.ones(4)),
        policy_kwargs={"net_arch": [64, 64]},
        seed=args.seed,
        verbose=0,
    )
    start = time.perf_counter()
    model.learn(total_timesteps=args.steps)
    print(f"trained {args.steps} steps in {time.perf_counter() - start:.1f} s")
    if args.save:
        model.save(args.save)

    rapier = success_rate(model, gym.make("fetch_rapier/FetchReach-v4"), args.episodes, 10**6)
    import gymnasium_robotics  # noqa: F401  (registers the MuJoCo Fetch tasks)

    gym.register_envs(gymnasium_robotics)
    mujoco = success_rate(model, gym.make("FetchReach-v4"), args.episodes, 10**6)
    print(f"rapier_success_rate: {rapier:.3f}")
    print(f"mujoco_success_rate: {mujoco:.3f}")


if __name__ == "__main__":
    main()
