"""The single environments: registration, spaces, check_env, seeding, GoalEnv methods, rendering."""

from __future__ import annotations

import json
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import fetch_rapier
from conftest import REPO, run_agent

FETCH_IDS = [i for i in fetch_rapier.ENV_IDS if "Fetch" in i]
ALL_IDS = list(fetch_rapier.ENV_IDS)

#: gymnasium-robotics' observation sizes of the Fetch tasks (the block adds its pose and velocities).
FETCH_OBS_DIM = {
    "fetch_rapier/FetchReach-v4": 10,
    "fetch_rapier/FetchPush-v4": 25,
    "fetch_rapier/FetchPickAndPlace-v4": 25,
    "fetch_rapier/FetchSlide-v4": 25,
}


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_check_env_passes_with_only_the_infinite_bound_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    # gymnasium-robotics' and Gymnasium's own observation boxes are unbounded too, and check_env warns
    # about that; any other warning is a finding.
    other = [str(w.message) for w in caught if "infinity" not in str(w.message)]
    assert other == []
    env.close()


@pytest.mark.parametrize("env_id", FETCH_IDS)
def test_fetch_spaces_and_limits_are_gymnasium_robotics(env_id):
    env = gym.make(env_id)
    assert env.spec.max_episode_steps == 50
    space = env.observation_space
    assert isinstance(space, gym.spaces.Dict)
    assert sorted(space.spaces) == ["achieved_goal", "desired_goal", "observation"]
    assert space["observation"].shape == (FETCH_OBS_DIM[env_id],)
    assert space["achieved_goal"].shape == space["desired_goal"].shape == (3,)
    assert all(s.dtype == np.float64 for s in space.spaces.values())
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (4,), np.float32)


def test_half_cheetah_spaces_and_limits_are_gymnasium():
    env = gym.make("fetch_rapier/HalfCheetah-v5")
    assert env.spec.max_episode_steps == 1000
    assert env.observation_space == gym.spaces.Box(-np.inf, np.inf, (17,), np.float64)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (6,), np.float32)
    obs, info = env.reset(seed=0)
    assert set(info) == {"x_position"}
    obs, reward, terminated, truncated, info = env.step(np.full(6, 0.5, np.float32))
    assert set(info) == {"x_position", "x_velocity", "reward_forward", "reward_ctrl", "unstable"}
    assert info["reward_ctrl"] == pytest.approx(-0.1 * 6 * 0.25)
    assert reward == pytest.approx(info["reward_forward"] + info["reward_ctrl"], abs=1e-5)


def rollout(env, seed, steps=60):
    """Observations of a seeded episode under a fixed action sequence."""
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rng = np.random.default_rng(0)
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        out.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            obs, _ = env.reset()
            out.append(obs)
    return out


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_seeded_reset_is_reproducible(env_id):
    a = rollout(gym.make(env_id), seed=7)
    b = rollout(gym.make(env_id), seed=7)
    c = rollout(gym.make(env_id), seed=8)
    assert gym.utils.env_checker.data_equivalence(a, b)
    assert not gym.utils.env_checker.data_equivalence(a, c)


def test_unseeded_first_resets_differ_between_envs():
    # The first reset without a seed draws one from np_random (OS entropy), as Gymnasium's envs do, so
    # envs made side by side do not all play the same episode.
    goals = {tuple(gym.make("fetch_rapier/FetchReach-v4").reset()[0]["desired_goal"]) for _ in range(4)}
    assert len(goals) == 4


def test_fetch_episode_truncates_at_50_and_reports_success():
    env = gym.make("fetch_rapier/FetchReach-v4")
    obs, _ = env.reset(seed=3)
    for t in range(50):
        # A proportional controller toward the goal: FetchReach is solved by it.
        action = np.clip(10 * (obs["desired_goal"] - obs["achieved_goal"]), -1, 1)
        obs, reward, terminated, truncated, info = env.step(np.append(action, 0.0))
        assert truncated == (t == 49) and not terminated
    assert info["is_success"] == 1.0 and reward == 0.0


