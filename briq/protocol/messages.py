"""The messages of ``briq step``'s JSON-lines protocol, version 1, as objects.

:func:`decode_line` turns the bytes of one line into a JSON value (the strict
codec, :mod:`briq.codec`), :func:`parse_message` a JSON value into a
:class:`Hello`, :class:`EpisodeEnd` or :class:`ObservationMsg`, or raises
:class:`ProtocolError` with what was expected and what came. In-process users
(the simulator's loop) build the objects directly; :func:`message_to_dict` is the
way back to JSON for a controller over a pipe. ``docs/protocol.md`` is the
reference and ``briq/data/protocol.schema.json`` the machine-readable schema.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from briq import codec
from briq.tasks.observation import RESULTS, Observation, Snapshot

PROTOCOL_VERSION = 1
MAX_LINE_BYTES = codec.MAX_LINE_BYTES


class ProtocolError(ValueError):
    """A line that is not a valid protocol message; the message says what and where."""


@dataclass(frozen=True, slots=True)
class Hello:
    id: Any = None


@dataclass(frozen=True, slots=True)
class EpisodeEnd:
    result: str
    reason: str | None = None
    id: Any = None


@dataclass(frozen=True, slots=True)
class ObservationMsg:
    observation: Observation
    robot_ids: tuple[Any, ...]
    id: Any = None


Message = Hello | EpisodeEnd | ObservationMsg


def decode_line(raw: bytes) -> Any:
    """Bytes of one line (without its newline) → a JSON value, or ProtocolError."""
    if len(raw) > MAX_LINE_BYTES:
        raise ProtocolError(f"line is longer than {MAX_LINE_BYTES} bytes")
    try:
        return codec.loads(raw)
    except codec.JsonError as exc:
        raise ProtocolError(str(exc)) from None


_show = codec.show


def number(where: str, obj: Mapping[str, Any], key: str) -> float:
    """``obj[key]`` as a finite float; a ProtocolError names ``where.key`` and the value."""
    v = obj.get(key)
    if type(v) is float:  # the usual field (the codec yields no NaN, ±inf or huge ints)
        return v
    if key not in obj:
        raise ProtocolError(f"{where}.{key}: missing (expected a number)")
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ProtocolError(f"{where}.{key}: expected a number, got {_show(v)}")
    try:
        f = float(v)
    except OverflowError:
        f = math.inf
    if not math.isfinite(f):
        raise ProtocolError(f"{where}.{key}: expected a finite number, got {_show(v)}")
    return f


def mapping(where: str, v: Any) -> Mapping[str, Any]:
    """``v`` if it is a JSON object; a ProtocolError names ``where`` and the value."""
    if not isinstance(v, dict):
        raise ProtocolError(f"{where}: expected an object, got {_show(v)}")
    return v


MAX_ID_INT = 2**53
"""An integer id is echoed only within ±2^53, where every JSON parser holds it exactly."""


def identifier(where: str, v: Any) -> Any:
    """An id (a message's or a robot's): a string, or a finite number within ±2^53."""
    if (
        isinstance(v, bool)
        or not isinstance(v, str | int | float)
        or (isinstance(v, float) and not math.isfinite(v))
    ):
        raise ProtocolError(f"{where}: expected a string or a number, got {_show(v)}")
    if isinstance(v, int) and abs(v) > MAX_ID_INT:
        raise ProtocolError(
            f"{where}: an integer beyond ±2^53 is not echoed exactly by every JSON parser "
            f"(send it as a string), got {_show(v)}"
        )
    return v


def _poses(
    where: str, obj: Mapping[str, Any], n_robots: int
) -> tuple[Snapshot, tuple[Any, ...], tuple[float | None, ...]]:
    t = number(where, obj, "t")
    insect = mapping(f"{where}.insect", obj.get("insect"))
    pose = (
        number(f"{where}.insect", insect, "x"),
        number(f"{where}.insect", insect, "y"),
        number(f"{where}.insect", insect, "heading"),
    )
    robots = obj.get("robots")
    if not isinstance(robots, list):
        raise ProtocolError(
            f"{where}.robots: expected a list of {{id, x, y, heading}}, got {_show(robots)}"
        )
    if len(robots) != n_robots:
        raise ProtocolError(
            f"{where}.robots: this mode drives {n_robots} robot(s), got {len(robots)}"
        )
    ids, xy, headings = [], [], []
    for i, r in enumerate(robots):
        rw = f"{where}.robots[{i}]"
        r = mapping(rw, r)
        if "id" not in r:
            raise ProtocolError(f"{rw}.id: missing (expected a string or a number)")
        ids.append(identifier(f"{rw}.id", r["id"]))
        xy.append((number(rw, r, "x"), number(rw, r, "y")))
        headings.append(number(rw, r, "heading") if "heading" in r else None)
    if len(set(map(id_key, ids))) != len(ids):
        raise ProtocolError(f"{where}.robots: two robots have the same id in {_show(ids)}")
    return Snapshot(t, pose, xy[0], tuple(xy[1:])), tuple(ids), tuple(headings)


def id_key(v: Any) -> tuple[str, Any]:
    """An id compared as JSON compares it: 1 and 1.0 are one id, "1" another."""
    return ("s", v) if isinstance(v, str) else ("n", float(v))


M = TypeVar("M")


def parse_with(obj: Any, observation: Callable[[Mapping[str, Any]], M]) -> Hello | EpisodeEnd | M:
    """A decoded JSON value → ``hello``, ``episode_end`` (the same in every mode), or the
    ``observation`` that the mode's own ``observation`` reader makes of the object."""
    if not isinstance(obj, dict):
        raise ProtocolError(
            f"expected a JSON object, got {type(obj).__name__ if obj is not None else 'null'}"
        )
    typ = obj.get("type")
    msg_id = message_id(obj)  # a bad id is refused first, whatever the type
    if typ == "observation":
        return observation(obj)
    if typ == "hello":
        return Hello(msg_id)
    if typ == "episode_end":
        result = obj.get("result")
        if result not in RESULTS:
            raise ProtocolError(
                f"episode_end.result: expected success, failure or aborted, got {_show(result)}"
            )
        reason = obj.get("reason")
        if reason is not None and not isinstance(reason, str):
            raise ProtocolError(f"episode_end.reason: expected a string, got {_show(reason)}")
        return EpisodeEnd(result, reason, msg_id)
    if "type" not in obj:
        raise ProtocolError('missing "type" (expected observation, episode_end or hello)')
    raise ProtocolError(f"unknown type {_show(typ)} (expected observation, episode_end or hello)")


