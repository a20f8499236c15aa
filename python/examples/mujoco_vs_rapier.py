"""The same learner, seeds and settings in MuJoCo's Fetch task and in rapier's: the strongest physics check
there is, since a policy can only learn what its simulator teaches.

For each seed it trains ``fetch_rapier.train(task, seed=S, **settings)`` on rapier's task and on the
gymnasium-robotics task (``env="FetchPush-v4"``), then prints their success rates epoch by epoch::

    python mujoco_vs_rapier.py push --seeds 0 1 2 --set epochs=8 --out runs/push

The run folders are ``OUT/rapier/seed-S`` and ``OUT/mujoco/seed-S``; ``agent plot OUT/*/seed-*`` draws both
curves with their bands (the runs differ by their ``env``). Requires the MuJoCo side of
``tools/mujoco_eval/requirements.txt`` (mujoco, gymnasium-robotics) besides the ``fetch_rapier`` package.
"""

from __future__ import annotations

import argparse
import csv
import pathlib

import gymnasium as gym
import gymnasium_robotics

import fetch_rapier

gym.register_envs(gymnasium_robotics)

def success_by_epoch(run: pathlib.Path) -> list[float]:
    """The ``success_rate`` column of a run's ``progress.csv``."""
    with open(run / "progress.csv", newline="") as f:
        return [float(row["success_rate"]) for row in csv.DictReader(f)]


def compare(task: str, seeds: list[int], out: pathlib.Path, settings: dict) -> dict[str, list[list[float]]]:
    """Trains each seed in both simulators; returns each one's success curves, one per seed."""
    curves: dict[str, list[list[float]]] = {"rapier": [], "mujoco": []}
    for seed in seeds:
        for simulator, env in (("rapier", None), ("mujoco", fetch_rapier.GYM_IDS[task])):
            run = fetch_rapier.train(task, env=env, seed=seed, out=out / simulator / f"seed-{seed}", **settings)
            curves[simulator].append(success_by_epoch(run))
    return curves


def table(curves: dict[str, list[list[float]]], seeds: list[int]) -> str:
    """Success rate by epoch: each seed, then the mean over seeds, in each simulator."""
    epochs = max(len(c) for runs in curves.values() for c in runs)
    names = [f"{sim} s{seed}" for sim in curves for seed in seeds] + [f"{sim} mean" for sim in curves]
    lines = ["epoch " + " ".join(f"{n:>12}" for n in names)]
    for e in range(epochs):
        cells = [c[e] if e < len(c) else float("nan") for runs in curves.values() for c in runs]
        for runs in curves.values():
            values = [c[e] for c in runs if e < len(c)]
            cells.append(sum(values) / len(values) if values else float("nan"))
        lines.append(f"{e + 1:5d} " + " ".join(f"{v:12.3f}" for v in cells))
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", choices=sorted(fetch_rapier.GYM_IDS))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--out", type=pathlib.Path, required=True, help="folder for the run folders")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="a setting of train()")
    args = parser.parse_args()
    settings = {}
    for item in args.set:
        name, sep, value = item.partition("=")
        if not sep:
            parser.error(f"--set {item!r}: expected NAME=VALUE")
        settings[name] = value
    print(table(compare(args.task, args.seeds, args.out, settings), args.seeds))


if __name__ == "__main__":
    main()