#: gymnasium-robotics' ``height_offset`` of the object tasks, read from its envs after their setup by
#: ``tools/mujoco_traces/record.py`` (FetchSlide-v4's puck settles 6.5 mm into its table; the block 0.3 mm).
MUJOCO_HEIGHT_OFFSET = {
    task: facts["height_offset"]
    for task, facts in json.loads((REPO / "tests/data/mujoco/facts.json").read_text())["fetch"].items()
    if facts["has_object"]
}


@pytest.mark.parametrize("task", sorted(MUJOCO_HEIGHT_OFFSET))
def test_height_offset_is_where_the_object_rests_and_on_table_goals_sit(task):
    env = fetch_rapier.FetchRapierEnv(task)
    assert env.height_offset == pytest.approx(MUJOCO_HEIGHT_OFFSET[task], abs=1e-3)
    for seed in range(8):
        obs, _ = env.reset(seed=seed)
        assert obs["achieved_goal"][2] == pytest.approx(env.height_offset, abs=1e-6)
        if task != "pick-place":
            assert obs["desired_goal"][2] == pytest.approx(env.height_offset, abs=1e-6)
        else:
            assert obs["desired_goal"][2] >= env.height_offset - 1e-6


def test_reset_options_prescribe_block_and_goal():
    env = gym.make("fetch_rapier/FetchPickAndPlace-v4")
    obs, _ = env.reset(seed=1, options={"object_xy": [1.25, 0.70], "goal": [1.3, 0.8, 0.6]})
    assert obs["achieved_goal"][:2] == pytest.approx([1.25, 0.70], abs=1e-6)
    assert obs["desired_goal"] == pytest.approx([1.3, 0.8, 0.6], abs=1e-6)


def test_compute_reward_works_on_batches_and_matches_step():
    env = gym.make("fetch_rapier/FetchPush-v4").unwrapped
    obs, _ = env.reset(seed=2)
    obs, reward, *_ , info = env.step(np.zeros(4, np.float32))
    assert env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == reward
    rng = np.random.default_rng(1)
    achieved = rng.uniform(1.0, 1.6, (7, 5, 3))
    desired = achieved + rng.normal(0, 0.04, (7, 5, 3))
    rewards = env.compute_reward(achieved, desired, None)
    assert rewards.shape == (7, 5)
    expected = -(np.linalg.norm(achieved - desired, axis=-1) > 0.05).astype(np.float64)
    # Only goals within float32 rounding of the threshold may differ from the float64 formula.
    near = np.abs(np.linalg.norm(achieved - desired, axis=-1) - 0.05) < 1e-6
    assert np.array_equal(rewards[~near], expected[~near])
    assert 0 < (rewards == 0).sum() < rewards.size
    # One goal against a batch broadcasts, as numpy does.
    assert env.compute_reward(achieved[0, 0], desired[0], None).shape == (5,)
    infos = np.array([{"is_success": 0.0, "unstable": i == 2} for i in range(5)])
    assert env.compute_terminated(achieved[0], desired[0], infos).tolist() == [False, False, True, False, False]
    assert env.compute_truncated(achieved[0], desired[0], infos).tolist() == [False] * 5
    assert env.compute_terminated(achieved[0, 0], desired[0, 0], {"unstable": False}) is False


