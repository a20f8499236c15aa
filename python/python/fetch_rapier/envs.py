"""Single Gymnasium environments: the four Fetch tasks and HalfCheetah, simulated in Rust.

The spaces are gymnasium-robotics' and Gymnasium's: a ``Dict`` of ``observation``, ``achieved_goal`` and
``desired_goal`` (float64) for the Fetch tasks, a float64 ``Box`` of 17 for HalfCheetah, and a float32
``Box`` action in ``[-1, 1]``. The simulator computes in float32; observations are those float32 values
held in float64.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _checks, _core

#: The Fetch tasks by Gymnasium id, as the simulator names them.
FETCH_TASKS = {
    "FetchReach-v4": "reach",
    "FetchPush-v4": "push",
    "FetchPickAndPlace-v4": "pick-place",
    "FetchSlide-v4": "slide",
}

#: Gymnasium id of each simulator task name (the inverse of :data:`FETCH_TASKS`).
GYM_IDS = {task: gym_id for gym_id, task in FETCH_TASKS.items()}


def _unstable_of(info: Any, shape: tuple[int, ...]) -> np.ndarray:
    """The ``unstable`` flags of one info dict or a sequence of them, as bools of ``shape``."""
    if isinstance(info, dict):
        flags = np.asarray(info.get("unstable", False), dtype=bool)
    elif info is None:
        flags = np.zeros(shape, dtype=bool)
    else:
        infos = list(np.asarray(info, dtype=object).reshape(-1))
        flags = np.array([bool(i.get("unstable", False)) if isinstance(i, dict) else False for i in infos])
    if flags.size == 1:
        return np.full(shape, bool(flags.reshape(-1)[0]))
    if flags.size != int(np.prod(shape)):
        raise ValueError(f"info holds {flags.size} entries for {int(np.prod(shape))} goals")
    return flags.reshape(shape)


class FetchRapierEnv(gym.Env):
    """A Fetch task (``reach``, ``push``, ``pick-place`` or ``slide``) on rapier, with gymnasium-robotics'
    observation, reward, success test, reset distribution and GoalEnv methods.

    ``reset(seed=s)`` reseeds the simulator's generator, so the same seed gives the same episode;
    ``reset()`` continues its stream (the first unseeded reset draws a seed from ``np_random``).
    ``reset(options={"object_xy": (x, y), "goal": (x, y, z)})`` prescribes the block's start and the goal.
    ``info["is_success"]`` is 1.0 within 5 cm of the goal; ``info["unstable"]`` marks a step after which
    the physics left its sane range (the episode then terminates). Truncation after 50 steps comes from
    the ``TimeLimit`` that ``gym.make`` adds.

    ``render_mode="rgb_array"``: ``render()`` returns the scene as the simulator holds it (the arm's links,
    the fingers, the robot's body, the table, the object, the goal marker), ``width`` x ``height`` (480 x 480,
    gymnasium-robotics' size), from gymnasium-robotics' default camera or ``default_camera_config`` (see
    ``picture_settings`` in ``_checks``), drawn in software by the extension.

    ``physics`` is what moves the gripper: ``"arm"`` (the default, the simulated 7-joint arm behind
    MuJoCo's weld) or ``"single-body"`` (the single-body model with the arm's effects fitted, about ten times
    faster), as the ``agent`` binary's ``--physics``; ``contacts`` how the contacts are solved:
    ``"with-weld"`` (in one problem with the arm's weld, MuJoCo's way; the arm's default) or ``"rapier"``
    (rapier's solver; the single-body model's default and only one), as its ``--contacts``; ``substeps``
    the rapier steps per action, each of 40 ms / ``substeps`` (``None``: the task's, as the binary trains it: 10
    on the arm, 20 for slide on the arm, 4 on the single-body model; 20 are MuJoCo's 2 ms), as its
    ``--substeps``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        task: str = "reach",
        render_mode: str | None = None,
        physics: str = "arm",
        contacts: str | None = None,
        substeps: int | None = None,
        width: int = 480,
        height: int = 480,
        default_camera_config: dict | None = None,
        **unknown: Any,
    ):
        """Makes the task ``task`` (``reach``, ``push``, ``pick-place``, ``slide`` or the Gymnasium id).

        Raises:
            ValueError: an unknown task, a bad value, or a keyword argument it does not take.
        """
        task = FETCH_TASKS.get(task, task)
        if task not in GYM_IDS:
            raise ValueError(f"unknown Fetch task {task!r}; expected one of {sorted(GYM_IDS)} or {sorted(FETCH_TASKS)}")
        # The task is named by the id, so only the other keywords are listed.
        accepted = ("render_mode", "physics", "contacts", "substeps", *_checks.RENDER_KEYWORDS)
        _checks.no_unknown_keywords(unknown, accepted, GYM_IDS[task])
        self.width, self.height, self._camera = _checks.picture_settings(width, height, default_camera_config)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not supported; the Fetch tasks render 'rgb_array' (or None)")
        if not isinstance(physics, str):
            raise ValueError(f"physics must be 'arm' or 'single-body', got {physics!r}")
        if contacts is not None and not isinstance(contacts, str):
            raise ValueError(f"contacts must be 'rapier' or 'with-weld', got {contacts!r}")
        if substeps is not None and (
            isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1
        ):
            raise ValueError(f"substeps must be None or a positive integer, got {substeps!r}")
        self.task = task
        self.render_mode = render_mode
        self._core = _core.SingleEnv(task, physics, contacts, None if substeps is None else int(substeps))
        #: What moves the gripper: ``physics`` by its name (``gripper``, its earlier name, reads as ``single-body``).
        self.physics = self._core.physics
        #: How the contacts are solved: ``contacts``, or the physics model's default when it is None.
        self.contacts = self._core.contacts
        #: rapier steps per action: ``substeps``, or the task's default when it is None.
        self.substeps = self._core.substeps
        facts = self._core.fetch_task()
        has_object, block_gripper, threshold, height_offset, table_center, table_urdf, object_urdf = facts
        self.has_object = has_object
        self.block_gripper = block_gripper
        self.distance_threshold = float(threshold)
        #: Height of the object's centre resting on the table, measured as gymnasium-robotics measures its
        #: ``height_offset`` (after the object settles): the height of on-table goals.
        self.height_offset = float(height_offset)
        box = lambda n: spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)  # noqa: E731
        self.observation_space = spaces.Dict(
            {"observation": box(self._core.obs_dim), "achieved_goal": box(3), "desired_goal": box(3)}
        )
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self._seeded = False
        self._last = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Starts an episode; returns ``(observation dict, {})``."""
        seed = _checks.seed_value(seed)
        object_xy, goal = _checks.fetch_options(options, GYM_IDS[self.task])
        super().reset(seed=seed)
        if seed is None and not self._seeded:
            seed = int(self.np_random.integers(2**63))
        self._seeded = True
        obs, achieved, desired = self._core.reset(seed, object_xy, goal)
        self._last = {"observation": obs, "achieved_goal": achieved, "desired_goal": desired}
        return self._last, {}

    def step(self, action: Any):
        """One control step (40 ms); returns ``(obs, reward, terminated, truncated, info)``."""
        if self._last is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = _checks.action_array(action, (4,))
        obs, achieved, desired, reward, terminated, success, unstable, _ = self._core.step(a)
        self._last = {"observation": obs, "achieved_goal": achieved, "desired_goal": desired}
        return self._last, reward, terminated, False, {"is_success": 1.0 if success else 0.0, "unstable": unstable}

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any = None) -> SupportsFloat | np.ndarray:
        """The sparse reward (0 within 5 cm, else -1) of goals or batches of goals (last axis 3), as
        ``step`` computes it; a float for one goal, a float64 array of the batch shape otherwise."""
        achieved = _checks.real_array(achieved_goal, "achieved_goal")
        desired = _checks.real_array(desired_goal, "desired_goal")
        try:
            achieved, desired = np.broadcast_arrays(achieved, desired)
        except ValueError:
            raise ValueError(
                f"achieved_goal {achieved.shape} and desired_goal {desired.shape} do not broadcast together"
            ) from None
        shape = achieved.shape[:-1] if achieved.ndim else ()
        rewards = self._core.compute_reward(
            _checks.goal_rows(achieved, "achieved_goal"), _checks.goal_rows(desired, "desired_goal")
        )
        return float(rewards[0]) if shape == () else rewards.reshape(shape)

    def compute_terminated(self, achieved_goal: Any, desired_goal: Any, info: Any = None) -> bool | np.ndarray:
        """Whether the transitions ended their episodes: never by the goal (as in gymnasium-robotics),
        only where ``info["unstable"]`` says the physics failed; a bool, or an array of the batch shape."""
        shape = np.broadcast_shapes(np.shape(achieved_goal)[:-1], np.shape(desired_goal)[:-1])
        flags = _unstable_of(info, shape)
        return bool(flags) if shape == () else flags

    def compute_truncated(self, achieved_goal: Any, desired_goal: Any, info: Any = None) -> bool | np.ndarray:
        """Always false: the time limit truncates, not the goal (as in gymnasium-robotics); a bool, or an
        array of the batch shape."""
        shape = np.broadcast_shapes(np.shape(achieved_goal)[:-1], np.shape(desired_goal)[:-1])
        return False if shape == () else np.zeros(shape, dtype=bool)

    def render(self):
        """With ``render_mode="rgb_array"``, the current state as a ``uint8`` array ``[height, width, 3]``."""
        if self.render_mode is None:
            raise gym.error.Error(
                f"{GYM_IDS[self.task]} was made without a render_mode; make it with render_mode='rgb_array' to render"
            )
        if self._last is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        return self._core.render(self.width, self.height, self._camera)

    def render_mask(self):
        """What each pixel of :meth:`render`'s picture shows, as a ``uint8`` array ``[height, width]``: 0
        nothing, 1 the robot, 2 the object, 3 the table, 4 the floor, 5 the goal marker, as MuJoCo's
        segmentation rendering gives it by geom."""
        if self._last is None:
            raise gym.error.ResetNeeded("call reset() before render_mask()")
        return self._core.render_mask(self.width, self.height, self._camera)


class HalfCheetahRapierEnv(gym.Env):
    """Gymnasium's ``HalfCheetah-v5`` on rapier: 17 observations (``qpos[1:]``, ``qvel``), 6 torques in
    ``[-1, 1]``, reward ``x_velocity - 0.1 |a|²``, Gymnasium's info keys (``x_position``, ``x_velocity``,
    ``reward_forward``, ``reward_ctrl``) and its reset noise. ``terminated`` is true only when the physics
    failed (``info["unstable"]``). ``render_mode="rgb_array"`` draws the capsules on a checkered floor, by
    default from 4 m looking at the torso (``width``, ``height`` and ``default_camera_config`` as
    :class:`FetchRapierEnv`'s).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        default_camera_config: dict | None = None,
        **unknown: Any,
    ):
        """Makes the task.

        Raises:
            ValueError: a render mode, or a keyword argument it does not take.
        """
        _checks.no_unknown_keywords(unknown, ("render_mode", *_checks.RENDER_KEYWORDS), "HalfCheetah-v5")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not supported; HalfCheetah-v5 renders 'rgb_array' (or None)")
        self.width, self.height, self._camera = _checks.picture_settings(width, height, default_camera_config)
        self.render_mode = render_mode
        self._core = _core.SingleEnv("half-cheetah")
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(self._core.obs_dim,), dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self._core.action_dim,), dtype=np.float32)
        self._seeded = False
        self._started = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Starts an episode; returns ``(observation, {"x_position": x})``."""
        seed = _checks.seed_value(seed)
        _checks.no_options(options, "HalfCheetah-v5")
        super().reset(seed=seed)
        if seed is None and not self._seeded:
            seed = int(self.np_random.integers(2**63))
        self._seeded = True
        obs, _, _ = self._core.reset(seed)
        self._started = True
        # The reset noise moves qpos[0] too, which the observation leaves out.
        return obs, {"x_position": self._core.x_position()}

    def step(self, action: Any):
        """One control step (50 ms); returns ``(obs, reward, terminated, truncated, info)``."""
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = _checks.action_array(action, self.action_space.shape)
        obs, _, _, reward, terminated, _, unstable, extra = self._core.step(a)
        x_position, x_velocity, reward_forward, reward_ctrl = extra
        info = {
            "x_position": x_position,
            "x_velocity": x_velocity,
            "reward_forward": reward_forward,
            "reward_ctrl": reward_ctrl,
            "unstable": unstable,
        }
        return obs, reward, terminated, False, info

    def render(self):
        """With ``render_mode="rgb_array"``, the current state as a ``uint8`` array ``[height, width, 3]``."""
        if self.render_mode is None:
            raise gym.error.Error(
                "HalfCheetah-v5 was made without a render_mode; make it with render_mode='rgb_array' to render"
            )
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before render()")
        return self._core.render(self.width, self.height, self._camera)
