"""The `briq step` session: the mutable shell around a pure controller, and its state file.

:class:`Session` is what one ``briq step`` process holds between lines (the
controller's state, its generator, what the state file holds), for every mode: what
a mode does of its own is its chapter's (``params.chapter``). :func:`start_session`
locks and opens the state file (:func:`open_session`: the one state-file rule,
:func:`briq.protocol.state.resume`). The read-answer loop is cli/step.py's; the
simulator's commands (cli/run.py) import this module, never cli/step.py.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from briq.cli.files import EX_TEMPFAIL, SetupError
from briq.cli.options import MAX_SEED
from briq.cli.statefile import (
    StateFileError,
    StateLock,
    StateLocked,
    check_links,
    load_state,
    save_state,
)
from briq.protocol import ControllerParams, ControllerState, decode_line, handle, parse
from briq.protocol.state import StateError, resume, state_dict

S = TypeVar("S", bound="Session")


class StateNotSaved(Exception):
    """A save failed; the session is back at its last saved state. The message says why."""


@dataclass
class Session:
    """The mutable shell around the pure controller: what one process holds between lines.

    ``saved`` and ``saved_rng`` are what the state file holds (with ``--state``): a
    failed save brings the session back to them, so that the brain never runs ahead
    of its file.
    """

    params: ControllerParams
    state: ControllerState
    rng: np.random.Generator
    state_path: Path | None = None
    save_every: int = 1
    unsaved: int = 0
    bad: bool = False
    io_failed: bool = False
    saved: ControllerState = field(init=False)
    saved_rng: dict[str, Any] = field(init=False)

    def __post_init__(self) -> None:
        self.mark_saved()

    def mark_saved(self) -> None:
        self.saved, self.saved_rng, self.unsaved = self.state, self.rng.bit_generator.state, 0

    def snapshot(self) -> dict[str, Any]:
        """What the state file holds (:func:`briq.protocol.state.state_dict`)."""
        s, p = self.state, self.params
        learner = p.chapter.learner_to_dict(p.config, s.learner)
        return state_dict(
            p.mode, p.seed, s.robot_ids, s.updates, self.rng, learner,
            **p.chapter.state_fields(s.learner),
        )  # fmt: skip

    def save(self, force: bool = False) -> None:
        """Write the state if anything changed: always when forced, else every ``save_every`` updates.

        Raises:
            StateNotSaved: the write failed; the session is back at its last saved state.
        """
        if self.state_path is None or self.unsaved == 0:
            return
        if force or self.unsaved >= self.save_every:
            try:
                save_state(self.state_path, self.snapshot())
            except OSError as exc:
                self.io_failed = True
                self.state, self.unsaved = self.saved, 0
                self.rng.bit_generator.state = self.saved_rng
                raise StateNotSaved(
                    f"state not saved: {self.state_path}: {exc.strerror or exc}; the learner is "
                    f"back at its last saved state (update {self.state.updates})"
                ) from None
            self.mark_saved()

    @property
    def saved_updates(self) -> int | None:
        """The update count the state file holds, or None without ``--state``."""
        return None if self.state_path is None else self.saved.updates

    def forced(self: S, forced: bool) -> S:
        """With ``--force-config`` the options overrode the file: it takes them at the next save."""
        if forced:
            self.unsaved = 1
        return self

    def update(self, state: ControllerState) -> None:
        """Take the controller's new state; it is saved when due."""
        if state is not self.state:
            self.state = state
            self.unsaved += 1

    def stamp(self, reply: dict[str, Any]) -> dict[str, Any]:
        """Add what the state file holds (``saved_updates``) to a reply, with ``--state``."""
        if self.state_path is not None:
            reply["saved_updates"] = self.saved_updates
        return reply

    def respond(self, obj: Any) -> tuple[Any, dict[str, Any]]:
        """A decoded line → (the controller's new state, its reply): the mode's pure ``handle``."""
        return handle(self.params, self.state, parse(self.params, obj), self.rng)

    def answer(self, raw: bytes) -> tuple[dict[str, Any], Any]:
        """One input line → (reply, what to log as input); a bad line raises a BAD_MESSAGE
        error, a failed save :class:`StateNotSaved`."""
        obj = decode_line(raw)
        new, reply = self.respond(obj)
        if reply["type"] == "hello":
            reply["seed"] = _seed_out(reply["seed"])
        self.update(new)
        self.save(force=reply["type"] == "episode_end")  # an episode's end is always saved
        return self.stamp(reply), obj


