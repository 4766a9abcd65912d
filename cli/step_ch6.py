"""`briq step --mode ch6`: the session of a chapter-6 controller (the framing is cli/step.py's).

:class:`Ch6Session` is cli/step.py's ``Session`` with its own ``snapshot`` and
``answer``, so the one read-answer-flush loop of ``briq step`` serves both;
the learning is :func:`briq.protocol.ch6.handle_ch6`, pure. The state file is the
same ``briq.step-state/1`` envelope (mode ``ch6``) around a ``briq.hier/1`` learner.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

import briq
from briq.agents.hierarchical import HierStateError, hier_from_dict, hier_to_dict
from briq.cli.files import SetupError
from briq.cli.run_ch6 import setup
from briq.cli.statefile import STATE_SCHEMA, StateFileError, StateLock, load_state, save_state
from briq.cli.step import Session, fresh_seed, state_path, state_setup
from briq.protocol import decode_line
from briq.protocol.ch6 import (
    Ch6ControllerParams,
    Ch6ControllerState,
    handle_ch6,
    init_ch6_state,
    parse_ch6_message,
)


@dataclass
class Ch6Session(Session):
    """cli/step.py's session around the pure chapter-6 controller: its own snapshot and answer."""

    params: Ch6ControllerParams  # type: ignore[assignment]
    state: Ch6ControllerState  # type: ignore[assignment]

    def snapshot(self) -> dict[str, Any]:
        return {
            "schema": STATE_SCHEMA,
            "briq": briq.__version__,
            "mode": "ch6",
            "seed": self.params.seed,
            "robot_id": self.state.robot_id,
            "t": self.state.t,
            "episodes": self.state.episodes,
            "rng": self.rng.bit_generator.state,
            "learner": hier_to_dict(self.state.hier, self.params.config),
        }

    def answer(self, raw: bytes) -> tuple[dict[str, Any], Any]:
        """One input line → (reply, what to log as input); a bad line raises ProtocolError."""
        obj = decode_line(raw)
        new, reply = handle_ch6(self.params, self.state, parse_ch6_message(obj), self.rng)
        if new is not self.state:
            new = replace(new, updates=self.state.updates + 1)
        self.update(new)  # type: ignore[arg-type]
        self.save(force=reply["type"] == "episode_end")  # an episode's end is always saved
        return reply, obj


def start_ch6_session(
    *, arena: str | None, config_file: str | None, seed: int | None, state: str | None, save_every: int,
    explain: bool, lock_state: Any,
) -> tuple[Ch6Session, StateLock | None]:  # fmt: skip
    """Configure, lock and open (or create) the state file; a problem is a SetupError."""
    if explain:
        raise SetupError("--explain is for the fuzzy rewards of ch4; mode ch6 has none")
    cfg, track, _ = setup(arena, config_file, None)
    path = state_path(state)
    lock = lock_state(path) if path is not None else None
    with state_setup(lock, path):
        saved = load_state(path) if path is not None else None
        if saved is None:
            s = seed if seed is not None else fresh_seed()
            params = Ch6ControllerParams(cfg, track.name, track.size_mm, s)
            session = Ch6Session(
                params, init_ch6_state(), np.random.default_rng(s), path, save_every
            )
            if path is not None:
                save_state(path, session.snapshot())
            return session, lock
        if saved.get("mode") != "ch6":
            raise StateFileError(
                f"state file {path} was written by mode {saved.get('mode')!r}, not 'ch6'; it was left untouched"
            )
        try:
            hier = hier_from_dict(saved.get("learner"), cfg)
        except HierStateError as exc:
            raise StateFileError(
                f"state file {path}: learner: {exc}; it was left untouched"
            ) from None
        rng = np.random.default_rng()
        try:
            rng.bit_generator.state = saved["rng"]
        except (KeyError, TypeError, ValueError) as exc:
            raise StateFileError(
                f"state file {path}: rng: not a PCG64 state ({exc}); it was left untouched"
            ) from None
        t, eps = saved.get("t"), saved.get("episodes")
        if not (t is None or isinstance(t, int | float)) or not isinstance(eps, int):
            raise StateFileError(
                f"state file {path}: t or episodes unusable; it was left untouched"
            )
        params = Ch6ControllerParams(cfg, track.name, track.size_mm, saved.get("seed"))
        st = replace(init_ch6_state(), hier=hier, robot_id=saved.get("robot_id"), t=t, episodes=eps)
        return Ch6Session(params, st, rng, path, save_every), lock
