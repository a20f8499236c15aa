"""fetch_rapier.train(task, env=...): the trainer on a Gymnasium goal env stepped through Python (here a
small point-reaching env in NumPy, so that the test needs no MuJoCo): it learns, repeats itself for the
same seed, records the env, resumes only on it, refuses envs it cannot train, and raises the env's own
errors."""

from __future__ import annotations

import csv
import json

import gymnasium as gym
import numpy as np
import pytest

import fetch_rapier

#: Episode length of the point env.
HORIZON = 10


class PointReach(gym.Env):
    """A point in a 0.2 m cube moved by actions of 5 cm per unit, to a goal within 5 cm: a goal env with
    the Fetch tasks' layout (3-D goals, 4-D actions whose last, the fingers, does nothing here)."""

    def __init__(self, fail_after: int | None = None):
        box = gym.spaces.Box(-1.0, 1.0, (3,), dtype=np.float64)
        self.observation_space = gym.spaces.Dict(
            {"observation": gym.spaces.Box(-1.0, 1.0, (6,), dtype=np.float64), "achieved_goal": box, "desired_goal": box}
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, (4,), dtype=np.float32)
        self.fail_after = fail_after
        self.steps = 0

    def _obs(self) -> dict:
        observation = np.concatenate([self.position, self.goal - self.position])
        return {"observation": observation, "achieved_goal": self.position.copy(), "desired_goal": self.goal.copy()}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.position = self.np_random.uniform(-0.1, 0.1, 3)
        self.goal = self.np_random.uniform(-0.1, 0.1, 3)
        return self._obs(), {}

    def compute_reward(self, achieved_goal, desired_goal, info):
        distance = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1)
        return -(distance > 0.05).astype(np.float64)

    def step(self, action):
        self.steps += 1
        if self.fail_after is not None and self.steps > self.fail_after:
            raise FloatingPointError("the point env failed on purpose")
        self.position = np.clip(self.position + 0.05 * np.clip(action[:3], -1, 1), -0.1, 0.1)
        obs = self._obs()
        reward = float(self.compute_reward(obs["achieved_goal"], self.goal, {}))
        return obs, reward, False, False, {"is_success": reward == 0.0}


gym.register("PointReach-v0", entry_point=PointReach, max_episode_steps=HORIZON)

#: A short run: 4 cycles of 4 envs, evaluated on 20 episodes.
SMALL = {"epochs": 2, "cycles": 4, "envs": 4, "episodes_per_cycle": 4, "eval_episodes": 20, "random_steps": 100}


def rows(run) -> list[dict]:
    with open(run / "progress.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(f)]


def test_the_trainer_learns_a_python_goal_env_and_repeats_itself(tmp_path):
    first = fetch_rapier.train("reach", env="PointReach-v0", out=tmp_path / "a", seed=1, **SMALL)
    again = fetch_rapier.train("reach", env=lambda: gym.make("PointReach-v0"), out=tmp_path / "b", seed=1, **SMALL)
    table = rows(first)
    assert table == rows(again), "the same seed gives the same run, from an id or a function"
    assert [int(r["env_steps"]) for r in table] == [4 * 4 * HORIZON, 2 * 4 * 4 * HORIZON]
    # A random walk ends within 5 cm of about one goal in fifteen (the ball's share of the cube); two
    # short epochs of HER learn most of them.
    assert float(table[-1]["success_rate"]) >= 0.5, table
    assert json.loads((first / "config.json").read_text())["env"] == "PointReach-v0"


def test_a_resume_must_name_the_runs_env(tmp_path):
    run = fetch_rapier.train("reach", env="PointReach-v0", out=tmp_path / "run", **{**SMALL, "epochs": 1})
    with pytest.raises(ValueError, match="env PointReach-v0, not on rapier's task"):
        fetch_rapier.train("reach", resume=run, epochs=2)
    fetch_rapier.train("reach", env="PointReach-v0", resume=run, epochs=2)
    assert len(rows(run)) == 2


@pytest.mark.parametrize(
    "task, env, message",
    [
        ("reach", "CartPole-v1", "not a goal env"),
        ("reach", lambda: 3, "not a gymnasium.Env"),
        ("reach", 42, "env must be a Gymnasium id"),
        # Pick-and-place's default starts half its episodes grasped, which only rapier's task can.
        ("pick-place", "PointReach-v0", "--grasped-starts needs a task with grasped starts"),
    ],
)
def test_an_env_the_trainer_cannot_train_raises_value_error(tmp_path, task, env, message):
    with pytest.raises(ValueError, match=message):
        fetch_rapier.train(task, env=env, out=tmp_path / "run", **SMALL)


def test_the_half_cheetah_takes_no_env(tmp_path):
    with pytest.raises(ValueError, match="only the goal tasks"):
        fetch_rapier.train("half-cheetah", env="PointReach-v0", out=tmp_path / "run")


gym.register("FailingPointReach-v0", entry_point=PointReach, kwargs={"fail_after": 25}, max_episode_steps=HORIZON)


def test_an_error_of_the_env_stops_the_run_and_is_raised(tmp_path):
    with pytest.raises(FloatingPointError, match="failed on purpose"):
        fetch_rapier.train("reach", env="FailingPointReach-v0", out=tmp_path / "run", **SMALL)
