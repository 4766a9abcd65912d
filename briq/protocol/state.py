"""The state file of ``briq step`` as data: one rule for every mode (docs/protocol.md, "Durable state").

The shell reads, locks and writes the file (``cli/statefile.py``); what the file holds
and when it may be resumed is decided here, the same way for every mode (#22):

- :func:`state_dict` is what a save writes: the envelope ``briq.step-state/1`` (mode,
  seed, robot ids, update count, RNG state), the mode's own fields and its learner;
- :func:`resume` checks what a load read against the options: the mode, a ``--seed``
  other than the saved one (and the caller's other conflicts, such as the rule base),
  refused unless ``force_config``; the learner, through the mode's own reader; the
  update count, the seed, the RNG state and the robot ids. Every refusal is a
  :class:`StateError` naming the file and the field; the file is left untouched.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np

from briq._version import __version__
from briq.agents.common import MAX_COUNT
from briq.codec import show
from briq.protocol.messages import ProtocolError, parse_message

STATE_SCHEMA = "briq.step-state/1"

L = TypeVar("L")


class StateError(ValueError):
    """A saved state that cannot be resumed under these options; the message says which and why."""


@dataclass(frozen=True, slots=True)
class Resumed(Generic[L]):
    """What a checked state file holds. ``forced``: ``--force-config`` let the options
    override it, so the file takes them at the next save."""

    learner: L
    seed: int | None
    robot_ids: tuple[Any, ...] | None
    updates: int
    rng: np.random.Generator
    forced: bool = False


def state_dict(
    mode: str,
    seed: int | None,
    robot_ids: tuple[Any, ...] | None,
    updates: int,
    rng: np.random.Generator,
    learner: dict[str, Any],
    **fields: Any,
) -> dict[str, Any]:
    """The JSON-ready state file: the envelope, the mode's own ``fields``, the learner."""
    return {
        "schema": STATE_SCHEMA,
        "briq": __version__,
        "mode": mode,
        "seed": seed,
        "robot_ids": None if robot_ids is None else list(robot_ids),
        "updates": updates,
        "rng": rng.bit_generator.state,
        **fields,
        "learner": learner,
    }


def resume(
    saved: Mapping[str, Any],
    *,
    name: str,
    mode: str,
    seed: int | None,
    n_robots: int,
    learner_from: Callable[[Mapping[str, Any]], L],
    conflicts: Sequence[str] = (),
    force_config: bool = False,
) -> Resumed[L]:
    """Check a loaded state file (``name`` in the messages) against the options (module docstring).

    ``learner_from`` reads the mode's learner (and its own fields) from the whole file,
    raising a ``ValueError`` that names the problem. A ``--seed`` other than the saved
    one, and each of ``conflicts``, is refused with both values named unless
    ``force_config``: then the option wins (a new seed restarts the random stream).
    A state without ``updates`` (saved before #11) counts from 0.
    """
    if saved.get("mode") != mode:
        raise StateError(
            f"{name} was written by mode {saved.get('mode')!r}, not {mode!r}; it was left untouched"
        )
    theirs = saved.get("seed")
    found = list(conflicts)
    if seed is not None and seed != theirs:
        found.append(f"seed: the state has {theirs!r}, --seed gives {seed}")
    if found and not force_config:
        raise StateError(
            f"{name} contradicts the options ({'; '.join(found)}); drop the options, or give "
            "--force-config to resume under them; it was left untouched"
        )
    try:
        learner = learner_from(saved)
    except ValueError as exc:
        raise StateError(f"{name}: {exc}; it was left untouched") from None
    updates = saved.get("updates", 0)
    if type(updates) is not int or not 0 <= updates <= MAX_COUNT:
        raise StateError(
            f"{name}: updates must be a non-negative integer, got {show(updates)}; "
            "it was left untouched"
        )
    if theirs is not None and (type(theirs) is not int or theirs < 0):
        raise StateError(
            f"{name}: seed must be a non-negative integer or null, got {show(theirs)}; "
            "it was left untouched"
        )
    rng = np.random.default_rng()
    if seed is not None and seed != theirs:  # --force-config: the option wins
        theirs, rng = seed, np.random.default_rng(seed)
    else:
        problem = pcg64_problem(saved.get("rng"))
        if problem is None:
            try:
                rng.bit_generator.state = saved["rng"]
            except (TypeError, ValueError, OverflowError) as exc:  # checked, but numpy decides
                problem = show(exc)
        if problem is not None:
            raise StateError(f"{name}: rng: not a PCG64 state ({problem}); it was left untouched")
    return Resumed(
        learner, theirs, _robot_ids(saved, name, mode, n_robots), updates, rng, bool(found)
    )


def pcg64_problem(rng: Any) -> str | None:
    """Why ``rng`` is not a state of numpy's PCG64 generator (None when it is one).

    Checked here, field by field, rather than left to numpy: numpy 1.26 takes a state
    of -1 (wrapping it) and ``has_uint32 = 2``, which numpy 2 refuses, so the same
    file would load or not by the numpy installed.

    >>> pcg64_problem(np.random.default_rng(1).bit_generator.state) is None
    True
    >>> pcg64_problem({"bit_generator": "PCG64", "state": {"state": -1, "inc": 1},
    ...                "has_uint32": 0, "uinteger": 0})
    'state.state must be an integer in [0, 2^128), got -1'
    """
    if not isinstance(rng, dict):
        return f"expected a table, got {show(rng)}"
    if rng.get("bit_generator") != "PCG64":
        return f'bit_generator must be "PCG64", got {show(rng.get("bit_generator"))}'
    inner = rng.get("state")
    if not isinstance(inner, dict):
        return f"state must be a table of state and inc, got {show(inner)}"
    for key in ("state", "inc"):
        v = inner.get(key)
        if type(v) is not int or not 0 <= v < 1 << 128:
            return f"state.{key} must be an integer in [0, 2^128), got {show(v)}"
    if inner["inc"] % 2 == 0:
        return f"state.inc must be odd (PCG64's increment always is), got {inner['inc']}"
    h = rng.get("has_uint32")
    if type(h) is not int or h not in (0, 1):
        return f"has_uint32 must be 0 or 1, got {show(h)}"
    u = rng.get("uinteger")
    if type(u) is not int or not 0 <= u < 1 << 32:
        return f"uinteger must be an integer in [0, 2^32), got {show(u)}"
    return None


def _robot_ids(saved: Mapping[str, Any], name: str, mode: str, n: int) -> tuple[Any, ...] | None:
    """The saved robot ids: null, or ``n`` distinct ids an observation could carry."""
    ids = saved.get("robot_ids")
    if ids is None:
        return None
    try:
        ok = (
            isinstance(ids, list)
            and len(ids) == n
            and parse_message(
                {"type": "observation", "t": 0.0, "insect": {"x": 0, "y": 0, "heading": 0},
                 "robots": [{"id": i, "x": 0, "y": 0} for i in ids]}, n,
            ) is not None
        )  # fmt: skip
    except ProtocolError:  # the ids an observation could not carry (a twin, beyond 2^53)
        ok = False
    if not ok:
        raise StateError(
            f"{name}: robot_ids must be null or {n} distinct ids (strings, or numbers within "
            f"±2^53) for mode {mode}, got {show(ids)}; it was left untouched"
        )
    return tuple(ids)
