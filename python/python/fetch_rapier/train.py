"""Training from Python: the ``agent`` binary's trainer, run in this process.

``train(task, **settings)`` is ``agent TASK --setting value ...``: the same settings by the same names
(underscores for the flags' hyphens: ``grasped_starts=0`` is ``--grasped-starts 0``), the same defaults
(``agent TASK --help`` lists them) and the same run folder, whose ``progress.csv`` equals the binary's for
the same seed and threads (but the wall times)::

    import fetch_rapier

    run = fetch_rapier.train("reach", epochs=1, seed=0)
    policy = fetch_rapier.load_policy(run)

The trainer runs with the GIL released. ``callback`` is called with each row of ``progress.csv`` as a dict
(``epoch``, ``env_steps``, ``updates``, ``success_rate``, ``mean_return``, ``critic_loss``, ``actor_loss``,
``mean_q``, ``wall_s``; None where a column does not apply). Ctrl-C (KeyboardInterrupt), or an exception
raised by the callback, stops the run as Ctrl-C stops ``agent``: the episodes in flight finish, the
checkpoint is written, and the exception is raised again; ``train(task, resume=run)`` continues it.

``train(task, env=...)`` trains the same learner on another Gymnasium goal env, stepped through Python in
place of rapier's task; the task still gives the settings and their defaults. ``env`` is a Gymnasium id or
a function that makes the env (each of the run's ``envs`` and evaluation episodes gets its own), and HER
relabels with the env's own ``compute_reward``. MuJoCo's Fetch tasks (gymnasium-robotics) train so::

    run = fetch_rapier.train("push", env="FetchPush-v4", seed=0)

The env must be a goal env as the Fetch tasks are: a dict observation of ``observation``,
``achieved_goal`` and ``desired_goal`` (3-D goals), actions in ``[-1, 1]^4``, and episodes of the
TimeLimit's length that never end early. Grasped starts are rapier's (``grasped_starts`` must be 0), and
the env steps on one thread (the interpreter lock); the updates use ``threads`` as usual. The run folder
records the env (``config.json``'s ``env``), its policy loads as any other, so that ``agent eval --run``
scores a policy trained in MuJoCo on rapier's task.
"""

from __future__ import annotations

import os
import pathlib
from typing import Callable, Optional, Union

import gymnasium as gym
import numpy as np

from . import _core

#: The tasks :func:`train` trains, by their command-line names (``agent TASK``).
TASKS: tuple[str, ...] = tuple(_core.TASKS)


def _flag(name: str, value) -> list[str]:
    """The command-line words of one setting."""
    if not name.isidentifier() or name.startswith("_"):
        raise ValueError(f"{name!r} is not a setting name")
    flag = "--" + name.replace("_", "-")
    if value is None or value is False:
        return []
    if value is True:
        return [flag]
    if isinstance(value, (list, tuple)):
        return [flag, ",".join(str(v) for v in value)]
    if isinstance(value, os.PathLike):
        value = os.fspath(value)
    return [flag, str(value)]


class _GoalEnv:
    """One Gymnasium goal env as the trainer steps it: observations as one float32 array
    ``[observation, achieved_goal, desired_goal]``, and ``compute_reward`` over a batch of goals."""

    def __init__(self, env: gym.Env):
        self.env = env
        self._compute_reward = env.unwrapped.compute_reward

    @staticmethod
    def _flat(obs: dict) -> np.ndarray:
        parts = (obs["observation"], obs["achieved_goal"], obs["desired_goal"])
        return np.concatenate([np.asarray(p, dtype=np.float32).ravel() for p in parts])

    def reset(self, seed: Optional[int]) -> np.ndarray:
        obs, _ = self.env.reset(seed=seed)
        return self._flat(obs)

    def step(self, action: np.ndarray):
        obs, reward, terminated, truncated, info = self.env.step(action)
        success = bool(info.get("is_success", False))
        return self._flat(obs), float(reward), bool(terminated), bool(truncated), success

    def compute_reward(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        # One dict for the batch: the Fetch tasks' rewards read no info.
        return np.asarray(self._compute_reward(achieved, desired, {}), dtype=np.float32).reshape(-1)


def _goal_envs(env) -> tuple:
    """``env`` (a Gymnasium id or a function that makes an env), checked, as ``_core.train`` takes it."""
    if isinstance(env, str):
        env_id = env

        def make() -> gym.Env:
            return gym.make(env_id)

    elif callable(env):
        make = env
    else:
        raise ValueError(f"env must be a Gymnasium id or a function that makes an env, not {env!r}")
    first = make()
    if not isinstance(first, gym.Env):
        raise ValueError(f"env: the function made {first!r}, not a gymnasium.Env")
    name = first.spec.id if first.spec is not None else type(first.unwrapped).__name__
    spaces = first.observation_space
    keys = ("observation", "achieved_goal", "desired_goal")
    if not isinstance(spaces, gym.spaces.Dict) or any(k not in spaces.spaces for k in keys):
        raise ValueError(f"env {name}: not a goal env (its observations are not dicts of {', '.join(keys)})")
    for key in keys[1:]:
        if spaces[key].shape != (3,):
            raise ValueError(f"env {name}: its {key} has shape {spaces[key].shape}; the trainer takes 3-D goals")
    actions = first.action_space
    if not (isinstance(actions, gym.spaces.Box) and actions.shape == (4,)):
        raise ValueError(f"env {name}: its actions are {actions}; the trainer takes Box(-1, 1, (4,))")
    if not (np.all(actions.low == -1.0) and np.all(actions.high == 1.0)):
        raise ValueError(f"env {name}: its actions range over [{actions.low}, {actions.high}], not [-1, 1]")
    horizon = first.spec.max_episode_steps if first.spec is not None else None
    if not horizon:
        raise ValueError(f"env {name}: it has no episode length (wrap it in gymnasium.wrappers.TimeLimit)")
    if not callable(getattr(first.unwrapped, "compute_reward", None)):
        raise ValueError(f"env {name}: it has no compute_reward(achieved_goal, desired_goal, info) to relabel with")
    made = [_GoalEnv(first)]

    def make_adapter() -> _GoalEnv:
        return made.pop() if made else _GoalEnv(make())

    return make_adapter, name, int(np.prod(spaces["observation"].shape)), 4, int(horizon)


def train(
    task: str,
    *,
    env: Union[str, Callable[[], gym.Env], None] = None,
    callback: Optional[Callable[[dict], None]] = None,
    **settings,
) -> Union[pathlib.Path, list[pathlib.Path]]:
    """Trains ``task`` (``reach``, ``push``, ``pick-place``, ``slide`` or ``half-cheetah``) with ``settings``
    and returns the run folder (a list of them with ``seeds=[...]``); with ``env``, on that Gymnasium goal
    env in place of rapier's task. Raises ValueError for an unknown task, setting, bad value or unfit env,
    naming it; RuntimeError when the run fails (a run folder that already holds a run, a resume that
    disagrees with its run); an exception raised by the env, after the run has stopped."""
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r} (expected one of: {', '.join(TASKS)})")
    args = [task]
    for name, value in settings.items():
        args += _flag(name, value)
    envs = None if env is None else _goal_envs(env)
    runs = [pathlib.Path(r) for r in _core.train(args, callback, envs)]
    return runs if "seeds" in settings else runs[0]
