"""Evaluates a policy trained by the `agent` binary in gymnasium-robotics' MuJoCo task.

    python tools/mujoco_eval/eval.py --run RUN_DIR [--checkpoint last|best] [--episodes 100] [--seed 0]
        [--rapier [--substeps N]] [--multiccd] [--elliptic] [--goal-z METRES]

The run folder is loaded by `fetch_rapier.load_policy` (the package's one loader: the agent crate's own
actor code): its last checkpoint, or with `--checkpoint best` the epoch whose evaluation scored highest
in training (chosen on those evaluation episodes; MuJoCo's episodes are fresh to it). The policy drives
MuJoCo's env of the run's task (`FetchReach-v4`, `FetchPush-v4`, `FetchPickAndPlace-v4`, `FetchSlide-v4`;
`HalfCheetah-v5` for a half-cheetah run). Episode i is reset
with seed `seed + i` and runs the task's 50 steps; success is `info["is_success"]` at the last step, as
`agent eval` counts it. Pick-and-place also prints the success by the goal's height above the table
(on the table, 0-0.15, 0.15-0.30, 0.30-0.45 m), as `agent eval` does. `--rapier` first runs the same
episodes in `fetch_rapier`'s env, with the physics the run trained in (`--substeps N`, a diagnosis, changes
its rapier steps per action), for a side-by-side line. The last line is `mujoco_success_rate: X`
(`mujoco_mean_return: X` for the half-cheetah).

`--multiccd` and `--elliptic` change two of MuJoCo's contact options for a diagnosis, never for a headline
number: multi-point convex collision (`mjENBL_MULTICCD`; by default a convex pair such as FetchSlide's
cylinder puck on its box table touches at one point, and the puck rests 6.5 mm deep and creeps) and the
elliptic friction cone (the default pyramidal one is weaker along diagonals). With both, MuJoCo's puck
slides as Coulomb friction says, as rapier's does (`tools/mujoco_traces/object_slide.py`).

`--goal-z METRES`, also a diagnosis, moves MuJoCo's goals that lie on the table (at its `height_offset`)
to that height: the goal's height is part of the observation, so a policy trained on goals at another
height reads an input it never saw. (Before the rapier tasks measured their own resting height, their slide
goals sat at the shapes' 0.42 m against MuJoCo's 0.4135; `--goal-z 0.42` showed that this was the whole
transfer gap of those policies.)
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import fetch_rapier

#: Goal heights above the table (m) that the success is broken down by, as `agent eval` prints them:
#: exactly on the table, then three bands up to gymnasium-robotics' 0.45 m (the last edge a hair above
#: 0.45, where float rounding can put a goal drawn just below it).
GOAL_HEIGHT_BANDS = [0.0, 0.001, 0.15, 0.30, 0.4501]


def run_episodes(env, policy, episodes: int, seed: int, goal_task: bool):
    """Returns, successes and goal heights above the table of `episodes` episodes."""
    returns, successes, heights = [], [], []
    height_offset = getattr(env.unwrapped, "height_offset", None)
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        if goal_task and height_offset is not None:
            heights.append(float(obs["desired_goal"][2] - height_offset))
        total, info = 0.0, {}
        while True:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            total += float(reward)
            if terminated or truncated:
                break
        returns.append(total)
        successes.append(float(info.get("is_success", 0.0)))
    return np.array(returns), np.array(successes), np.array(heights)


def height_bands(successes: np.ndarray, heights: np.ndarray) -> list[str]:
    """One line per goal-height band: its success rate and episode count."""
    lines = []
    for lo, hi in zip(GOAL_HEIGHT_BANDS[:-1], GOAL_HEIGHT_BANDS[1:]):
        inside = (heights >= lo) & (heights < hi)
        label = "goal on the table" if lo == 0.0 else f"goal {lo:.2f}-{min(hi, 0.45):.2f} m above the table"
        rate = successes[inside].mean() if inside.any() else float("nan")
        lines.append(f"{label}: success_rate {rate:.3f} over {int(inside.sum())} episodes")
    return lines


def rapier_env(policy, substeps: int | None = None):
    """`fetch_rapier`'s env of the policy's task, with the physics its run trained in; `substeps`, for a
    diagnosis, overrides the rapier steps per action it trained with."""
    physics = {}
    if policy.physics is not None:
        physics = {"physics": policy.physics, "contacts": policy.contacts, "substeps": policy.substeps}
    if substeps is not None:
        physics["substeps"] = substeps
    return gym.make(f"fetch_rapier/{policy.gym_id}", **physics)


def mujoco_env(policy, multiccd: bool = False, elliptic: bool = False):
    """gymnasium-robotics' MuJoCo env of the policy's task; `multiccd` and `elliptic` change two of MuJoCo's
    contact options, for a diagnosis: multi-point convex collision and the elliptic friction cone."""
    import gymnasium_robotics  # noqa: F401  (registers the MuJoCo Fetch tasks)

    gym.register_envs(gymnasium_robotics)
    env = gym.make(policy.gym_id)
    if multiccd or elliptic:
        import mujoco

        options = env.unwrapped.model.opt
        if multiccd:
            options.enableflags |= mujoco.mjtEnableBit.mjENBL_MULTICCD
        if elliptic:
            options.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    return env


class OnTableGoalHeight(gym.Wrapper):
    """Moves each episode's goal to height `z` where the task put it on the table (at `height_offset`)."""

    def __init__(self, env, z: float):
        super().__init__(env)
        self.z = z

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        u = self.env.unwrapped
        if abs(float(u.goal[2]) - float(u.height_offset)) < 1e-9:
            u.goal[2] = self.z
            obs = u._get_obs()
        return obs, info


