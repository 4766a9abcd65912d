"""`briq step --mode ch6`: the session of a chapter-6 controller (the framing is cli/step.py's).

:class:`Ch6Session` is cli/session.py's ``Session`` with its own ``respond`` and
``snapshot``, so the one read-answer-flush loop of ``briq step`` serves both;
the learning is :func:`briq.protocol.ch6.handle_ch6`, pure. The state file is the
same ``briq.step-state/1`` envelope (mode ``ch6``) around a ``briq.hier/1`` learner,
opened by the same lock and rule (``cli/session.open_locked``,
:func:`briq.protocol.state.resume`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from briq.agents.hierarchical import hier_to_dict
from briq.cli.files import SetupError
from briq.cli.run_ch6 import setup
from briq.cli.session import Session, fresh_seed, open_locked
from briq.cli.statefile import StateLock, load_state
from briq.protocol.ch6 import (
    Ch6ControllerParams,
    Ch6ControllerState,
    ch6_state_from,
    handle_ch6,
    init_ch6_state,
    migrate_ch6_state,
    parse_ch6_message,
)
from briq.protocol.state import resume, state_dict


@dataclass
class Ch6Session(Session):
    """cli/session.py's session around the pure chapter-6 controller: its own respond and snapshot."""

    params: Ch6ControllerParams  # type: ignore[assignment]
    state: Ch6ControllerState  # type: ignore[assignment]

    def snapshot(self) -> dict[str, Any]:
        s = self.state
        ids = None if s.robot_id is None else (s.robot_id,)
        learner = hier_to_dict(s.hier, self.params.config)
        return state_dict(
            "ch6", self.params.seed, ids, s.updates, self.rng, learner, t=s.t, episodes=s.episodes
        )

    def respond(self, obj: Any) -> tuple[Any, dict[str, Any]]:
        return handle_ch6(self.params, self.state, parse_ch6_message(obj), self.rng)


def start_ch6_session(
    *, arena: str | None, config_file: str | None, seed: int | None, state: str | None, save_every: int,
    explain: bool, force_config: bool = False,
) -> tuple[Ch6Session, StateLock | None]:  # fmt: skip
    """Configure, lock and open (or create) the state file; a problem is a SetupError.

    The state file is checked by the one rule of every mode
    (:func:`briq.protocol.state.resume`), after :func:`briq.protocol.ch6.migrate_ch6_state`
    has brought a file of an older briq up to date.
    """
    if explain:
        raise SetupError("--explain is for the fuzzy rewards of ch4; mode ch6 has none")
    cfg, track, _ = setup(arena, config_file, None)

    def opener(path: Path | None) -> Ch6Session:
        saved = load_state(path) if path is not None else None
        if saved is None:
            s = seed if seed is not None else fresh_seed()
            params = Ch6ControllerParams(cfg, track.name, track.size_mm, s)
            return Ch6Session(params, init_ch6_state(), np.random.default_rng(s), path, save_every)
        r = resume(
            migrate_ch6_state(saved), name=f"state file {path}", mode="ch6", seed=seed, n_robots=1,
            learner_from=lambda d: ch6_state_from(d, cfg), force_config=force_config,
        )  # fmt: skip
        rid = None if r.robot_ids is None else r.robot_ids[0]
        st = replace(r.learner, robot_id=rid, updates=r.updates)
        params = Ch6ControllerParams(cfg, track.name, track.size_mm, r.seed)
        return Ch6Session(params, st, r.rng, path, save_every).forced(r.forced)

    return open_locked(opener, state)
