"""Policies trained by the ``agent`` binary, loaded from their run folder.

The actions are computed by the ``agent`` crate's own inference code, compiled into this package: the
actor network behind the observation and goal normalisers with the run's ``norm_eps`` and ``norm_clip``
(``docs/checkpoint-format.md`` spells out the formula and the tensors), so they are the numbers the
``agent`` binary computes for the same observations.
"""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from . import _core
from .envs import GYM_IDS

#: The folder of the policies shipped with the package (``pretrained/`` of the repository): one run folder
#: of ``config.json`` and ``policy.safetensors`` per name, written by ``agent export``.
PRETRAINED_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "pretrained")


def pretrained() -> list[str]:
    """The names of the shipped policies, which :func:`load_policy` takes in place of a run folder."""
    if not os.path.isdir(PRETRAINED_DIR):
        return []
    return sorted(n for n in os.listdir(PRETRAINED_DIR) if os.path.isfile(os.path.join(PRETRAINED_DIR, n, "config.json")))


class Policy:
    """A run folder's deterministic policy: call it on an observation (a dict with ``observation`` and
    ``desired_goal`` for the Fetch tasks, an array for HalfCheetah), one or a batch, to get float32
    actions of the matching shape. Observations may be float64 (as Gymnasium's and MuJoCo's are): they
    are rounded to float32, the precision the networks run in."""

    def __init__(self, run_dir: str | os.PathLike, checkpoint: str = "last"):
        """Loads ``run_dir``: its ``config.json`` and, by ``checkpoint``, ``checkpoint.safetensors``
        (``"last"``: where training stands) or ``best.safetensors`` (``"best"``: the epoch whose
        evaluation scored highest; that score was chosen on the training's own evaluation episodes, so it
        overstates what fresh episodes give)."""
        self.run_dir = os.fspath(run_dir)
        #: Which checkpoint was loaded: ``"last"`` or ``"best"``.
        self.checkpoint = checkpoint
        self._core = _core.Policy(self.run_dir, checkpoint)
        #: The run's configuration (``config.json``).
        self.config: dict[str, Any] = json.loads(self._core.config_json)

    @property
    def task(self) -> str:
        """The simulator's task name: ``reach``, ``push``, ``pick-place``, ``slide`` or ``half-cheetah``."""
        return self._core.task

    @property
    def gym_id(self) -> str:
        """The Gymnasium id of the task (without namespace): ``FetchPickAndPlace-v4``, ``HalfCheetah-v5``..."""
        return GYM_IDS.get(self.task, "HalfCheetah-v5")

    @property
    def physics(self) -> str | None:
        """What moved the Fetch gripper in training (``arm`` or ``single-body``; ``None`` for the half-cheetah):
        pass it to ``gym.make(..., physics=...)`` to run the policy in the physics it learned in."""
        if self.task == "half-cheetah":
            return None
        physics = self.config.get("physics", "single-body")
        # `gripper`: the single-body model's earlier name, in older run folders.
        return "single-body" if physics == "gripper" else physics

    @property
    def contacts(self) -> str | None:
        """How the arm's contacts were solved in training (``rapier`` or ``with-weld``; ``None`` for the
        half-cheetah): pass it to ``gym.make(..., contacts=...)`` beside :attr:`physics`."""
        return None if self.task == "half-cheetah" else self.config.get("contacts", "rapier")

    @property
    def substeps(self) -> int | None:
        """rapier steps per action in training (``None`` for the half-cheetah; runs saved before the setting
        stepped as their physics model did then): pass it to ``gym.make(..., substeps=...)`` beside
        :attr:`physics`."""
        return None if self.task == "half-cheetah" else self.config.get("substeps")

    @property
    def obs_dim(self) -> int:
        """Length of the observation (without the goal)."""
        return self._core.obs_dim

    @property
    def action_dim(self) -> int:
        """Length of the action."""
        return self._core.action_dim

    def _rows(self, value: Any, width: int, what: str) -> tuple[np.ndarray, bool]:
        """``value`` as float32 rows ``[n, width]``, and whether it was one row."""
        array = np.asarray(value)
        if array.dtype.kind not in "fiu":
            raise TypeError(f"{what} must hold real numbers, got dtype {array.dtype}")
        if array.ndim not in (1, 2) or array.shape[-1] != width:
            raise ValueError(f"{what} must have shape ({width},) or (n, {width}) for a {self.task} policy, got {array.shape}")
        single = array.ndim == 1
        return np.ascontiguousarray(array.reshape(-1, width), dtype=np.float32), single

    def __call__(self, observation: Any) -> np.ndarray:
        """The actions for ``observation`` (one, or a batch along the first axis)."""
        if self._core.uses_goal:
            if not hasattr(observation, "keys") or "observation" not in observation or "desired_goal" not in observation:
                raise TypeError(f"a {self.task} policy takes an observation dict with 'observation' and 'desired_goal'")
            obs, single = self._rows(observation["observation"], self.obs_dim, "observation['observation']")
            goal, single_goal = self._rows(observation["desired_goal"], 3, "observation['desired_goal']")
            if single != single_goal or len(obs) != len(goal):
                raise ValueError(f"observation has {len(obs)} rows but desired_goal {len(goal)}")
            actions = self._core.act(obs, goal)
        else:
            obs, single = self._rows(observation, self.obs_dim, "observation")
            actions = self._core.act(obs, None)
        return actions[0] if single else actions

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True):
        """Stable-Baselines3's ``predict`` signature: ``(actions, None)``; the policy is deterministic."""
        return self(observation), None

    def __repr__(self) -> str:
        """The run folder and task."""
        return f"Policy({self.run_dir!r}, task={self.task!r}, checkpoint={self.checkpoint!r})"


def load_policy(run_dir: str | os.PathLike, checkpoint: str = "last") -> Policy:
    """Loads the policy of an ``agent`` run folder: ``config.json`` and ``checkpoint.safetensors``, or
    with ``checkpoint="best"`` ``best.safetensors``, or an exported ``policy.safetensors`` (see
    :class:`Policy`). ``run_dir`` may also name a shipped policy (:func:`pretrained`: ``"reach"``,
    ``"pick-place"``, ...) where no folder of that name exists.

    Raises:
        FileNotFoundError: the folder, its config.json or the checkpoint is missing.
        ValueError: ``checkpoint`` is neither ``"last"`` nor ``"best"``, or the config or checkpoint is
            malformed or does not fit the task.
    """
    name = os.fspath(run_dir)
    if not os.path.exists(name) and name in pretrained():
        return Policy(os.path.join(PRETRAINED_DIR, name), checkpoint)
    return Policy(run_dir, checkpoint)
