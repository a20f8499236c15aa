"""Bad input raises Python exceptions that say what is wrong; nothing panics or aborts."""

from __future__ import annotations

import shutil

import gymnasium as gym
import numpy as np
import pytest

import fetch_rapier
from fetch_rapier import _core


@pytest.fixture
def env():
    env = gym.make("fetch_rapier/FetchPickAndPlace-v4").unwrapped
    env.reset(seed=0)
    return env


def test_wrong_action_shape(env):
    with pytest.raises(ValueError, match=r"action must have shape \(4,\), got \(3,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match=r"got \(1, 4\)"):
        env.step(np.zeros((1, 4)))


def test_wrong_action_dtype(env):
    with pytest.raises(TypeError, match="real numbers, got dtype <U1"):
        env.step(np.array(["a", "b", "c", "d"]))
    with pytest.raises(TypeError, match="complex"):
        env.step(np.zeros(4, dtype=np.complex64))
    with pytest.raises(TypeError, match="real numbers"):
        env.step({"x": 1})


def test_nan_action(env):
    with pytest.raises(ValueError, match="action contains NaN"):
        env.step(np.array([0.0, np.nan, 0.0, 0.0]))


def test_integer_and_list_actions_are_accepted(env):
    obs, *_ = env.step([0, 0, 1, 0])
    assert obs["observation"].shape == (25,)


def test_unknown_and_bad_reset_options(env):
    with pytest.raises(ValueError, match=r"unknown reset option\(s\) \['speed'\] for FetchPickAndPlace-v4"):
        env.reset(options={"speed": 2})
    with pytest.raises(ValueError, match=r"options\['goal'\] must hold 3 numbers"):
        env.reset(options={"goal": [1.0, 2.0]})
    with pytest.raises(ValueError, match="off the table"):
        env.reset(options={"object_xy": [5.0, 5.0]})
    with pytest.raises(ValueError, match="must be finite"):
        env.reset(options={"goal": [1.0, np.inf, 0.5]})
    reach = gym.make("fetch_rapier/FetchReach-v4").unwrapped
    with pytest.raises(ValueError, match="has no object"):
        reach.reset(options={"object_xy": [1.3, 0.75]})
    cheetah = gym.make("fetch_rapier/HalfCheetah-v5").unwrapped
    with pytest.raises(ValueError, match=r"unknown reset option\(s\) \['goal'\] for HalfCheetah-v5; it takes none"):
        cheetah.reset(options={"goal": [1, 2, 3]})


def test_bad_seeds(env):
    with pytest.raises(ValueError, match=r"seed must be in \[0, 2\*\*64\)"):
        env.reset(seed=-1)
    with pytest.raises(TypeError, match="seed must be None or a non-negative integer, got str"):
        env.reset(seed="7")


def test_step_before_reset_and_unknown_task():
    with pytest.raises(gym.error.ResetNeeded):
        fetch_rapier.FetchRapierEnv("push").step(np.zeros(4))
    with pytest.raises(ValueError, match="unknown Fetch task 'lift'"):
        fetch_rapier.FetchRapierEnv("lift")
    with pytest.raises(ValueError, match=r"unknown keyword argument\(s\) \['friction'\] for FetchPush-v4"):
        gym.make("fetch_rapier/FetchPush-v4", friction=2.0)
    with pytest.raises(ValueError, match=r"unknown Fetch task 'jump' \(expected one of: reach, push, pick-place, slide\), or half-cheetah"):
        _core.SingleEnv("jump")


def test_vector_env_bad_input():
    envs = gym.make_vec("fetch_rapier/FetchReach-v4", num_envs=3)
    with pytest.raises(gym.error.ResetNeeded):
        envs.step(np.zeros((3, 4)))
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(3, 4\), got \(4,\)"):
        envs.step(np.zeros(4))
    with pytest.raises(ValueError, match="actions contains NaN"):
        envs.step(np.full((3, 4), np.nan))
    with pytest.raises(ValueError, match="2 seeds given for 3 environments"):
        envs.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"reset_mask": np.array([True, False])})
    with pytest.raises(ValueError, match="num_envs must be a positive integer"):
        fetch_rapier.FetchRapierVectorEnv(0, "reach")
    with pytest.raises(ValueError, match="threads must be None or a positive integer"):
        fetch_rapier.FetchRapierVectorEnv(2, "reach", threads=0)
    # The Rust side checks on its own too.
    core = _core.VectorEnv("reach", 2)
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        core.step(np.zeros((2, 4), np.float32))
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 4\)"):
        core.step(np.zeros((3, 4), np.float32))


