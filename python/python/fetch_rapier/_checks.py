"""Argument checks shared by the environments, the vector environment and the policy.

Every check raises a Python exception whose message names the argument and what is wrong with it, so
that no bad value reaches the Rust side (which checks again, and never panics on input).
"""

from __future__ import annotations

import difflib
from typing import Any

import numpy as np

#: The largest seed the simulator's generator takes (seeds are unsigned 64-bit integers).
MAX_SEED = 2**64 - 1


def real_array(value: Any, what: str) -> np.ndarray:
    """``value`` as a numpy array of real numbers (floats, integers or booleans).

    Raises:
        TypeError: the values are not real numbers (strings, objects, complex numbers).
    """
    try:
        array = np.asarray(value)
    except (ValueError, TypeError) as e:
        raise TypeError(f"{what} must be an array of real numbers: {e}") from None
    if array.dtype.kind not in "fiub":
        raise TypeError(f"{what} must be an array of real numbers, got dtype {array.dtype}")
    return array


def action_array(action: Any, shape: tuple[int, ...], what: str = "action") -> np.ndarray:
    """``action`` as a C-contiguous float32 array of ``shape``, checked.

    Raises:
        TypeError: not real numbers.
        ValueError: the wrong shape, or NaN values (the simulator would otherwise read NaN as 0).
    """
    array = real_array(action, what)
    if array.shape != shape:
        raise ValueError(f"{what} must have shape {shape}, got {array.shape}")
    if array.dtype.kind == "f" and np.isnan(array).any():
        raise ValueError(f"{what} contains NaN")
    return np.ascontiguousarray(array, dtype=np.float32)


def seed_value(seed: Any, what: str = "seed") -> int | None:
    """``seed`` checked as None or an integer in ``[0, 2**64)``.

    Raises:
        TypeError: not an integer.
        ValueError: negative or too large.
    """
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"{what} must be None or a non-negative integer, got {type(seed).__name__}")
    seed = int(seed)
    if not 0 <= seed <= MAX_SEED:
        raise ValueError(f"{what} must be in [0, 2**64), got {seed}")
    return seed


def goal_rows(value: Any, what: str) -> np.ndarray:
    """A goal or batch of goals (last axis 3) as float32 rows ``[n, 3]``.

    Raises:
        TypeError: not real numbers.
        ValueError: the last axis is not 3.
    """
    array = real_array(value, what)
    if array.ndim == 0 or array.shape[-1] != 3:
        raise ValueError(f"{what} must have 3 components on its last axis, got shape {array.shape}")
    return np.ascontiguousarray(array.reshape(-1, 3), dtype=np.float32)


def fetch_options(options: Any, env_id: str) -> tuple[list[float] | None, list[float] | None]:
    """The ``reset`` options of a Fetch task: ``object_xy`` (the block's start on the table) and
    ``goal``; ``reset_mask`` is the vector env's and is not handled here.

    Raises:
        TypeError: options is not a dict.
        ValueError: an unknown key, or a value of the wrong length or with non-finite numbers.
    """
    if options is None:
        return None, None
    if not isinstance(options, dict):
        raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
    unknown = sorted(set(options) - {"object_xy", "goal"})
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown} for {env_id}; it takes 'object_xy' and 'goal'")
    out = []
    for key, length in (("object_xy", 2), ("goal", 3)):
        value = options.get(key)
        if value is None:
            out.append(None)
            continue
        array = real_array(value, f"options[{key!r}]").astype(np.float64)
        if array.shape != (length,):
            raise ValueError(f"options[{key!r}] must hold {length} numbers, got shape {array.shape}")
        if not np.isfinite(array).all():
            raise ValueError(f"options[{key!r}] must be finite, got {array.tolist()}")
        out.append([float(v) for v in array])
    return out[0], out[1]


def no_unknown_keywords(unknown: dict[str, Any], accepted: tuple[str, ...], env_id: str) -> None:
    """Checks that an environment's constructor got no keyword argument beyond ``accepted``; ``unknown``
    holds the others (its ``**kwargs``).

    Raises:
        ValueError: an unknown keyword, named beside the accepted ones (and the accepted one it is closest
            to, if any). A ValueError, as for unknown reset options, and not Python's TypeError, which
            ``gym.make`` would raise again with the registration's own keyword arguments appended.
    """
    if not unknown:
        return
    names = sorted(unknown)
    quoted = [repr(k) for k in accepted]
    takes = quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + f" and {quoted[-1]}"
    hints = []
    for name in names:
        close = difflib.get_close_matches(name, accepted, n=1)
        if close:
            hints.append(f"{name!r}: did you mean {close[0]!r}?")
    hint = f" ({'; '.join(hints)})" if hints else ""
    raise ValueError(f"unknown keyword argument(s) {names} for {env_id}; it takes {takes}{hint}")


#: The keywords of a renderer's picture, as gymnasium's MuJoCo environments name them.
RENDER_KEYWORDS = ("width", "height", "default_camera_config")


def picture_settings(width: Any, height: Any, default_camera_config: Any) -> tuple:
    """Checks a picture's size and camera; returns ``(width, height, camera)``, ``camera`` the
    ``(lookat, distance, azimuth, elevation, fovy)`` the renderer takes, or None for the task's default
    (gymnasium-robotics' camera for the Fetch tasks; for the half-cheetah one that follows its torso).
    ``default_camera_config`` is a fixed MuJoCo free camera: a dict of ``lookat`` (3 numbers, m),
    ``distance`` (m), ``azimuth`` and ``elevation`` (degrees), and optionally ``fovy`` (degrees, 45).

    Raises:
        ValueError: a size that is not an integer from 1 to 8192, or a camera key or value that is not one.
    """
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value <= 8192:
            raise ValueError(f"{name} must be an integer from 1 to 8192, got {value!r}")
    if default_camera_config is None:
        return int(width), int(height), None
    if not isinstance(default_camera_config, dict):
        raise ValueError(f"default_camera_config must be a dict, got {type(default_camera_config).__name__}")
    required, keys = ("lookat", "distance", "azimuth", "elevation"), ("lookat", "distance", "azimuth", "elevation", "fovy")
    unknown = sorted(set(default_camera_config) - set(keys))
    missing = [k for k in required if k not in default_camera_config]
    if unknown or missing:
        raise ValueError(
            f"default_camera_config takes {', '.join(required)} and optionally fovy; "
            f"unknown: {unknown}, missing: {missing}"
        )
    config = {**{"fovy": 45.0}, **default_camera_config}
    try:
        lookat = [float(v) for v in np.asarray(config["lookat"], dtype=float).reshape(-1)]
        numbers = [float(config[k]) for k in keys[1:]]
    except (TypeError, ValueError) as e:
        raise ValueError(f"default_camera_config must hold numbers: {e}") from None
    if len(lookat) != 3:
        raise ValueError(f"default_camera_config['lookat'] must hold 3 numbers, got {len(lookat)}")
    return int(width), int(height), (lookat, *numbers)


def no_options(options: Any, env_id: str) -> None:
    """Checks that a task without reset options got none.

    Raises:
        TypeError: options is not a dict.
        ValueError: any key.
    """
    if options is None:
        return
    if not isinstance(options, dict):
        raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
    if options:
        raise ValueError(f"unknown reset option(s) {sorted(options)} for {env_id}; it takes none")
