"""Gymnasium and PettingZoo environments over briq's simulator (the optional extra ``gym``).

``import briq.envs`` registers ``briq/Beetle-v0`` with Gymnasium, so that
``gymnasium.make("briq/Beetle-v0")`` makes a :class:`BeetleEnv`; without the import,
``gymnasium.make("briq.envs:briq/Beetle-v0")`` imports this module first (Gymnasium
1.x has no plugin entry points: its ``make`` imports the module named before the
colon). :class:`BeetleParallelEnv` (chapter 5's two robots, PettingZoo's parallel API)
is imported on first use, so that a missing pettingzoo costs only that class.

``import briq`` does not import this package: gymnasium is optional. Without it,
this import raises an ImportError naming the extra (``pip install "briq[gym]"``).
"""

from __future__ import annotations

from typing import Any

from briq.envs._deps import require

require("gymnasium", "briq.envs")

import gymnasium  # noqa: E402

from briq.envs._core import EnvError, EnvState  # noqa: E402
from briq.envs.beetle import BeetleEnv  # noqa: E402
from briq.envs.drive import DrivenEpisode, learner_episode, team_episode  # noqa: E402

ENV_ID = "briq/Beetle-v0"
"""The Gymnasium id of :class:`BeetleEnv`."""


def register_envs() -> None:
    """Register ``briq/Beetle-v0`` with Gymnasium (again: a no-op).

    No ``max_episode_steps``: the thesis' limit is 25 minutes of simulated time, which
    the env truncates itself (the simulator's time-out), not a number of steps.
    """
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="briq.envs.beetle:BeetleEnv")


register_envs()


def __getattr__(name: str) -> Any:
    if name == "BeetleParallelEnv":
        from briq.envs.parallel import BeetleParallelEnv

        return BeetleParallelEnv
    raise AttributeError(f"module 'briq.envs' has no attribute {name!r}")


__all__ = [
    "ENV_ID",
    "BeetleEnv",
    "BeetleParallelEnv",  # imported on first use, by __getattr__
    "DrivenEpisode",
    "EnvError",
    "EnvState",
    "learner_episode",
    "register_envs",
    "team_episode",
]
