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
"""

from __future__ import annotations

import os
import pathlib
from typing import Callable, Optional, Union

from . import _core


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


def train(
    task: str,
    *,
    callback: Optional[Callable[[dict], None]] = None,
    **settings,
) -> Union[pathlib.Path, list[pathlib.Path]]:
    """Trains ``task`` (``reach``, ``push``, ``pick-place``, ``slide`` or ``half-cheetah``) with ``settings``
    and returns the run folder (a list of them with ``seeds=[...]``). Raises ValueError for an unknown
    task or setting or a bad value, naming it; RuntimeError when the run fails (a run folder that already
    holds a run, a resume that disagrees with its run)."""
    if task not in _core.TASKS:
        raise ValueError(f"unknown task {task!r} (expected one of: {', '.join(_core.TASKS)})")
    args = [task]
    for name, value in settings.items():
        args += _flag(name, value)
    runs = [pathlib.Path(r) for r in _core.train(args, callback)]
    return runs if "seeds" in settings else runs[0]