def message_id(obj: Mapping[str, Any]) -> Any:
    """A message's ``id`` (None without one), checked: a string or a number within ±2^53."""
    return identifier("id", obj["id"]) if "id" in obj else None


def parse_observation(obj: Mapping[str, Any], n_robots: int = 1) -> ObservationMsg:
    """An ``observation`` object of chapters 4 and 5 → :class:`ObservationMsg` (every robot)."""
    msg_id = message_id(obj)
    now, ids, headings = _poses("observation", obj, n_robots)
    spray = None
    if obj.get("spray_start") is not None:
        s = mapping("observation.spray_start", obj["spray_start"])
        spray, sids, _ = _poses("observation.spray_start", s, n_robots)
        if sids != ids:
            raise ProtocolError(
                f"observation.spray_start.robots: ids {codec.dumps(list(sids))} differ "
                f"from {codec.dumps(list(ids))}"
            )
    obs = Observation(now.t, now.insect, now.robot, spray, headings[0], now.others, headings[1:])
    return ObservationMsg(obs, ids, msg_id)


def parse_message(obj: Any, n_robots: int = 1) -> Message:
    """A decoded JSON value → a protocol message of chapters 4 and 5 (see docs/protocol.md)."""
    return parse_with(obj, lambda o: parse_observation(o, n_robots))


def _robot(rid: Any, xy: tuple[float, float], heading: float | None) -> dict[str, Any]:
    r = {"id": rid, "x": xy[0], "y": xy[1]}
    if heading is not None:
        r["heading"] = heading
    return r


def _poses_dict(
    s: Snapshot, ids: tuple[Any, ...], headings: tuple[float | None, ...]
) -> dict[str, Any]:
    return {
        "t": s.t,
        "insect": {"x": s.insect[0], "y": s.insect[1], "heading": s.insect[2]},
        "robots": [
            _robot(rid, xy, hd)
            for rid, xy, hd in zip(ids, s.robots, headings or (None,) * len(ids), strict=True)
        ],
    }


def message_to_dict(msg: Message) -> dict[str, Any]:
    """A message as the JSON object :func:`parse_message` reads back (every robot)."""
    if isinstance(msg, Hello):
        out: dict[str, Any] = {"type": "hello"}
    elif isinstance(msg, EpisodeEnd):
        out = {"type": "episode_end", "result": msg.result, "reason": msg.reason}
    else:
        o, ids = msg.observation, msg.robot_ids
        headings = (o.robot_heading, *o.other_headings)
        headings += (None,) * (len(ids) - len(headings))
        out = {"type": "observation", **_poses_dict(o.snapshot(), ids, headings)}
        if o.spray_start is not None:
            out["spray_start"] = _poses_dict(o.spray_start, ids, ())
    if msg.id is not None:
        out["id"] = msg.id
    return out
