"""The scripted push (or pick-and-place) expert of `record.py` from the same starts in MuJoCo and in
fetch_rapier, episode by episode, to see where and how the two physics part.

    .venv/bin/python tools/mujoco_traces/expert_side_by_side.py [--env push] [--episodes 200] [--contacts rapier with-weld]

Each episode starts from MuJoCo's reset with seed `i` (block and goal), given to fetch_rapier's env through
`reset(options={"object_xy": ..., "goal": ...})`. Per physics it prints the success rate, and for every
episode that fails in any of them one line: success, the block's largest tilt (roll or pitch, rad), its
lowest height relative to its rest height (mm) and its final distance to the goal (mm). The last line is
`CONTACTS success_rate: X` per fetch_rapier contact solve, after `mujoco success_rate: X`.
"""
import argparse

import gymnasium as gym
import numpy as np

import fetch_rapier  # noqa: F401  (registers the fetch_rapier ids)
import record

OBJECT_ROT = slice(11, 14)  # the block's Euler angles in the Fetch observation


def run(env, reset, expert, steps=record.FETCH_STEPS):
    """Runs `expert` for `steps` steps after `reset(env)`: (success, max tilt, lowest z, final goal distance)."""
    o = reset(env)
    tilt, low = 0.0, float(o["observation"][5])
    info = {"is_success": 0.0}
    for t in range(steps):
        o, _, _, _, info = env.step(expert(o, t).astype(np.float32))
        roll, pitch, _ = o["observation"][OBJECT_ROT]
        tilt = max(tilt, abs(float(roll)), abs(float(pitch)))
        low = min(low, float(o["observation"][5]))
    distance = float(np.linalg.norm(o["achieved_goal"] - o["desired_goal"]))
    return bool(info["is_success"]), tilt, low, distance


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="push", choices=["push", "pick-place"])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--contacts", nargs="+", default=["rapier", "with-weld"], choices=["rapier", "with-weld"])
    args = parser.parse_args()
    expert_cls = record.ExpertPush if args.env == "push" else record.ExpertPick
    mujoco_runner = record.FetchRunner(args.env)
    rapier = {c: gym.make(f"fetch_rapier/{mujoco_runner.gym_id}", contacts=c).unwrapped for c in args.contacts}
    names = ["mujoco"] + args.contacts
    results = {n: [] for n in names}
    for seed in range(args.episodes):
        mujoco_runner.reset(seed)
        obj_xy, goal = mujoco_runner.actual_start()
        rest = None
        for name in names:
            if name == "mujoco":
                env, reset = mujoco_runner.u, lambda e, s=seed: mujoco_runner.reset(s)
            else:
                options = {"object_xy": tuple(obj_xy), "goal": tuple(goal)}
                env, reset = rapier[name], lambda e, o=options: e.reset(seed=0, options=o)[0]
            if rest is None:
                rest = float(reset(env)["observation"][5])
            results[name].append(run(env, reset, expert_cls()))
        if not all(results[n][-1][0] for n in names):
            row = "  ".join(
                f"{n}: {'ok  ' if s else 'miss'} tilt {t:.2f} low {1000 * (z - rest):+6.1f} left {1000 * d:5.1f}"
                for n, (s, t, z, d) in ((n, results[n][-1]) for n in names)
            )
            print(f"seed {seed:3d}  {row}", flush=True)
    for name in names:
        print(f"{name} success_rate: {np.mean([r[0] for r in results[name]]):.3f}")


if __name__ == "__main__":
    main()
