"""load_policy against the agent binary, and against the checkpoint format as docs/checkpoint-format.md
describes it."""

from __future__ import annotations

import json
import re
import shutil
import struct

import gymnasium as gym
import numpy as np
import pytest

import fetch_rapier
from conftest import run_agent


def agent_eval(run, episodes, seed):
    """`agent eval`'s printed numbers: {'mean_return': x, 'success_rate': y}."""
    out = run_agent("eval", "--run", str(run), "--episodes", str(episodes), "--seed", str(seed))
    return {k: float(v) for k, v in re.findall(r"^(mean_return|success_rate): (\S+)$", out, re.M)}


def python_eval(policy, env_id, episodes, seed):
    """The same evaluation in Python: episode i from seed + i, 50 policy steps, success at the last."""
    env = gym.make(env_id)
    returns, successes = [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total = 0.0
        for _ in range(50):
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            total += reward
        returns.append(total)
        successes.append(info["is_success"])
    return {"mean_return": round(float(np.mean(returns)), 3), "success_rate": round(float(np.mean(successes)), 3)}


@pytest.mark.parametrize("run_fixture, env_id", [("reach_run", "fetch_rapier/FetchReach-v4"), ("pick_place_run", "fetch_rapier/FetchPickAndPlace-v4")])
def test_load_policy_reproduces_agent_eval(request, run_fixture, env_id):
    run = request.getfixturevalue(run_fixture)
    policy = fetch_rapier.load_policy(run)
    assert policy.gym_id == env_id.split("/")[1]
    # 40 closed-loop episodes of 50 steps: an action that differed in one bit would move the gripper
    # differently from there on. agent eval steps its episodes in one batch, Python one by one.
    assert python_eval(policy, env_id, 40, seed=1000) == agent_eval(run, 40, seed=1000)


def agent_replay(run, episodes, seed, tmp_path):
    """The data of `agent replay --run`'s page: the Rust actor's closed-loop episodes, frame by frame."""
    page = tmp_path / "replay.html"
    run_agent("replay", "--run", str(run), "--episodes", str(episodes), "--seed", str(seed), "--html", str(page))
    line = re.search(r"^const D = (\{.*\});$", page.read_text(), re.M)
    assert line, "agent replay's page has no `const D = {...};` line"
    return json.loads(line.group(1))


@pytest.mark.parametrize("run_fixture, env_id", [("reach_run", "fetch_rapier/FetchReach-v4"), ("pick_place_run", "fetch_rapier/FetchPickAndPlace-v4")])
def test_closed_loop_episodes_equal_agent_replay_bitwise(request, tmp_path, run_fixture, env_id):
    # agent replay steps each episode with the Rust actor (`GoalAgent::act`) one observation at a time and
    # writes every frame's achieved goal (reach: the gripper; pick-and-place: the block) as float32. The
    # same episodes driven from Python through load_policy must give the same numbers in every bit.
    run = request.getfixturevalue(run_fixture)
    data = agent_replay(run, 3, 21, tmp_path)
    policy = fetch_rapier.load_policy(run)
    env = gym.make(env_id)
    achieved, rewards = [], []
    for i in range(3):
        obs, _ = env.reset(seed=21 + i)
        achieved.append(obs["achieved_goal"])
        rewards.append(env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"]))
        for _ in range(50):
            obs, reward, *_ = env.step(policy(obs))
            achieved.append(obs["achieved_goal"])
            rewards.append(reward)
    assert np.array_equal(np.array(achieved, dtype=np.float32), np.array(data["achieved"], dtype=np.float32))
    assert rewards == data["reward"]
    # The gripper moved: the comparison covers the policy's actions, not a resting state.
    palm = np.array([position for position, _ in data["bodies"][0]["poses"]])
    assert np.ptp(palm, axis=0).max() > 0.01


def test_batched_actions_equal_single_actions_bitwise(reach_run):
    policy = fetch_rapier.load_policy(reach_run)
    envs = gym.make_vec("fetch_rapier/FetchReach-v4", num_envs=8)
    obs, _ = envs.reset(seed=0)
    for _ in range(5):
        batch = policy(obs)
        assert batch.dtype == np.float32 and batch.shape == (8, 4)
        for i in range(8):
            single = policy({"observation": obs["observation"][i], "desired_goal": obs["desired_goal"][i]})
            assert single.shape == (4,)
            assert single.tobytes() == batch[i].tobytes()
        obs, *_ = envs.step(batch)


def read_safetensors(path):
    """The tensors and metadata of a safetensors file, with numpy alone (the format in
    docs/checkpoint-format.md)."""
    data = open(path, "rb").read()
    (size,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8 : 8 + size])
    metadata = header.pop("__metadata__", {})
    dtypes = {"F32": np.float32, "F64": np.float64}
    tensors = {}
    for name, t in header.items():
        begin, end = t["data_offsets"]
        tensors[name] = np.frombuffer(data[8 + size + begin : 8 + size + end], dtype=dtypes[t["dtype"]]).reshape(t["shape"])
    return tensors, metadata


def reference_actions(run, observation, desired_goal):
    """The actor of docs/checkpoint-format.md in numpy."""
    tensors, metadata = read_safetensors(run / "checkpoint.safetensors")
    config = json.load(open(run / "config.json"))
    eps, clip = np.float32(config["norm_eps"]), np.float32(config["norm_clip"])

    def normalise(x, name):
        count = float(metadata[f"norm.{name}.count"])
        mean64 = tensors[f"norm.{name}.sum"] / count
        var = tensors[f"norm.{name}.sum_sq"] / count - mean64 * mean64
        mean, std = mean64.astype(np.float32), np.sqrt(np.maximum(var, float(eps) ** 2)).astype(np.float32)
        return np.clip((x.astype(np.float32) - mean) / std, -clip, clip)

    h = np.concatenate([normalise(observation, "obs"), normalise(desired_goal, "goal")], axis=-1)
    layers = len([n for n in tensors if n.startswith("actor.l") and n.endswith(".weight")])
    for i in range(1, layers + 1):
        h = h @ tensors[f"actor.l{i}.weight"].T + tensors[f"actor.l{i}.bias"]
        h = np.maximum(h, 0) if i < layers else np.tanh(h)
    return h * np.float32(config["td3"]["max_action"])


def test_documented_format_rebuilds_the_actor(pick_place_run):
    policy = fetch_rapier.load_policy(pick_place_run)
    envs = gym.make_vec("fetch_rapier/FetchPickAndPlace-v4", num_envs=16)
    obs, _ = envs.reset(seed=4)
    for _ in range(3):
        actions = policy(obs)
        reference = reference_actions(pick_place_run, obs["observation"], obs["desired_goal"])
        # Summation order differs between numpy's BLAS and the agent's sgemm: float32 rounding only.
        assert np.abs(actions - reference).max() < 1e-5
        obs, *_ = envs.step(actions)
    assert policy.config["norm_clip"] == 10.0


def test_policy_runs_in_any_env_with_the_same_spaces(reach_run):
    # Observations from another simulator arrive as float64; the policy rounds them to float32.
    policy = fetch_rapier.load_policy(reach_run)
    obs = {"observation": np.linspace(0.5, 1.5, 10), "desired_goal": np.array([1.3, 0.75, 0.6])}
    as32 = {k: v.astype(np.float32) for k, v in obs.items()}
    assert policy(obs).tobytes() == policy(as32).tobytes()
    actions, state = policy.predict(obs)
    assert state is None and actions.shape == (4,)


def test_policy_names_the_physics_it_was_trained_in(reach_run, tmp_path):
    policy = fetch_rapier.load_policy(reach_run)
    assert policy.physics == "arm", "runs train on the simulated arm by default"
    assert policy.contacts == "with-weld", "its contacts solved with the weld by default"
    assert policy.substeps == 10, "reach trains at the arm's 10 steps of 4 ms"
    # A run saved before `substeps` existed names none: it stepped as its physics model did then.
    for name in ("config.json", "checkpoint.safetensors"):
        shutil.copy(reach_run / name, tmp_path / name)
    config = json.loads((tmp_path / "config.json").read_text())
    del config["substeps"]
    (tmp_path / "config.json").write_text(json.dumps(config))
    assert fetch_rapier.load_policy(tmp_path).substeps == 10
    env = gym.make(f"fetch_rapier/{policy.gym_id}", physics=policy.physics, contacts=policy.contacts)
    obs, _ = env.reset(seed=0)
    assert policy(obs).shape == (4,)


def test_best_checkpoint_reproduces_agent_eval(tmp_path):
    # Seed 3 of this tiny reach run scores 0, 0.1, 0 on its three epochs: its best epoch is not its last.
    run = tmp_path / "reach"
    run_agent(
        "reach", "--seed", "3", "--epochs", "3", "--cycles", "1", "--episodes-per-cycle", "4", "--envs", "4",
        "--eval-episodes", "10", "--random-steps", "200", "--threads", "1", "--out", str(run),
    )
    out = run_agent("eval", "--run", str(run), "--checkpoint", "best", "--episodes", "20", "--seed", "500")
    assert re.search(r"^checkpoint: .*best\.safetensors of epoch 2, chosen on the training's evaluation", out, re.M), out
    best = fetch_rapier.load_policy(run, checkpoint="best")
    assert best.checkpoint == "best" and "checkpoint='best'" in repr(best)
    printed = {k: float(v) for k, v in re.findall(r"^(mean_return|success_rate): (\S+)$", out, re.M)}
    assert python_eval(best, "fetch_rapier/FetchReach-v4", 20, seed=500) == printed
    last = fetch_rapier.load_policy(run)
    obs, _ = gym.make("fetch_rapier/FetchReach-v4").reset(seed=0)
    assert not np.array_equal(best(obs), last(obs)), "epoch 2's policy acts otherwise than epoch 3's"