def fresh_seed() -> int:
    """A seed from fresh entropy, below 2^53."""
    return int(np.random.SeedSequence().entropy) % (MAX_SEED + 1)


def _seed_out(seed: int | None) -> int | str | None:
    """A seed as a reply carries it: an int up to :data:`MAX_SEED`, else (a state saved
    by an older briq) its decimal string."""
    return seed if seed is None or seed <= MAX_SEED else str(seed)


def open_session(
    params: ControllerParams, state: Path | None, save_every: int, force_config: bool = False
) -> Session:
    """A fresh session, or the one saved in ``state``, brought up to date by its chapter
    (``migrate``) and checked by the one state-file rule (:func:`briq.protocol.state.resume`,
    with the chapter's own conflicts, such as another rule base).

    A fresh session without a seed draws one from fresh entropy; it is reported in
    ``hello`` and saved, so that a run can be replayed.
    """
    saved = load_state(state) if state is not None else None
    if saved is None:
        seed = params.seed if params.seed is not None else fresh_seed()
        return Session(
            replace(params, seed=seed),
            ControllerState(params.chapter.init(params.config)),
            np.random.default_rng(seed),
            state_path=state,
            save_every=save_every,
        )
    chapter, config = params.chapter, params.config
    saved = chapter.migrate(saved)
    r = resume(
        saved, name=f"state file {state}", mode=params.mode, seed=params.seed,
        n_robots=params.n_robots, learner_from=lambda s: chapter.from_saved(config, s),
        conflicts=chapter.conflicts(config, saved), force_config=force_config,
    )  # fmt: skip
    session = Session(
        replace(params, seed=r.seed),
        ControllerState(r.learner, r.robot_ids, r.updates),
        r.rng,
        state_path=state,
        save_every=save_every,
    )
    return session.forced(r.forced)


def lock_state(path: Path) -> StateLock:
    """Take the state file's lock: held by another process is exit 75, unusable exit 2
    (a state that is no regular file is refused before a lock file is made beside it)."""
    lock = StateLock(path)
    try:
        check_links(path)
        lock.acquire()
    except StateLocked as exc:
        raise SetupError(str(exc), EX_TEMPFAIL) from None
    except StateFileError as exc:
        raise SetupError(str(exc)) from None
    return lock


def start_session(
    params: ControllerParams, state: str | None, save_every: int, force_config: bool = False
) -> tuple[Session, StateLock | None]:
    """Lock and open the state file (created at once, so a crash keeps the seed), or none.

    ``--state ''`` is refused: an empty name would silently run without persistence.
    """
    return open_locked(lambda path: open_session(params, path, save_every, force_config), state)


def open_locked(
    opener: Callable[[Path | None], S], state: str | None
) -> tuple[S, StateLock | None]:
    """Lock the state file, open the session (``opener``) and save a new state at once."""
    path = state_path(state)
    lock = lock_state(path) if path is not None else None
    with state_setup(lock, path):
        session = opener(path)
        if path is not None and not path.exists():
            save_state(path, session.snapshot())
    return session, lock


def state_path(state: str | None) -> Path | None:
    """``--state`` as a path; ``--state ''`` is refused (it would silently run without one)."""
    if state is not None and not state.strip():
        raise SetupError("--state: expected a file name, got an empty string")
    return Path(state) if state is not None else None


@contextlib.contextmanager
def state_setup(lock: StateLock | None, path: Path | None) -> Iterator[None]:
    """Open a locked state file: its links checked, its problems a SetupError (lock released)."""
    try:
        if path is not None:
            check_links(path)
        yield
    except (StateFileError, StateError) as exc:
        if lock is not None:
            lock.release()
        raise SetupError(str(exc)) from None
    except OSError as exc:
        if lock is not None:
            lock.release()
        raise SetupError(f"state file {path}: cannot write: {exc.strerror or exc}") from None
