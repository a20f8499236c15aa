"""Environment steps per second from Python: fetch_rapier's single env, its native vector env of 16, and
gymnasium-robotics' MuJoCo env, side by side on this machine.

    python tools/mujoco_eval/bench.py [--env FetchPickAndPlace-v4] [--physics arm] [--steps 20000] [--vector-steps 4000]

Each env is made with gym.make / gym.make_vec (so with Gymnasium's wrappers), stepped with uniformly
random actions drawn beforehand, and reset when an episode ends (the vector env autoresets). A vector
step counts as 16 env steps. The vector env uses every core (`--threads` to change); the single envs
use one. The last three lines are `NAME_steps_per_sec: X`.
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np

import fetch_rapier


def time_single(env, steps: int, seed: int) -> float:
    """Steps per second of a single env over `steps` random steps."""
    actions = np.random.default_rng(seed).uniform(-1, 1, (steps, *env.action_space.shape)).astype(np.float32)
    env.reset(seed=seed)
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def time_vector(envs, steps: int, seed: int) -> float:
    """Env steps per second of a vector env over `steps` random vector steps."""
    actions = np.random.default_rng(seed).uniform(-1, 1, (steps, *envs.action_space.shape)).astype(np.float32)
    envs.reset(seed=seed)
    start = time.perf_counter()
    for a in actions:
        envs.step(a)
    return steps * envs.num_envs / (time.perf_counter() - start)


def main() -> None:
    """Runs the three timings and prints them."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="FetchPickAndPlace-v4", help="Gymnasium id without namespace")
    parser.add_argument("--steps", type=int, default=20000, help="steps of each single env")
    parser.add_argument("--mujoco-steps", type=int, default=5000, help="steps of the MuJoCo env")
    parser.add_argument("--vector-steps", type=int, default=4000, help="steps of the vector env (x 16 env steps)")
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--threads", type=int, default=None, help="threads of the vector env [all cores]")
    parser.add_argument("--physics", default="arm", choices=["arm", "single-body"], help="fetch_rapier's physics model [arm]")
    args = parser.parse_args()

    print(f"cores: {os.cpu_count()}, fetch_rapier physics: {args.physics}")
    single = time_single(gym.make(f"fetch_rapier/{args.env}", physics=args.physics), args.steps, 0)
    vector_env = gym.make_vec(f"fetch_rapier/{args.env}", num_envs=args.num_envs, threads=args.threads, physics=args.physics)
    vector = time_vector(vector_env, args.vector_steps, 0)

    import gymnasium_robotics  # noqa: F401  (registers the MuJoCo Fetch tasks)

    gym.register_envs(gymnasium_robotics)
    mujoco = time_single(gym.make(args.env), args.mujoco_steps, 0)
    print(f"fetch_rapier single env: {single:.0f} steps/s ({single / mujoco:.1f}x MuJoCo)")
    print(f"fetch_rapier vector env of {args.num_envs} on {vector_env.unwrapped.threads} threads: "
          f"{vector:.0f} steps/s ({vector / mujoco:.1f}x MuJoCo)")
    print(f"gymnasium-robotics MuJoCo {args.env}: {mujoco:.0f} steps/s")
    print(f"rapier_single_steps_per_sec: {single:.0f}")
    print(f"rapier_vector{args.num_envs}_steps_per_sec: {vector:.0f}")
    print(f"mujoco_single_steps_per_sec: {mujoco:.0f}")


if __name__ == "__main__":
    main()
