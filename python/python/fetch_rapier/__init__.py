"""fetch_rapier: the Fetch tasks and HalfCheetah on the rapier physics engine, for Gymnasium.

Importing the package registers, in the ``fetch_rapier`` namespace, ``FetchReach-v4``, ``FetchPush-v4``,
``FetchPickAndPlace-v4``, ``FetchSlide-v4`` (50 steps an episode) and ``HalfCheetah-v5`` (1000), each with
a native vector env for ``gym.make_vec``::

    import gymnasium as gym
    import fetch_rapier

    env = gym.make("fetch_rapier/FetchPickAndPlace-v4")
    envs = gym.make_vec("fetch_rapier/FetchPickAndPlace-v4", num_envs=16)
    policy = fetch_rapier.load_policy("runs/pick-place-0-...")
    run = fetch_rapier.train("pick-place", seed=0)   # as `agent pick-place --seed 0`
"""

from __future__ import annotations

import os

# The trainer runs its two halves of each TD3 update on threads of its own; matrixmultiply's own threads
# on top of them would only queue (the agent binary sets the same before its first product). Set before
# the extension loads; a value in the environment wins.
os.environ.setdefault("MATMUL_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402

from . import _core  # noqa: E402
from .envs import FETCH_TASKS, GYM_IDS, FetchRapierEnv, HalfCheetahRapierEnv  # noqa: E402
from .policy import Policy, load_policy, pretrained  # noqa: E402
from .train import TASKS, train  # noqa: E402
from .vector import FetchRapierVectorEnv, HalfCheetahRapierVectorEnv  # noqa: E402

__version__ = _core.__version__

#: The registered ids, each with its ``max_episode_steps`` (gymnasium-robotics' and Gymnasium's).
ENV_IDS = {
    "fetch_rapier/FetchReach-v4": 50,
    "fetch_rapier/FetchPush-v4": 50,
    "fetch_rapier/FetchPickAndPlace-v4": 50,
    "fetch_rapier/FetchSlide-v4": 50,
    "fetch_rapier/HalfCheetah-v5": 1000,
}


def _register() -> None:
    """Registers every id of :data:`ENV_IDS` that is not registered yet."""
    for env_id, steps in ENV_IDS.items():
        if env_id in gym.registry:
            continue
        name = env_id.split("/", 1)[1]
        if name in FETCH_TASKS:
            gym.register(
                id=env_id,
                entry_point="fetch_rapier.envs:FetchRapierEnv",
                vector_entry_point="fetch_rapier.vector:FetchRapierVectorEnv",
                max_episode_steps=steps,
                kwargs={"task": FETCH_TASKS[name]},
            )
        else:
            gym.register(
                id=env_id,
                entry_point="fetch_rapier.envs:HalfCheetahRapierEnv",
                vector_entry_point="fetch_rapier.vector:HalfCheetahRapierVectorEnv",
                max_episode_steps=steps,
                kwargs={},
            )


_register()

__all__ = [
    "ENV_IDS",
    "FETCH_TASKS",
    "GYM_IDS",
    "FetchRapierEnv",
    "FetchRapierVectorEnv",
    "HalfCheetahRapierEnv",
    "HalfCheetahRapierVectorEnv",
    "Policy",
    "TASKS",
    "load_policy",
    "pretrained",
    "train",
]
