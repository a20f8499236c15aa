"""Compares a slide (or push) policy's strikes in MuJoCo and here, on the same actions.

    python tools/mujoco_eval/strike.py --run RUN_DIR [--episodes 100] [--seed 0] [--puck-reset rapier]

Episode i runs the run's policy in gymnasium-robotics' task (reset with seed `seed + i`) and replays the
same actions, open loop, in `fetch_rapier`'s env with the physics the run trained in, reset to MuJoCo's
object position and goal. The strike is the first step at which MuJoCo's object has moved 1 cm; its
launch velocity is the object's mean velocity over the two steps after it (80 ms). Printed, as medians
over the episodes with a strike: the launch speed in each simulator and their ratio (with its quartiles),
the launch direction here minus MuJoCo's, the ratio of the distances travelled over the next 10 steps,
the success of both rollouts, and the end distance between the two objects. So a closed-loop transfer
gap can be split into the strike and the slide after it, on the states the policy itself visits.

`--puck-reset rapier` resets MuJoCo's object as `fetch_rapier` does (z 0.42 m, upright, at rest; MuJoCo's
starts settled from its setup steps) before the policy's first action, to measure whether the start
matters. The last line is `open_loop_end_distance_median_m: X`.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import fetch_rapier
from eval import rapier_env  # this folder's eval.py: the run's physics, as its --rapier line uses

#: Seconds per env step in both simulators' Fetch tasks.
STEP_S = 0.04


def reset_like_rapier(env) -> dict:
    """Puts MuJoCo's object where fetch_rapier's reset does: 0.42 m high, upright, at rest."""
    import mujoco

    u = env.unwrapped
    qpos = u._utils.get_joint_qpos(u.model, u.data, "object0:joint").copy()
    qpos[2] = 0.42
    qpos[3:] = [1.0, 0.0, 0.0, 0.0]
    u._utils.set_joint_qpos(u.model, u.data, "object0:joint", qpos)
    u._utils.set_joint_qvel(u.model, u.data, "object0:joint", np.zeros(6))
    mujoco.mj_forward(u.model, u.data)
    return u._get_obs()


def main() -> None:
    """Parses the flags, runs the episodes in both simulators and prints the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", required=True, help="run folder with config.json and checkpoint.safetensors")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode; episode i uses seed + i")
    parser.add_argument("--puck-reset", choices=["mujoco", "rapier"], default="mujoco",
                        help="where MuJoCo's object starts: its own settled reset, or fetch_rapier's")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")

    policy = fetch_rapier.load_policy(args.run)
    if policy.task not in ("slide", "push"):
        parser.error(f"--run {args.run}: a {policy.task} run; strikes are measured for slide and push")
    import gymnasium_robotics  # noqa: F401  (registers the MuJoCo Fetch tasks)

    gym.register_envs(gymnasium_robotics)
    mujoco_env = gym.make(policy.gym_id)
    rapier = rapier_env(policy)

    strikes, successes, end_distances = [], [], []
    for i in range(args.episodes):
        obs_m, _ = mujoco_env.reset(seed=args.seed + i)
        if args.puck_reset == "rapier":
            obs_m = reset_like_rapier(mujoco_env)
        start = {"object_xy": [float(x) for x in obs_m["observation"][3:5]],
                 "goal": [float(x) for x in obs_m["desired_goal"]]}
        obs_r, _ = rapier.reset(seed=args.seed + i, options=start)
        path_m, path_r = [obs_m["observation"][3:5]], [obs_r["observation"][3:5]]
        info_m, info_r = {}, {}
        for _ in range(mujoco_env.spec.max_episode_steps):
            action = policy(obs_m)
            obs_m, _, _, _, info_m = mujoco_env.step(action)
            obs_r, _, _, _, info_r = rapier.step(action)
            path_m.append(obs_m["observation"][3:5])
            path_r.append(obs_r["observation"][3:5])
        path_m, path_r = np.array(path_m), np.array(path_r)
        successes.append((float(info_m.get("is_success", 0.0)), float(info_r.get("is_success", 0.0))))
        end_distances.append(float(np.linalg.norm(path_m[-1] - path_r[-1])))
        moved = np.linalg.norm(path_m - path_m[0], axis=1) > 0.01
        last = len(path_m) - 1
        s = int(np.argmax(moved))
        if not moved[s] or s + 2 > last:
            continue
        v_m = (path_m[s + 2] - path_m[s]) / (2 * STEP_S)
        v_r = (path_r[s + 2] - path_r[s]) / (2 * STEP_S)
        later = min(s + 12, last)
        travel_m = np.linalg.norm(path_m[later] - path_m[s + 2])
        travel_r = np.linalg.norm(path_r[later] - path_r[s + 2])
        turn = np.degrees(np.arctan2(v_r[1], v_r[0]) - np.arctan2(v_m[1], v_m[0]))
        turn = (turn + 180.0) % 360.0 - 180.0
        strikes.append((np.linalg.norm(v_m), np.linalg.norm(v_r), turn, travel_m, travel_r))

    success = np.array(successes)
    print(f"run: {args.run} ({policy.task}, MuJoCo id {policy.gym_id}), episodes {args.episodes}, "
          f"seeds {args.seed}..{args.seed + args.episodes - 1}, puck reset: {args.puck_reset}")
    print(f"mujoco_success_rate: {success[:, 0].mean():.3f}")
    print(f"rapier_same_actions_success_rate: {success[:, 1].mean():.3f}")
    if strikes:
        r = np.array(strikes)
        ratio = r[:, 1] / r[:, 0]
        moving = r[:, 3] > 1e-3
        print(f"episodes with a strike: {len(r)}")
        print(f"launch speed median: mujoco {np.median(r[:, 0]):.3f} m/s, rapier {np.median(r[:, 1]):.3f} m/s; "
              f"ratio rapier/mujoco median {np.median(ratio):.3f} (quartiles {np.percentile(ratio, 25):.3f}, "
              f"{np.percentile(ratio, 75):.3f})")
        print(f"launch direction rapier minus mujoco: median {np.median(r[:, 2]):.2f} deg (quartiles "
              f"{np.percentile(r[:, 2], 25):.2f}, {np.percentile(r[:, 2], 75):.2f})")
        if moving.any():
            print(f"distance over the next 10 steps, rapier/mujoco: median "
                  f"{np.median(r[moving, 4] / r[moving, 3]):.3f}")
    print(f"open_loop_end_distance_median_m: {np.median(end_distances):.4f}")


if __name__ == "__main__":
    main()
