"""The native vector environment: ``gym.make_vec(id, num_envs=N)`` for every ``fetch_rapier`` id.

All ``N`` environments live in Rust and one ``step`` call steps them all, on a pool of threads with the
GIL released. It behaves as Gymnasium's ``SyncVectorEnv`` over ``N`` single environments made with the
same ids: the same observations, rewards, terminations, truncations and infos (``is_success`` and
``unstable``, each with its ``_key`` mask), with Gymnasium 1.x's next-step autoreset.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _checks, _core
from .envs import FETCH_TASKS, GYM_IDS, FetchRapierEnv, HalfCheetahRapierEnv


class FetchRapierVectorEnv(VectorEnv):
    """``num_envs`` environments of one task, stepped together in Rust.

    ``reset(seed=s)`` seeds environment ``i`` with ``s + i`` (a list gives one seed each; None continues
    each environment's stream, the very first reset drawing seeds from ``np_random``);
    ``options["reset_mask"]`` resets only the marked environments, and the Fetch tasks take ``object_xy``
    and ``goal`` as their single env does. An environment whose episode ended is reset at the next
    ``step`` (its action is ignored, its reward is 0). ``threads`` sets the pool size (default: all
    cores). With ``render_mode="rgb_array"``, ``render()`` gives a tuple of each environment's picture.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        num_envs: int,
        task: str = "reach",
        max_episode_steps: int | None = None,
        threads: int | None = None,
        render_mode: str | None = None,
        physics: str | None = None,
        contacts: str | None = None,
        substeps: int | None = None,
        width: int = 480,
        height: int = 480,
        default_camera_config: dict | None = None,
        **unknown: Any,
    ):
        """``num_envs`` environments of ``task`` (a simulator name or Gymnasium id), truncated after
        ``max_episode_steps`` steps (default: the task's own), the Fetch gripper moved by ``physics``
        (``"arm"``, the default, or ``"single-body"``) with its contacts solved by ``contacts`` (``"with-weld"``,
        the arm's default, or ``"rapier"``) in ``substeps`` rapier steps per action, as
        :class:`FetchRapierEnv`'s; the half-cheetah has one physics model and takes none of them."""
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        task = FETCH_TASKS.get(task, "half-cheetah" if task == "HalfCheetah-v5" else task)
        if task == "half-cheetah":
            accepted = ("max_episode_steps", "threads", "render_mode", *_checks.RENDER_KEYWORDS)
            _checks.no_unknown_keywords(unknown, accepted, "HalfCheetah-v5")
        elif task in GYM_IDS:
            accepted = ("max_episode_steps", "threads", "render_mode", "physics", "contacts", "substeps")
            accepted = (*accepted, *_checks.RENDER_KEYWORDS)
            _checks.no_unknown_keywords(unknown, accepted, GYM_IDS[task])
        for name, value in (("max_episode_steps", max_episode_steps), ("threads", threads)):
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1):
                raise ValueError(f"{name} must be None or a positive integer, got {value!r}")
        if task == "half-cheetah":
            for name, value in (("physics", physics), ("contacts", contacts), ("substeps", substeps)):
                if value is not None:
                    raise ValueError(f"{name}={value!r}: the half-cheetah has one physics model")
            picture = {"width": width, "height": height, "default_camera_config": default_camera_config}
            single = HalfCheetahRapierEnv(render_mode=render_mode, **picture)
            self.env_id = "HalfCheetah-v5"
        elif task in GYM_IDS:
            physics = "arm" if physics is None else physics
            picture = {"width": width, "height": height, "default_camera_config": default_camera_config}
            single = FetchRapierEnv(
                task, render_mode=render_mode, physics=physics, contacts=contacts, substeps=substeps, **picture
            )
            substeps = single.substeps
            self.env_id = GYM_IDS[task]
        else:
            raise ValueError(f"unknown task {task!r}; expected one of {sorted(GYM_IDS) + ['half-cheetah']}")
        self.task = task
        self.render_mode = render_mode
        self._single = single
        self._core = _core.VectorEnv(task, int(num_envs), max_episode_steps, threads, physics, contacts, substeps)
        self.num_envs = int(num_envs)
        self.single_observation_space = single.observation_space
        self.single_action_space = single.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._goals = task != "half-cheetah"
        self._seeded = False
        self._started = False
        self._last = None

    @property
    def max_episode_steps(self) -> int:
        """The step limit of an episode."""
        return self._core.max_episode_steps

    @property
    def threads(self) -> int:
        """Threads that step the environments."""
        return self._core.threads

    def _pack(self, obs, achieved, desired):
        """The batched observation of the core's arrays."""
        if self._goals:
            return {"observation": obs, "achieved_goal": achieved, "desired_goal": desired}
        return obs

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        """Resets the environments; returns ``(observations, infos)``."""
        options = dict(options) if options is not None else {}
        mask = options.pop("reset_mask", None)
        if mask is not None:
            if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
                raise ValueError(f"options['reset_mask'] must be a bool numpy array of shape ({self.num_envs},)")
            if not mask.any():
                raise ValueError("options['reset_mask'] must mark at least one environment")
        if self._goals:
            object_xy, goal = _checks.fetch_options(options, self.env_id)
        else:
            _checks.no_options(options, self.env_id)
            object_xy = goal = None
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs:
                raise ValueError(f"{len(seed)} seeds given for {self.num_envs} environments")
            seeds = [_checks.seed_value(s, f"seed[{i}]") for i, s in enumerate(seed)]
        else:
            first = _checks.seed_value(seed)
            if first + self.num_envs - 1 > _checks.MAX_SEED:
                raise ValueError(f"seed {first} + {self.num_envs - 1} environments passes 2**64 - 1")
            seeds = [first + i for i in range(self.num_envs)]
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            super().reset(seed=int(seed))
        if not self._seeded:
            seeds = [int(self.np_random.integers(2**63)) if s is None else s for s in seeds]
        self._seeded = True
        reset_mask = None if mask is None else [bool(m) for m in mask]
        obs, achieved, desired = self._core.reset(seeds, object_xy, goal, reset_mask)
        self._started = True
        self._last = self._pack(obs, achieved, desired)
        infos: dict[str, Any] = {}
        if not self._goals:
            x = self._core.x_positions()
            done = np.ones(self.num_envs, dtype=bool) if mask is None else mask.copy()
            infos = {"x_position": np.where(done, x, 0.0), "_x_position": done}
        return self._last, infos

    def step(self, actions: Any):
        """Steps every environment; returns ``(observations, rewards, terminations, truncations, infos)``."""
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = _checks.action_array(actions, (self.num_envs, *self.single_action_space.shape), "actions")
        obs, achieved, desired, rewards, terminated, truncated, success, unstable, autoreset, extra = self._core.step(a)
        self._last = self._pack(obs, achieved, desired)
        stepped = ~autoreset
        infos: dict[str, Any] = {}
        if self._goals:
            infos["is_success"] = np.where(stepped, success, 0.0)
            infos["_is_success"] = stepped.copy()
        else:
            for j, key in enumerate(("x_position", "x_velocity", "reward_forward", "reward_ctrl")):
                present = np.ones(self.num_envs, dtype=bool) if key == "x_position" else stepped.copy()
                infos[key] = np.where(present, extra[:, j], 0.0)
                infos[f"_{key}"] = present
        infos["unstable"] = unstable & stepped
        infos["_unstable"] = stepped.copy()
        # As in a SyncVectorEnv, a key that no environment reported this step is absent (all reset).
        for key in [k for k in infos if not k.startswith("_") and not infos[f"_{k}"].any()]:
            del infos[key], infos[f"_{key}"]
        return self._last, rewards, terminated, truncated, infos

    def render(self):
        """With ``render_mode="rgb_array"``, each environment's picture (see :meth:`FetchRapierEnv.render`),
        drawn on the environments' threads."""
        if self.render_mode is None:
            raise gym.error.Error(f"{self.env_id} was made without a render_mode; make it with render_mode='rgb_array' to render")
        if self._last is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        single = self._single
        return tuple(self._core.render(single.width, single.height, single._camera))

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any = None):
        """The Fetch tasks' sparse reward of goals or batches of goals (see ``FetchRapierEnv``)."""
        if not self._goals:
            raise AttributeError("HalfCheetah-v5 has no goals")
        return self._single.compute_reward(achieved_goal, desired_goal, info)

    def close_extras(self, **kwargs: Any):
        """Drops the Rust environments."""
        self._core = None
        self._last = None



class HalfCheetahRapierVectorEnv(FetchRapierVectorEnv):
    """``fetch_rapier/HalfCheetah-v5``'s vector env: :class:`FetchRapierVectorEnv` of the half-cheetah."""

    def __init__(
        self,
        num_envs: int,
        max_episode_steps: int | None = None,
        threads: int | None = None,
        render_mode: str | None = None,
        **unknown: Any,
    ):
        """``num_envs`` half-cheetahs, truncated after ``max_episode_steps`` steps (default 1000)."""
        super().__init__(num_envs, "half-cheetah", max_episode_steps, threads, render_mode, **unknown)