def main() -> None:
    """Parses the flags, runs the episodes and prints the results."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", required=True, help="run folder with config.json and checkpoint.safetensors")
    parser.add_argument("--checkpoint", choices=["last", "best"], default="last",
                        help="where training stands (last) or the best-scoring epoch's policy (best)")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode; episode i uses seed + i")
    parser.add_argument("--rapier", action="store_true", help="also run the episodes in fetch_rapier's env")
    parser.add_argument("--multiccd", action="store_true", help="MuJoCo: multi-point convex collision (diagnosis)")
    parser.add_argument("--elliptic", action="store_true", help="MuJoCo: elliptic friction cones (diagnosis)")
    parser.add_argument("--substeps", type=int, metavar="N",
                        help="with --rapier: rapier steps per action instead of the run's (diagnosis)")
    parser.add_argument("--goal-z", type=float, metavar="METRES",
                        help="MuJoCo: on-table goals at this height instead of the task's (diagnosis)")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    if args.substeps is not None and (args.substeps < 1 or not args.rapier):
        parser.error(f"--substeps {args.substeps}: must be a positive integer, and applies with --rapier")
    if args.goal_z is not None and not 0.3 <= args.goal_z <= 0.6:
        parser.error(f"--goal-z {args.goal_z}: must lie between 0.3 and 0.6 m, near the table's top (0.4 m)")

    policy = fetch_rapier.load_policy(args.run, checkpoint=args.checkpoint)
    goal_task = policy.task != "half-cheetah"
    print(f"run: {args.run} ({policy.task}, MuJoCo id {policy.gym_id}, {args.checkpoint} checkpoint)")
    print(f"episodes: {args.episodes}, seeds {args.seed}..{args.seed + args.episodes - 1}")

    results = {}
    if args.rapier:
        if args.substeps is not None:
            print(f"rapier substeps: {args.substeps} (the run's {policy.substeps})")
        results["rapier"] = run_episodes(rapier_env(policy, args.substeps), policy, args.episodes, args.seed, goal_task)

    env = mujoco_env(policy, multiccd=args.multiccd, elliptic=args.elliptic)
    if args.multiccd or args.elliptic:
        print(f"mujoco contact options: multiccd {args.multiccd}, elliptic cones {args.elliptic}")
    if args.goal_z is not None:
        if not goal_task or not env.unwrapped.has_object:
            parser.error(f"--goal-z: a {policy.task} run has no goals on the table")
        env = OnTableGoalHeight(env, args.goal_z)
        print(f"mujoco on-table goals at z {args.goal_z:g} m (the task's {env.unwrapped.height_offset:.4f})")
    results["mujoco"] = run_episodes(env, policy, args.episodes, args.seed, goal_task)

    for name, (returns, successes, heights) in results.items():
        if goal_task and len(heights) and policy.task == "pick-place":
            for line in height_bands(successes, heights):
                print(f"{name} {line}")
        print(f"{name}_mean_return: {returns.mean():.3f}")
    for name, (returns, successes, heights) in results.items():
        if goal_task:
            print(f"{name}_success_rate: {successes.mean():.3f}")
    if not goal_task:
        print(f"mujoco_mean_return: {results['mujoco'][0].mean():.3f}")


if __name__ == "__main__":
    main()
