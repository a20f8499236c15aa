"""Sweeps seeds and settings of ``fetch_rapier.train`` with Ray Tune, one trial per core.

Each trial is one ``fetch_rapier.train`` run. It reports every row of its ``progress.csv`` to Tune with
the run folder as the trial's checkpoint, so that ASHA can stop weak trials after any epoch and a trial
whose worker died resumes from its last epoch on another worker (``train(task, resume=...)``; with
``save_buffer`` the resumed run continues exactly as an uninterrupted one).

On this machine (Ray starts a local cluster)::

    python tune_sweep.py push --seeds 0 1 2 --grid actor_lr=0.001,0.0003 --set epochs=10

On a cluster started with ``ray start --head`` (then ``ray start --address HEAD:6379`` on each worker),
from any of its machines::

    python tune_sweep.py push --seeds 0 1 2 --set epochs=10 --address auto --storage s3://bucket/sweeps

``--storage`` must be a path every node reaches (a shared file system or cloud storage): the trials'
checkpoints are written there and read back from there when a trial moves to another node.

Requires ``pip install -r requirements.txt`` (Ray Tune) besides the ``fetch_rapier`` package.
"""

from __future__ import annotations

import argparse
import pathlib
import shutil
import tempfile
from typing import Optional

import ray
from ray import tune
from ray.tune.schedulers import ASHAScheduler

import fetch_rapier

#: The metric each task is ranked by: the success rate of the goal tasks, the return of the cheetah.
METRICS = {"half-cheetah": "mean_return"}


def metric_of(task: str) -> str:
    """The ``progress.csv`` column that ranks ``task``'s trials."""
    return METRICS.get(task, "success_rate")


def train_trial(config: dict) -> None:
    """One Tune trial: ``fetch_rapier.train(config["task"], **config["settings"])`` reporting each
    progress row with the run folder as its checkpoint, or, when Tune restores the trial, resuming the
    run from that checkpoint."""
    task, settings = config["task"], config["settings"]
    run = pathlib.Path(tempfile.mkdtemp(prefix="fetch-rapier-trial-")) / "run"
    restored = tune.get_checkpoint()
    if restored is not None:
        with restored.as_directory() as saved:
            shutil.copytree(saved, run)
        arguments = {"resume": run}
    else:
        arguments = {"out": run, **settings}

    def report(row: dict) -> None:
        # The trainer waits for this callback, so the folder holds this epoch's checkpoint as Tune copies it.
        metrics = {name: value for name, value in row.items() if value is not None}
        tune.report(metrics, checkpoint=tune.Checkpoint.from_directory(str(run)))

    try:
        fetch_rapier.train(task, callback=report, **arguments)
    finally:
        shutil.rmtree(run.parent, ignore_errors=True)


def parse_values(text: str) -> tuple[str, list]:
    """``name=v1,v2,...`` as the setting's name and its values (numbers where they parse as numbers)."""
    name, sep, values = text.partition("=")
    if not sep or not name or not values:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE[,VALUE...], got {text!r}")

    def number(v: str):
        for kind in (int, float):
            try:
                return kind(v)
            except ValueError:
                pass
        return v

    return name.replace("-", "_"), [number(v) for v in values.split(",")]


def sweep(
    task: str,
    seeds: list[int],
    grid: Optional[dict[str, list]] = None,
    settings: Optional[dict] = None,
    *,
    storage: Optional[str] = None,
    name: str = "fetch-rapier-sweep",
    cpus_per_trial: int = 1,
    max_failures: int = 2,
    grace_period: int = 2,
    max_t: Optional[int] = None,
    callbacks: Optional[list] = None,
) -> tune.ResultGrid:
    """Runs every combination of ``seeds`` and ``grid`` (setting name -> values) on the connected Ray
    cluster, each with the fixed ``settings``, under an ASHA scheduler that may stop a trial after
    ``grace_period`` reports; returns Tune's results. A trial uses ``cpus_per_trial`` cores and trains
    with as many threads. A trial that fails (its worker or node died) is restarted from its last
    checkpoint up to ``max_failures`` times."""
    fixed = {**(settings or {}), "threads": cpus_per_trial}
    search = {name: tune.grid_search(values) for name, values in (grid or {}).items()}
    param_space = {
        "task": task,
        "settings": {**fixed, **search, "seed": tune.grid_search(list(seeds))},
    }
    metric = metric_of(task)
    scheduler = ASHAScheduler(
        time_attr="training_iteration",
        max_t=max_t or int(fixed.get("epochs", 100)),
        grace_period=grace_period,
        reduction_factor=2,
    )
    tuner = tune.Tuner(
        tune.with_resources(train_trial, {"cpu": cpus_per_trial}),
        param_space=param_space,
        tune_config=tune.TuneConfig(metric=metric, mode="max", scheduler=scheduler),
        run_config=tune.RunConfig(
            name=name,
            storage_path=storage,
            failure_config=tune.FailureConfig(max_failures=max_failures),
            checkpoint_config=tune.CheckpointConfig(num_to_keep=2),
            callbacks=callbacks,
            verbose=1,
        ),
    )
    return tuner.fit()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", choices=fetch_rapier.TASKS, help="what to train")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1], help="seeds, one trial each")
    parser.add_argument("--grid", type=parse_values, action="append", default=[], metavar="NAME=V1,V2",
                        help="a setting of `agent TASK --help` and the values to sweep (repeatable)")
    parser.add_argument("--set", type=parse_values, action="append", default=[], metavar="NAME=VALUE",
                        help="a setting every trial takes (repeatable)")
    parser.add_argument("--address", default=None, help="a running cluster (`auto`); default: a local one")
    parser.add_argument("--storage", default=None, help="where checkpoints go; every node must reach it")
    parser.add_argument("--cpus-per-trial", type=int, default=1)
    parser.add_argument("--grace-period", type=int, default=2, help="reports before ASHA may stop a trial")
    args = parser.parse_args()
    fixed = {}
    for name, values in args.set:
        if len(values) != 1:
            parser.error(f"--set {name} takes one value; sweep several with --grid")
        fixed[name] = values[0]
    ray.init(address=args.address)
    results = sweep(args.task, args.seeds, dict(args.grid), fixed, storage=args.storage,
                    cpus_per_trial=args.cpus_per_trial, grace_period=args.grace_period)
    metric = metric_of(args.task)
    for result in results:
        settings = result.config["settings"]
        swept = {name: settings[name] for name, _ in args.grid}
        print(f"seed {settings['seed']} {swept}: {metric} {result.metrics.get(metric)} "
              f"after {result.metrics.get('epoch')} epochs")
    best = results.get_best_result()
    print(f"best: {best.config['settings']} {metric} {best.metrics.get(metric)} (checkpoint {best.checkpoint})")


if __name__ == "__main__":
    main()