def test_rgb_array_render_draws_the_state():
    env = gym.make("fetch_rapier/FetchPickAndPlace-v4", render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (480, 480, 3) and first.dtype == np.uint8
    assert np.array_equal(env.render(), first), "the same state draws the same picture"
    for _ in range(10):
        env.step(np.array([0.0, 1.0, 0.0, 0.0], np.float32))
    moved = env.render()
    # The arm moved 10 steps along +y: the picture changed, and most of it did not.
    changed = (moved != first).any(axis=-1).mean()
    assert 0.001 < changed < 0.2, changed
    small = gym.make("fetch_rapier/FetchReach-v4", render_mode="rgb_array", width=64, height=32)
    small.reset(seed=0)
    assert small.render().shape == (32, 64, 3)


def test_a_camera_of_ones_own_and_the_half_cheetah_render():
    camera = {"lookat": [1.3, 0.75, 0.55], "distance": 1.0, "azimuth": 180.0, "elevation": -90.0}
    env = gym.make("fetch_rapier/FetchPush-v4", render_mode="rgb_array", default_camera_config=camera)
    env.reset(seed=0)
    top = env.render()
    default = gym.make("fetch_rapier/FetchPush-v4", render_mode="rgb_array")
    default.reset(seed=0)
    assert top.shape == (480, 480, 3) and not np.array_equal(top, default.render())
    without_elevation = {k: v for k, v in camera.items() if k != "elevation"}
    with pytest.raises(ValueError, match=r"missing: \['elevation'\]"):
        gym.make("fetch_rapier/FetchPush-v4", render_mode="rgb_array", default_camera_config=without_elevation)
    bad = fetch_rapier.FetchRapierEnv("push", render_mode="rgb_array", default_camera_config={**camera, "distance": -1})
    bad.reset(seed=0)
    with pytest.raises(ValueError, match="camera distance must be positive"):
        bad.render()
    with pytest.raises(ValueError, match="width must be an integer from 1 to 8192"):
        gym.make("fetch_rapier/FetchPush-v4", render_mode="rgb_array", width=0)
    cheetah = gym.make("fetch_rapier/HalfCheetah-v5", render_mode="rgb_array")
    cheetah.reset(seed=0)
    frame = cheetah.render()
    assert frame.shape == (480, 480, 3) and len(np.unique(frame.reshape(-1, 3), axis=0)) > 10


def test_the_mask_says_what_each_pixel_shows_and_the_object_can_be_placed():
    env = fetch_rapier.FetchRapierEnv("pick-place", render_mode="rgb_array", width=120, height=120)
    env.reset(seed=0)
    mask = env.render_mask()
    assert mask.shape == (120, 120) and mask.dtype == np.uint8
    assert set(np.unique(mask)) <= {0, 1, 2, 3, 4, 5} and {1, 2, 3} <= set(np.unique(mask))
    # The block moved off the picture (far behind the robot) leaves no object pixel.
    env._core.set_state([5.0, 5.0, 0.5, 1.0, 0.0, 0.0, 0.0])
    assert 2 not in set(np.unique(env.render_mask()))
    with pytest.raises(ValueError, match="7 numbers"):
        env._core.set_state([0.0, 0.0])


def test_render_without_mode_raises():
    env = gym.make("fetch_rapier/FetchReach-v4")
    env.reset(seed=0)
    with pytest.raises(gym.error.Error, match="render_mode='rgb_array'"):
        env.unwrapped.render()
    with pytest.raises(gym.error.Error, match="render_mode='rgb_array'"):
        gym.make("fetch_rapier/HalfCheetah-v5").unwrapped.render()
    # (gym.make(..., render_mode="human") wraps the rgb_array renderer in Gymnasium's HumanRendering.)
    with pytest.raises(ValueError, match="'human' is not supported"):
        fetch_rapier.FetchRapierEnv("reach", render_mode="human")


def agent_rollout_observations(tmp_path, actions, *flags):
    """The 25 observation columns of the trace `agent rollout FLAGS --actions ACTIONS` writes, as float32."""
    actions_file, trace_file = tmp_path / "actions.csv", tmp_path / "trace.csv"
    np.savetxt(actions_file, actions, delimiter=",", header="a0,a1,a2,a3", comments="", fmt="%.9g")
    run_agent("rollout", *flags, "--actions", str(actions_file), "--out", str(trace_file))
    names = trace_file.read_text().splitlines()[0].split(",")
    trace = np.loadtxt(trace_file, delimiter=",", skiprows=1)
    return trace[:, [names.index(f"obs_{i}") for i in range(25)]].astype(np.float32)


def gym_observations(env, seed, actions):
    """The observations of `env` reset with `seed` and stepped with `actions`, the reset's first."""
    obs, _ = env.reset(seed=seed)
    rows = [obs["observation"]]
    for a in actions:
        obs, *_ = env.step(a)
        rows.append(obs["observation"])
    return np.array(rows)


def test_arm_physics_steps_as_agent_rollout_does(tmp_path):
    # physics="arm" (the default) is the simulated 7-joint arm, the agent binary's `--physics arm`: the
    # same actions from the same reset give the same trace, to the float32 digits `agent rollout` writes;
    # physics="single-body" is the single-body model.
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, (15, 4)).astype(np.float32)
    trace = agent_rollout_observations(tmp_path, actions, "--env", "push", "--physics", "arm", "--seed", "3")
    rows = gym_observations(gym.make("fetch_rapier/FetchPush-v4"), 3, actions)
    np.testing.assert_allclose(rows.astype(np.float32), trace, rtol=1e-6, atol=1e-7)
    gripper, _ = gym.make("fetch_rapier/FetchPush-v4", physics="single-body").reset(seed=3)
    assert np.allclose(gripper["observation"][:3], rows[0][:3], atol=1e-4), "both start at MuJoCo's gripper position"
    single = gym.make("fetch_rapier/FetchPush-v4", physics="single-body")
    single.reset(seed=3)
    for a in actions:
        moved, *_ = single.step(a)
    assert not np.allclose(moved["observation"][:3], rows[-1][:3], atol=1e-4), "the two models are different physics"
    vector = gym.make_vec("fetch_rapier/FetchPush-v4", num_envs=2)
    obs, _ = vector.reset(seed=[3, 4])
    obs, *_ = vector.step(np.stack([actions[0], actions[0]]))
    np.testing.assert_array_equal(obs["observation"][0], rows[1])


