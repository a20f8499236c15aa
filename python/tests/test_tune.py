"""The Ray Tune example (python/examples/tune_sweep.py) on a local multi-node Ray cluster: every trial
trains to its last epoch, and a trial whose worker process is killed resumes from its last checkpoint on
another worker and ends with the rows an uninterrupted run writes. Needs Ray Tune
(python/examples/requirements.txt); without it the module is skipped."""

from __future__ import annotations

import csv
import io
import os
import pathlib
import signal
import sys

import pytest

ray = pytest.importorskip("ray")
pytest.importorskip("ray.tune")

from ray import tune  # noqa: E402
from ray.cluster_utils import Cluster  # noqa: E402

import fetch_rapier  # noqa: E402

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"
sys.path.insert(0, str(EXAMPLES))
import tune_sweep  # noqa: E402

#: Three short reach epochs a trial: a checkpoint after each, so that a kill after the first leaves two
#: epochs to resume. The buffer goes into each checkpoint, so that a resumed trial continues exactly.
SETTINGS = {"epochs": 3, "cycles": 2, "eval_episodes": 10, "random_steps": 500, "save_buffer": True}
SEEDS = [0, 1]


class KillFirstWorker(tune.Callback):
    """Kills the worker process of the first trial that reports, once, as soon as Tune holds that
    report's checkpoint (Tune puts each result's process id in ``pid``)."""

    def __init__(self):
        self.killed = None
        self.epochs = {}
        self.pids = {}

    def on_trial_result(self, iteration, trials, trial, result, **info):
        self.epochs.setdefault(trial.trial_id, []).append(result["epoch"])
        self.pids[trial.trial_id] = result["pid"]

    def on_checkpoint(self, iteration, trials, trial, checkpoint, **info):
        if self.killed is None:
            self.killed = trial.trial_id
            os.kill(self.pids[trial.trial_id], signal.SIGKILL)


def rows_of(checkpoint) -> list[dict]:
    with checkpoint.as_directory() as folder:
        text = (pathlib.Path(folder) / "progress.csv").read_text()
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(io.StringIO(text))]


@pytest.fixture
def cluster(monkeypatch):
    # The workers import the example by name, as the driver does.
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(EXAMPLES), os.environ.get("PYTHONPATH")])))
    monkeypatch.setenv("RAY_DEDUP_LOGS", "0")
    # A head that runs no trials and two worker nodes of one core each: the trials run on the workers.
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    for _ in range(2):
        cluster.add_node(num_cpus=1)
    ray.init(address=cluster.address, log_to_driver=False)
    yield cluster
    ray.shutdown()
    cluster.shutdown()


def test_a_sweep_on_a_multi_node_cluster_resumes_the_trial_of_a_killed_worker(cluster, tmp_path):
    killer = KillFirstWorker()
    results = tune_sweep.sweep(
        "reach",
        SEEDS,
        settings=SETTINGS,
        storage=str(tmp_path / "storage"),
        grace_period=SETTINGS["epochs"],
        callbacks=[killer],
    )
    assert results.num_errors == 0
    assert len(results) == len(SEEDS)
    assert killer.killed is not None
    # The killed trial reported epoch 1, then, restored from that checkpoint, epochs 2 and 3: a trial
    # started over would have reported epoch 1 twice.
    assert killer.epochs[killer.killed] == [1, 2, 3]
    for result in results:
        seed = result.config["settings"]["seed"]
        assert result.metrics["epoch"] == SETTINGS["epochs"]
        # Killed or not, each trial wrote the rows of one uninterrupted run of its seed.
        alone = fetch_rapier.train("reach", out=tmp_path / f"alone-{seed}", seed=seed, threads=1, **SETTINGS)
        expected = [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(open(alone / "progress.csv"))]
        assert rows_of(result.checkpoint) == expected
