"""What a goal task gives a learner before it has learned anything, in MuJoCo's env and in rapier's.

    python tools/mujoco_eval/random_play.py [--env FetchPush-v4] [--episodes 300] [--eval-episodes 100]

For episodes 0..N-1 (`env.reset(seed=i)`), uniform random actions for the task's 50 steps (one generator,
seed 0, shared by both envs): how often the object moved more than 1 cm, its mean displacement and how
many episodes ended in success. Then, over the trainer's evaluation seeds (2^40 + i), and over seeds
0..N-1, how many episodes start with the object already within 5 cm of its goal, which a policy that
leaves the object alone counts as successes.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import gymnasium_robotics
import numpy as np

import fetch_rapier  # noqa: F401  (registers fetch_rapier/...)

gym.register_envs(gymnasium_robotics)

#: The first evaluation seed of the `agent` trainer (`EVAL_SEED_BASE` in agent/src/train/goal.rs).
EVAL_SEED_BASE = 1 << 40


def random_play(env: gym.Env, episodes: int) -> str:
    rng = np.random.default_rng(0)
    displacement, successes = [], 0
    for i in range(episodes):
        obs, _ = env.reset(seed=i)
        start = obs["achieved_goal"].copy()
        for _ in range(env.spec.max_episode_steps):
            obs, _, _, _, info = env.step(rng.uniform(-1.0, 1.0, 4).astype(np.float32))
        displacement.append(np.linalg.norm(obs["achieved_goal"] - start))
        successes += bool(info["is_success"])
    d = np.array(displacement)
    return (f"moved > 1 cm in {int((d > 0.01).sum())}/{episodes}, mean displacement {100 * d.mean():.2f} cm, "
            f"success {successes}/{episodes}")


def solved_at_reset(env: gym.Env, seeds) -> int:
    solved = 0
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        solved += bool(np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"]) < 0.05)
    return solved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="FetchPush-v4", help="gymnasium-robotics id")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--eval-episodes", type=int, default=100)
    args = parser.parse_args()
    for name in (args.env, f"fetch_rapier/{args.env}"):
        env = gym.make(name)
        print(f"{name}: random play: {random_play(env, args.episodes)}")
        at_eval = solved_at_reset(env, range(EVAL_SEED_BASE, EVAL_SEED_BASE + args.eval_episodes))
        at_train = solved_at_reset(env, range(args.episodes))
        print(f"{name}: within 5 cm at reset: {at_eval}/{args.eval_episodes} evaluation seeds, "
              f"{at_train}/{args.episodes} seeds from 0")


if __name__ == "__main__":
    main()