def test_policy_bad_input(tmp_path, reach_run):
    with pytest.raises(FileNotFoundError, match="no such run folder"):
        fetch_rapier.load_policy(tmp_path / "missing")
    with pytest.raises(FileNotFoundError, match="no config.json"):
        fetch_rapier.load_policy(tmp_path)
    partial = tmp_path / "partial"
    partial.mkdir()
    shutil.copy(reach_run / "config.json", partial / "config.json")
    with pytest.raises(FileNotFoundError, match="has no checkpoint yet"):
        fetch_rapier.load_policy(partial)
    shutil.copy(reach_run / "checkpoint.safetensors", partial / "checkpoint.safetensors")
    with pytest.raises(FileNotFoundError, match="has no best.safetensors"):
        fetch_rapier.load_policy(partial, checkpoint="best")
    with pytest.raises(ValueError, match=r"unknown checkpoint 'first' \(expected one of: last, best\)"):
        fetch_rapier.load_policy(reach_run, checkpoint="first")
    (partial / "checkpoint.safetensors").write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{not json}")
    with pytest.raises(ValueError, match="not a valid safetensors file"):
        fetch_rapier.load_policy(partial)
    (partial / "config.json").write_text("{")
    with pytest.raises(ValueError, match="bad config"):
        fetch_rapier.load_policy(partial)
    policy = fetch_rapier.load_policy(reach_run)
    with pytest.raises(ValueError, match=r"must have shape \(10,\) or \(n, 10\) for a reach policy, got \(25,\)"):
        policy({"observation": np.zeros(25), "desired_goal": np.zeros(3)})
    with pytest.raises(TypeError, match="observation dict"):
        policy(np.zeros(10))
    with pytest.raises(ValueError, match="observation contains NaN"):
        policy({"observation": np.full(10, np.nan), "desired_goal": np.zeros(3)})
    with pytest.raises(ValueError, match="observation has 2 rows but desired_goal 3"):
        policy({"observation": np.zeros((2, 10)), "desired_goal": np.zeros((3, 3))})


def test_an_unknown_keyword_is_named_beside_the_accepted_ones():
    # One line of its own: gym.make re-raises a TypeError with the registration's keywords (the task) appended.
    expected = (
        "unknown keyword argument(s) ['physic'] for FetchPickAndPlace-v4; it takes 'render_mode', 'physics', "
        "'contacts', 'substeps', 'width', 'height' and 'default_camera_config' ('physic': did you mean 'physics'?)"
    )
    for make in (
        lambda: gym.make("fetch_rapier/FetchPickAndPlace-v4", physic="arm"),
        lambda: fetch_rapier.FetchRapierEnv("pick-place", physic="arm"),
    ):
        with pytest.raises(ValueError) as raised:
            make()
        assert str(raised.value) == expected
        assert raised.value.__cause__ is None and raised.value.__context__ is None
    with pytest.raises(ValueError) as raised:
        gym.make_vec("fetch_rapier/FetchPickAndPlace-v4", num_envs=2, physic="arm", speed=2)
    assert str(raised.value) == (
        "unknown keyword argument(s) ['physic', 'speed'] for FetchPickAndPlace-v4; it takes 'max_episode_steps', "
        "'threads', 'render_mode', 'physics', 'contacts', 'substeps', 'width', 'height' and 'default_camera_config' "
        "('physic': did you mean 'physics'?)"
    )
    with pytest.raises(ValueError, match=r"\['renders'\] for HalfCheetah-v5; it takes 'render_mode', 'width', 'height' and 'default_camera_config' \('renders': did you"):
        gym.make("fetch_rapier/HalfCheetah-v5", renders=True)
    with pytest.raises(ValueError, match=r"\['seed'\] for HalfCheetah-v5; it takes 'max_episode_steps', 'threads', 'render_mode',"):
        gym.make_vec("fetch_rapier/HalfCheetah-v5", num_envs=2, seed=3)


def test_unknown_physics():
    with pytest.raises(ValueError, match="physics: unknown physics model 'wheels' \\(expected one of: arm, single-body\\)"):
        gym.make("fetch_rapier/FetchPush-v4", physics="wheels")
    with pytest.raises(ValueError, match="physics: unknown physics model"):
        gym.make_vec("fetch_rapier/FetchReach-v4", num_envs=2, physics="Arm")
    with pytest.raises(ValueError, match="the half-cheetah has one physics model"):
        _core.SingleEnv("half-cheetah", "arm")
    with pytest.raises(ValueError, match="physics='single-body': the half-cheetah has one physics model"):
        fetch_rapier.vector.FetchRapierVectorEnv(2, "half-cheetah", physics="single-body")
    with pytest.raises(ValueError, match="physics='single-body': the half-cheetah has one physics model"):
        gym.make_vec("fetch_rapier/HalfCheetah-v5", num_envs=2, physics="single-body")


def test_substeps_out_of_range_or_misplaced():
    with pytest.raises(ValueError, match="substeps must be between 1 and 200 \\(steps of 40 ms / N\\), got 201"):
        gym.make("fetch_rapier/FetchSlide-v4", substeps=201)
    with pytest.raises(ValueError, match="substeps must be between 1 and 200"):
        gym.make_vec("fetch_rapier/FetchSlide-v4", num_envs=2, substeps=201)
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match=f"substeps must be None or a positive integer, got {bad!r}"):
            gym.make("fetch_rapier/FetchSlide-v4", substeps=bad)
    with pytest.raises(ValueError, match="substeps=20: the half-cheetah has one physics model"):
        fetch_rapier.vector.FetchRapierVectorEnv(2, "half-cheetah", substeps=20)


def test_unknown_or_misplaced_contacts():
    with pytest.raises(ValueError, match="contacts: unknown contact solve 'glue' \\(expected one of: rapier, with-weld\\)"):
        gym.make("fetch_rapier/FetchPush-v4", contacts="glue")
    with pytest.raises(ValueError, match="contacts with-weld apply to the arm physics only, not single-body"):
        gym.make("fetch_rapier/FetchPush-v4", physics="single-body", contacts="with-weld")
    with pytest.raises(ValueError, match="contacts with-weld apply to the arm physics only"):
        gym.make_vec("fetch_rapier/FetchPush-v4", num_envs=2, physics="single-body", contacts="with-weld")
    with pytest.raises(ValueError, match="contacts='with-weld': the half-cheetah has one physics model"):
        fetch_rapier.vector.FetchRapierVectorEnv(2, "half-cheetah", contacts="with-weld")
