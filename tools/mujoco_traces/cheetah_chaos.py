"""How long MuJoCo follows its own half-cheetah traces when it replays their actions as the CSV holds them.

Each trace of `tests/data/mujoco/manifest.json` with env `half-cheetah` is replayed in MuJoCo's
HalfCheetah-v5 from the trace's first state, open loop, twice: with the actions as `*.actions.csv` prints them
(9 significant digits) and rounded to float32, as `agent crosscheck` feeds them to the rapier half-cheetah.
It prints the steps until a leg joint is more than 0.05 rad from the trace (`agent crosscheck`'s "tracked"
column) and the final x. A trace that MuJoCo itself leaves after N steps under that rounding is chaotic from
there on: no simulator can follow it further from the printed actions.

    .venv/bin/python tools/mujoco_traces/cheetah_chaos.py [--data tests/data/mujoco]
"""

import argparse
import json
import os

import gymnasium as gym
import numpy as np

TOLERANCE = 0.05


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default="tests/data/mujoco")
    args = ap.parse_args()
    with open(os.path.join(args.data, "manifest.json")) as f:
        manifest = [e for e in json.load(f) if e["env"] == "half-cheetah"]
    print("| trace | steps | MuJoCo follows itself, CSV actions | float32 actions | final x, float32 / trace |")
    print("| --- | --- | --- | --- | --- |")
    for e in manifest:
        actions = np.loadtxt(os.path.join(args.data, f"{e['name']}.actions.csv"), delimiter=",", skiprows=1, ndmin=2)
        trace = np.loadtxt(os.path.join(args.data, f"{e['name']}.trace.csv"), delimiter=",", skiprows=1, ndmin=2)
        # Trace columns: t, obs_0..obs_16 (qpos[1:], qvel), reward, x.
        qpos0 = np.concatenate([[trace[0, -1]], trace[0, 1:9]])
        qvel0 = trace[0, 9:18]
        results = []
        for a_all in (actions, actions.astype(np.float32).astype(np.float64)):
            env = gym.make("HalfCheetah-v5", reset_noise_scale=0.0)
            u = env.unwrapped
            env.reset(seed=0)
            u.set_state(qpos0, qvel0)
            tracked = len(a_all)
            for t, a in enumerate(a_all):
                o, *_ = u.step(a)
                if tracked == len(a_all) and np.abs(o[2:8] - trace[t + 1, 3:9]).max() > TOLERANCE:
                    tracked = t
            results.append((tracked, float(u.data.qpos[0])))
        print(f"| {e['name']} | {len(actions)} | {results[0][0]} | {results[1][0]} | {results[1][1]:.2f} / {trace[-1, -1]:.2f} |")


if __name__ == "__main__":
    main()
