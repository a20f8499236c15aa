"""The shipped policies (pretrained/): loadable by name from the installed package, acting as `agent eval`
scores the repository's copy."""

from __future__ import annotations

import gymnasium as gym
import pytest

import fetch_rapier
from conftest import REPO
from test_policy import agent_eval, python_eval

#: The policies the package ships, by name (pretrained/README.md lists how each was trained).
SHIPPED = ["half-cheetah", "pick-place", "pick-place-own-reset", "push", "reach", "slide"]


def test_every_task_has_a_shipped_policy():
    assert fetch_rapier.pretrained() == SHIPPED


def cheetah_return(policy, episodes, seed):
    """`agent eval`'s half-cheetah evaluation in Python: episode i from seed + i, 1000 steps."""
    env = gym.make("fetch_rapier/HalfCheetah-v5")
    total = 0.0
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy(obs))
            total += reward
            done = terminated or truncated
    return total / episodes


@pytest.mark.parametrize("name", SHIPPED)
def test_a_shipped_policy_loads_by_name_and_scores_as_agent_eval(name):
    policy = fetch_rapier.load_policy(name)
    assert name.startswith(policy.task)
    expected = agent_eval(REPO / "pretrained" / name, 4 if name == "half-cheetah" else 20, seed=77)
    if name == "half-cheetah":
        assert cheetah_return(policy, 4, seed=77) == pytest.approx(expected["mean_return"], abs=1e-3)
    else:
        assert python_eval(policy, f"fetch_rapier/{policy.gym_id}", 20, seed=77) == expected


def test_a_folder_of_a_shipped_name_wins_over_the_shipped_policy(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "reach").mkdir()
    with pytest.raises(FileNotFoundError, match="config.json"):
        fetch_rapier.load_policy("reach")
