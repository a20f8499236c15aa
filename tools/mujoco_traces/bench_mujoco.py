"""Env steps per second of gymnasium-robotics' Fetch tasks (and HalfCheetah-v5) on MuJoCo with random
actions and resets at episode ends: the side-by-side baseline for `agent bench env`.

    .venv/bin/python tools/mujoco_traces/bench_mujoco.py --env FetchPickAndPlace-v4 --steps 20000
"""
import argparse
import time

import gymnasium as gym
import gymnasium_robotics

gym.register_envs(gymnasium_robotics)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--env", default="FetchPickAndPlace-v4")
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args()
    env = gym.make(args.env)
    env.reset(seed=0)
    env.action_space.seed(0)
    start = time.perf_counter()
    for _ in range(args.steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    rate = args.steps / (time.perf_counter() - start)
    print(f"env: {args.env}")
    print(f"env_steps_per_sec: {rate:.0f}")


if __name__ == "__main__":
    main()
