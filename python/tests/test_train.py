"""fetch_rapier.train against the agent binary: the same run folder, the rows handed to a callback, a
clean stop with a checkpoint on KeyboardInterrupt, resume, and bad settings named in a ValueError."""

from __future__ import annotations

import csv
import json

import pytest

import fetch_rapier
from conftest import run_agent

#: A FetchReach run of a few seconds, as the settings of train() and as agent's flags.
SMALL_REACH = {"epochs": 1, "cycles": 3, "eval_episodes": 10, "random_steps": 1000, "threads": 1, "seed": 3}


def flags(settings: dict) -> list[str]:
    words = []
    for name, value in settings.items():
        words += ["--" + name.replace("_", "-"), str(value)]
    return words


def rows(run) -> list[dict]:
    with open(run / "progress.csv", newline="") as f:
        return list(csv.DictReader(f))


def without_wall_time(table: list[dict]) -> list[dict]:
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in table]


def config_without_out(run) -> dict:
    config = json.loads((run / "config.json").read_text())
    config.pop("out", None)
    return config


def test_train_writes_the_run_folder_agent_writes(tmp_path):
    from_python = fetch_rapier.train("reach", out=tmp_path / "python", **SMALL_REACH)
    assert from_python == tmp_path / "python"
    run_agent("reach", *flags(SMALL_REACH), "--out", str(tmp_path / "agent"))
    assert without_wall_time(rows(from_python)) == without_wall_time(rows(tmp_path / "agent"))
    assert config_without_out(from_python) == config_without_out(tmp_path / "agent")
    assert (from_python / "checkpoint.safetensors").is_file()
    policy = fetch_rapier.load_policy(from_python)
    assert policy.gym_id == "FetchReach-v4"


def test_the_callback_sees_each_progress_row(tmp_path):
    seen = []
    run = fetch_rapier.train("reach", out=tmp_path / "run", callback=seen.append, **{**SMALL_REACH, "epochs": 2})
    written = rows(run)
    assert [row["epoch"] for row in seen] == [1, 2]
    for row, line in zip(seen, written):
        assert set(row) == set(line)
        assert row["env_steps"] == int(line["env_steps"])
        assert row["success_rate"] == pytest.approx(float(line["success_rate"]), abs=1e-6)
        assert isinstance(row["wall_s"], float)


def test_keyboard_interrupt_stops_with_a_checkpoint_and_resume_continues_exactly(tmp_path):
    settings = {**SMALL_REACH, "epochs": 3, "save_buffer": True}
    whole = fetch_rapier.train("reach", out=tmp_path / "whole", **settings)

    def interrupt(row):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        fetch_rapier.train("reach", out=tmp_path / "stopped", callback=interrupt, **settings)
    stopped = tmp_path / "stopped"
    # Stopped in the epoch after the first row, with that epoch's cycles so far in the checkpoint.
    assert len(rows(stopped)) == 1
    assert (stopped / "checkpoint.safetensors").is_file()
    resumed = fetch_rapier.train("reach", resume=stopped)
    assert resumed == stopped
    assert without_wall_time(rows(resumed)) == without_wall_time(rows(whole))
    assert (resumed / "checkpoint.safetensors").read_bytes() != b""


def test_a_callback_error_stops_the_run_and_is_raised(tmp_path):
    def fail(row):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        fetch_rapier.train("reach", out=tmp_path / "run", callback=fail, **{**SMALL_REACH, "epochs": 3})
    assert len(rows(tmp_path / "run")) == 1


def test_seeds_return_one_run_folder_each(tmp_path):
    settings = {name: value for name, value in SMALL_REACH.items() if name != "seed"}
    runs = fetch_rapier.train("reach", out=tmp_path / "sweep", seeds=[1, 2], **{**settings, "cycles": 1})
    assert runs == [tmp_path / "sweep" / "seed-1", tmp_path / "sweep" / "seed-2"]
    assert all(len(rows(run)) == 1 for run in runs)


@pytest.mark.parametrize(
    "settings, message",
    [
        ({"epochs": 0}, "--epochs"),
        ({"batch_size": "many"}, "--batch-size"),
        ({"no_such_setting": 1}, "--no-such-setting"),
        ({"algo": "sac"}, "--algo"),
        ({"steps": 1000}, "--steps"),
    ],
)
def test_a_bad_setting_raises_value_error_naming_it(tmp_path, settings, message):
    with pytest.raises(ValueError, match=message):
        fetch_rapier.train("reach", out=tmp_path / "run", **settings)
    assert not (tmp_path / "run" / "progress.csv").exists()


def test_an_unknown_task_raises_value_error():
    with pytest.raises(ValueError, match="unknown task 'fly'"):
        fetch_rapier.train("fly")


def test_a_folder_that_holds_a_run_raises_runtime_error(tmp_path):
    run = fetch_rapier.train("reach", out=tmp_path / "run", **{**SMALL_REACH, "cycles": 1})
    with pytest.raises(RuntimeError, match="already holds a run"):
        fetch_rapier.train("reach", out=run, **SMALL_REACH)