def test_contacts_solved_with_the_weld_step_as_agent_rollout_does(tmp_path):
    # contacts="with-weld" (the arm's default) is the binary's `--contacts with-weld`: the same trace from the
    # same actions, and a different one from rapier's contacts once the closed fingers press into the table.
    assert gym.make("fetch_rapier/FetchPush-v4").unwrapped.contacts == "with-weld"
    assert gym.make("fetch_rapier/FetchPush-v4", physics="single-body").unwrapped.contacts == "rapier"
    actions = np.tile(np.array([[0.0, 0.0, -1.0, -1.0]], dtype=np.float32), (12, 1))
    trace = agent_rollout_observations(tmp_path, actions, "--env", "pick-place", "--contacts", "with-weld", "--seed", "2")
    rows = {c: gym_observations(gym.make("fetch_rapier/FetchPickAndPlace-v4", contacts=c), 2, actions) for c in ("with-weld", "rapier")}
    weld = rows["with-weld"].astype(np.float32)
    np.testing.assert_allclose(weld, trace, rtol=1e-6, atol=1e-7)
    assert not np.allclose(weld, rows["rapier"].astype(np.float32), atol=1e-5), "two contact solves"


def test_substeps_step_as_agent_rollout_does(tmp_path):
    # Unset, substeps is the task's, as the binary trains it: MuJoCo's 20 steps of 2 ms for slide on the arm,
    # 10 of 4 ms on the other tasks. `substeps=N` is the binary's `--substeps N`: the same trace from the same
    # actions, and a different one at another step length.
    assert gym.make("fetch_rapier/FetchSlide-v4").unwrapped.substeps == 20
    assert gym.make("fetch_rapier/FetchPush-v4").unwrapped.substeps == 10
    assert gym.make("fetch_rapier/FetchSlide-v4", physics="single-body").unwrapped.substeps == 4
    # `gripper`, its earlier name, still reads.
    assert gym.make("fetch_rapier/FetchSlide-v4", physics="gripper").unwrapped.physics == "single-body"
    actions = np.tile(np.array([[0.6, 0.2, -0.3, 0.0]], dtype=np.float32), (10, 1))
    rows = {n: gym_observations(gym.make("fetch_rapier/FetchSlide-v4", substeps=n), 4, actions) for n in (None, 10)}
    for n, flags in ((None, ()), (10, ("--substeps", "10"))):
        trace = agent_rollout_observations(tmp_path, actions, "--env", "slide", *flags, "--seed", "4")
        np.testing.assert_allclose(rows[n].astype(np.float32), trace, rtol=1e-6, atol=1e-7)
    assert not np.allclose(rows[None].astype(np.float32), rows[10].astype(np.float32), atol=1e-5), "two step lengths"
    vector = gym.make_vec("fetch_rapier/FetchSlide-v4", num_envs=2)
    obs, _ = vector.reset(seed=[4, 5])
    obs, *_ = vector.step(np.stack([actions[0], actions[0]]))
    np.testing.assert_array_equal(obs["observation"][0], rows[None][1])
