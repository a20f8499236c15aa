"""The native vector env against Gymnasium's SyncVectorEnv of single envs with the same seeds."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode

import fetch_rapier


def play(envs, steps, seed, actions_seed=0, options=None):
    """Everything a vector env returns over `steps` random steps after `reset(seed=seed)`."""
    out = [envs.reset(seed=seed, options=options)]
    rng = np.random.default_rng(actions_seed)
    for _ in range(steps):
        actions = rng.uniform(-1, 1, envs.action_space.shape).astype(np.float32)
        out.append(envs.step(actions))
    return out


@pytest.mark.parametrize(
    "env_id, steps, limit",
    [
        ("fetch_rapier/FetchReach-v4", 110, None),
        ("fetch_rapier/FetchPush-v4", 60, None),
        ("fetch_rapier/FetchPickAndPlace-v4", 110, None),
        ("fetch_rapier/FetchSlide-v4", 60, None),
        # A short step limit: the autoreset comes in time, and episodes end at different steps.
        ("fetch_rapier/HalfCheetah-v5", 45, 20),
    ],
)
def test_native_vector_env_equals_sync_vector_env(env_id, steps, limit):
    kwargs = {} if limit is None else {"max_episode_steps": limit}
    native = gym.make_vec(env_id, num_envs=4, **kwargs)
    sync = gym.make_vec(env_id, num_envs=4, vectorization_mode="sync", **kwargs)
    assert isinstance(native.unwrapped, fetch_rapier.FetchRapierVectorEnv)
    assert native.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert native.observation_space == sync.observation_space
    assert native.action_space == sync.action_space
    a, b = play(native, steps, seed=11), play(sync, steps, seed=11)
    for t, (x, y) in enumerate(zip(a, b)):
        assert data_equivalence(x, y), f"step {t} differs"
    # The autoreset happened: episodes ended (truncated) and restarted inside the run.
    assert any(step[3].any() for step in a[1:])


def test_threads_do_not_change_results():
    one = gym.make_vec("fetch_rapier/FetchPickAndPlace-v4", num_envs=5, threads=1)
    two = gym.make_vec("fetch_rapier/FetchPickAndPlace-v4", num_envs=5, threads=2)
    assert one.unwrapped.threads == 1 and two.unwrapped.threads == 2
    assert data_equivalence(play(one, 30, seed=3), play(two, 30, seed=3))


def test_reset_mask_and_per_env_seeds():
    envs = gym.make_vec("fetch_rapier/FetchReach-v4", num_envs=3)
    single = [gym.make("fetch_rapier/FetchReach-v4") for _ in range(3)]
    obs, _ = envs.reset(seed=[5, None, 9])
    assert np.array_equal(obs["desired_goal"][0], single[0].reset(seed=5)[0]["desired_goal"])
    assert np.array_equal(obs["desired_goal"][2], single[2].reset(seed=9)[0]["desired_goal"])
    envs.step(np.zeros((3, 4), np.float32))
    mask = np.array([False, True, False])
    again, _ = envs.reset(seed=[None, 21, None], options={"reset_mask": mask})
    assert np.array_equal(again["desired_goal"][1], single[1].reset(seed=21)[0]["desired_goal"])
    # The other two kept their state (one step after their reset).
    assert np.array_equal(again["desired_goal"][[0, 2]], obs["desired_goal"][[0, 2]])


def test_vector_compute_reward_and_render():
    envs = gym.make_vec("fetch_rapier/FetchPush-v4", num_envs=2, render_mode="rgb_array")
    obs, _ = envs.reset(seed=0)
    rewards = envs.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], None)
    assert rewards.shape == (2,)
    frames = envs.render()
    assert len(frames) == 2 and frames[0].shape == (480, 480, 3)
    # Two episodes from different seeds: different pictures.
    assert not np.array_equal(frames[0], frames[1])
