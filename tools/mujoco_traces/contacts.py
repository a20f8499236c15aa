"""The contacts MuJoCo makes while it replays one recorded Fetch trace: after each control step, every
contact between two geoms whose names contain the `--between` words (default: a finger and the object),
with its distance, position, normal and `condim`. For comparing how many points, and where, MuJoCo's
collision gives a pair with what rapier's manifolds give (docs/physics.md, "Contacts solved with the
weld").

    .venv/bin/python tools/mujoco_traces/contacts.py push_5 [--from 17] [--to 27] [--between finger object0]

The trace is one of `tests/data/mujoco/manifest.json`'s (its task, reset seed, object and goal); the actions
are its `.actions.csv`.
"""
import argparse
import csv
import json
import os
import sys

import mujoco
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import record  # noqa: E402  (the recorder's runner and names, next to this file)

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "data", "mujoco")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("trace", help="a trace name of tests/data/mujoco/manifest.json, e.g. push_5")
    parser.add_argument("--from", dest="first", type=int, default=1, help="first step to print")
    parser.add_argument("--to", dest="last", type=int, default=50, help="last step to print")
    parser.add_argument("--between", nargs=2, default=["finger", "object0"], metavar=("A", "B"),
                        help="words the two geom names contain")
    args = parser.parse_args()
    manifest = json.load(open(os.path.join(DATA, "manifest.json")))
    cases = [c for c in manifest if c["name"] == args.trace]
    if not cases:
        sys.exit(f"{args.trace}: not a trace of {os.path.join(DATA, 'manifest.json')}")
    case = cases[0]
    if case["env"] == "half-cheetah":
        sys.exit(f"{args.trace}: a half-cheetah trace; this tool replays Fetch traces")
    record.patch_gymnasium_robotics()
    runner = record.FetchRunner(case["env"])
    seed = int(case["description"].split("seed ")[-1]) if "seed " in case["description"] else 0
    runner.reset(seed, case.get("object"), case.get("goal"))
    with open(os.path.join(DATA, f"{case['name']}.actions.csv")) as f:
        actions = [[float(x) for x in row] for row in list(csv.reader(f))[1:]]
    m, d = runner.m, runner.d
    a, b = args.between
    for t, action in enumerate(actions, start=1):
        runner.step(action)
        if not args.first <= t <= args.last:
            continue
        for i in range(d.ncon):
            c = d.contact[i]
            g1 = record.name_of(m, mujoco.mjtObj.mjOBJ_GEOM, c.geom1) or f"#{c.geom1}"
            g2 = record.name_of(m, mujoco.mjtObj.mjOBJ_GEOM, c.geom2) or f"#{c.geom2}"
            if (a in g1 and b in g2) or (a in g2 and b in g1):
                print(f"step {t} {g1} {g2} dist {c.dist:.5f} pos {np.round(c.pos, 4)} "
                      f"normal {np.round(c.frame[:3], 3)} condim {c.dim}")


if __name__ == "__main__":
    main()
