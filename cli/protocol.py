"""The `briq step` JSON-lines protocol, version 1: pure parsing and formatting.

No I/O here: ``decode_line`` turns one input line into a message or raises
:class:`ProtocolError` with what was expected and what came; the ``*_reply``
functions build the reply objects. ``docs/protocol.md`` is the reference and
``briq/data/protocol.schema.json`` the machine-readable schema.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from json.encoder import c_make_encoder, encode_basestring_ascii  # type: ignore[attr-defined]
from typing import Any

import briq

PROTOCOL_VERSION = 1
MAX_LINE_BYTES = 1 << 20
TYPES = ("observation", "episode_end", "hello")


TOO_DEEP = "not JSON that briq reads: nested deeper than Python's recursion limit"
"""The error of a line whose nesting Python's decoder cannot follow (not a crash)."""


class ProtocolError(ValueError):
    """A line that is not a valid protocol message; the message says what and where."""


@dataclass(frozen=True, slots=True)
class Hello:
    id: Any


@dataclass(frozen=True, slots=True)
class EpisodeEnd:
    result: str
    reason: str | None
    id: Any


@dataclass(frozen=True, slots=True)
class ObservationMsg:
    observation: briq.Observation
    robot_ids: tuple[Any, ...]
    id: Any


def _reject_constant(token: str) -> Any:
    raise ProtocolError(f"{token} is not allowed (expected a finite number)")


_ENCODER = json.JSONEncoder(
    allow_nan=False, separators=(",", ":"), check_circular=False
)  # replies are trees


_DECODER = json.JSONDecoder(
    parse_constant=_reject_constant
)  # built once: json.loads would build one per line


_SCAN = _DECODER.scan_once


_ONE_SHOT = (
    None
    if c_make_encoder is None
    else c_make_encoder(
        None, _ENCODER.default, encode_basestring_ascii, None, ":", ",", False, False, False
    )
)  # what _ENCODER.encode builds on every call, built once


def dumps(obj: Any) -> str:
    """One compact JSON line; NaN and Infinity can never be written."""
    if _ONE_SHOT is None or type(obj) is not dict:
        return _ENCODER.encode(obj)
    return "".join(_ONE_SHOT(obj, 0))


def decode_json(raw: bytes) -> Any:
    """Bytes of one line (without its newline) → a JSON value, or ProtocolError."""
    if len(raw) > MAX_LINE_BYTES:
        raise ProtocolError(f"line is longer than {MAX_LINE_BYTES} bytes")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProtocolError(f"not UTF-8: {exc}") from None
    if text[:1] == "{" and text[-1:] == "}":  # the usual line: one object, no padding
        try:
            obj, end = _SCAN(text, 0)
        except ProtocolError:
            raise
        except (ValueError, StopIteration, RecursionError):
            pass  # decode() below gives the canonical message
        else:
            if end == len(text):
                return obj
    try:
        return _DECODER.decode(text)
    except ProtocolError:
        raise
    except ValueError as exc:
        raise ProtocolError(f"not JSON: {exc}") from None
    except RecursionError:
        raise ProtocolError(TOO_DEEP) from None


def _num(where: str, obj: Mapping[str, Any], key: str) -> float:
    v = obj.get(key)
    if type(v) is float:  # JSON never yields NaN/inf here (refused by the decoder)
        return v
    if key not in obj:
        raise ProtocolError(f"{where}.{key}: missing (expected a number)")
    v = obj[key]
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ProtocolError(f"{where}.{key}: expected a number, got {json.dumps(v)}")
    if not math.isfinite(v):
        raise ProtocolError(f"{where}.{key}: expected a finite number, got {v!r}")
    return float(v)


def _obj(where: str, v: Any) -> Mapping[str, Any]:
    if not isinstance(v, dict):
        raise ProtocolError(f"{where}: expected an object, got {json.dumps(v)[:80]}")
    return v


def _id(where: str, v: Any) -> Any:
    if (
        isinstance(v, bool)
        or not isinstance(v, str | int | float)
        or (isinstance(v, float) and not math.isfinite(v))
    ):
        raise ProtocolError(f"{where}: expected a string or a number, got {json.dumps(v)[:80]}")
    return v


def _poses(
    where: str, obj: Mapping[str, Any], n_robots: int
) -> tuple[float, tuple[float, float, float], tuple[Any, ...], tuple[float, float]]:
    t = _num(where, obj, "t")
    insect = _obj(f"{where}.insect", obj.get("insect"))
    pose = (
        _num(f"{where}.insect", insect, "x"),
        _num(f"{where}.insect", insect, "y"),
        _num(f"{where}.insect", insect, "heading"),
    )
    robots = obj.get("robots")
    if not isinstance(robots, list):
        raise ProtocolError(
            f"{where}.robots: expected a list of {{id, x, y, heading}}, got {json.dumps(robots)[:80]}"
        )
    if len(robots) != n_robots:
        raise ProtocolError(
            f"{where}.robots: this mode drives {n_robots} robot(s), got {len(robots)}"
        )
    ids, xy = [], []
    for i, r in enumerate(robots):
        rw = f"{where}.robots[{i}]"
        r = _obj(rw, r)
        if "id" not in r:
            raise ProtocolError(f"{rw}.id: missing (expected a string or a number)")
        ids.append(_id(f"{rw}.id", r["id"]))
        xy.append((_num(rw, r, "x"), _num(rw, r, "y")))
        if "heading" in r:
            _num(rw, r, "heading")
    return t, pose, tuple(ids), xy[0]


_NUMS = {float, int}
_IDS = (str, int, float)


def _fast_snapshot(
    obj: Any,
) -> tuple[float, tuple[float, float, float], Any, tuple[float, float]] | None:
    """The common case, one robot and every field a plain number, without per-field calls.

    Anything unusual returns None, and the checked path then names the problem.
    """
    try:
        ins, robots, t = obj["insect"], obj["robots"], obj["t"]
        x, y, h = ins["x"], ins["y"], ins["heading"]
        if len(robots) != 1:
            return None
        r = robots[0]
        rid, rx, ry = r["id"], r["x"], r["y"]
        rh = r.get("heading", 0.0)
    except (KeyError, TypeError, IndexError, AttributeError):
        return None
    if type(rid) not in _IDS:
        return None
    F = float
    if (
        type(t) is F and type(x) is F and type(y) is F and type(h) is F
        and type(rx) is F and type(ry) is F and type(rh) is F
    ):  # fmt: skip
        return t, (x, y, h), rid, (rx, ry)  # every number written with a point: no copies
    if not set(map(type, (t, x, y, h, rx, ry, rh))) <= _NUMS:
        return None
    return F(t), (F(x), F(y), F(h)), rid, (F(rx), F(ry))


def parse_message(obj: Any, n_robots: int = 1) -> Hello | EpisodeEnd | ObservationMsg:
    """A decoded JSON value → a protocol message (see docs/protocol.md)."""
    if n_robots == 1 and type(obj) is dict and obj.get("type") == "observation" and "id" not in obj:
        fast = _fast_snapshot(obj)
        spray = obj.get("spray_start")
        fast_spray = None if spray is None else _fast_snapshot(spray)
        if fast is not None and (
            spray is None or (fast_spray is not None and fast_spray[2] == fast[2])
        ):
            t, insect, rid, robot = fast
            snap = (
                None
                if fast_spray is None
                else briq.Snapshot(fast_spray[0], fast_spray[1], fast_spray[3])
            )
            return ObservationMsg(briq.Observation(t, insect, robot, snap), (rid,), None)
    if not isinstance(obj, dict):
        raise ProtocolError(
            f"expected a JSON object, got {type(obj).__name__ if obj is not None else 'null'}"
        )
    typ = obj.get("type")
    msg_id = _id("id", obj["id"]) if "id" in obj else None
    if typ == "hello":
        return Hello(msg_id)
    if typ == "episode_end":
        result = obj.get("result")
        if result not in briq.learner.RESULTS:
            raise ProtocolError(
                f"episode_end.result: expected success, failure or aborted, got {json.dumps(result)}"
            )
        reason = obj.get("reason")
        if reason is not None and not isinstance(reason, str):
            raise ProtocolError(
                f"episode_end.reason: expected a string, got {json.dumps(reason)[:80]}"
            )
        return EpisodeEnd(result, reason, msg_id)
    if typ == "observation":
        t, insect, ids, robot = _poses("observation", obj, n_robots)
        spray = None
        if obj.get("spray_start") is not None:
            s = _obj("observation.spray_start", obj["spray_start"])
            st, sinsect, sids, srobot = _poses("observation.spray_start", s, n_robots)
            if sids != ids:
                raise ProtocolError(
                    f"observation.spray_start.robots: ids {list(sids)} differ from {list(ids)}"
                )
            spray = briq.Snapshot(st, sinsect, srobot)
        return ObservationMsg(briq.Observation(t, insect, robot, spray), ids, msg_id)
    if "type" not in obj:
        raise ProtocolError('missing "type" (expected observation, episode_end or hello)')
    raise ProtocolError(
        f"unknown type {json.dumps(typ)[:80]} (expected observation, episode_end or hello)"
    )


def _with_id(reply: dict[str, Any], msg_id: Any) -> dict[str, Any]:
    if msg_id is not None:
        reply["id"] = msg_id
    return reply


def explanation_to_dict(e: briq.Explanation, rb: briq.RuleBase) -> dict[str, Any]:
    """An :class:`briq.Explanation` as JSON-ready data (``briq fuzzy --explain`` and ``briq step --explain``)."""
    return {
        "output": e.output,
        "empty": e.empty,
        "inputs": dict(zip((v.name for v in rb.inputs), e.inputs, strict=True)),
        "memberships": {v.name: dict(m) for v, m in zip(rb.inputs, e.memberships, strict=True)},
        "fired": [
            {
                "rule": k + 1,
                "if": {
                    v.name: t
                    for v, t in zip(rb.inputs, rb.rules[k].antecedent, strict=True)
                    if t is not None
                },
                "then": rb.rules[k].consequent,
                "strength": e.strengths[k],
            }
            for k in e.fired
        ],
        "levels": dict(e.levels),
    }


def explain_table(rb: briq.RuleBase, dd: float, de: float) -> dict[str, Any]:
    return explanation_to_dict(briq.explain(rb, dd, de), rb)


def decision_reply(
    d: briq.Decision, robot_id: Any, msg_id: Any, explain: briq.RuleBase | None = None
) -> dict[str, Any]:
    """The reply to an observation: ``actions``, or ``episode_end`` when briq ended the episode."""
    common: dict[str, Any] = {"reward": d.reward, "dd": d.dd, "de": d.de}
    if explain is not None and d.dd is not None and d.de is not None:
        common["explain"] = explain_table(explain, d.dd, d.de)
    if d.outcome is not None:
        return _with_id(
            {
                "type": "episode_end",
                "result": d.outcome,
                "reason": d.reason,
                "episode": d.episode,
                "iterations": d.iteration,
                "ended_by": "briq",
                **common,
            },
            msg_id,
        )
    if (
        d.target is None or d.action is None
    ):  # unreachable: a step that did not end the episode acts
        raise ProtocolError("internal: a decision without an action")
    entry = {
        "robot": robot_id,
        "action": d.action,
        "target": {"x": d.target[0], "y": d.target[1]},
        "spray": True,
        "state": d.state,
        "explored": d.explored,
        **common,
    }
    return _with_id(
        {
            "type": "actions",
            "episode": d.episode,
            "iteration": d.iteration,
            "area": d.area,
            "actions": [entry],
        },
        msg_id,
    )


def episode_end_reply(
    result: str | None,
    reason: str | None,
    episode: int,
    iterations: int,
    msg_id: Any,
    in_progress: bool,
) -> dict[str, Any]:
    """The reply to the shim's ``episode_end``."""
    reply: dict[str, Any] = {
        "type": "episode_end",
        "result": result,
        "reason": reason,
        "episode": episode,
        "iterations": iterations,
        "ended_by": "shim" if in_progress else "none",
    }
    if not in_progress:
        reply["note"] = "no episode in progress: nothing changed"
    return _with_id(reply, msg_id)


def hello_reply(
    mode: str, arena: briq.Arena, episodes: int, seed: int | None, msg_id: Any
) -> dict[str, Any]:
    return _with_id(
        {
            "type": "hello",
            "briq": briq.__version__,
            "protocol": PROTOCOL_VERSION,
            "mode": mode,
            "episodes": episodes,
            "seed": seed,
            "arena": {
                "name": arena.name,
                "size_mm": list(arena.size_mm),
                "insect_start": list(arena.insect_start),
                "robot_start": list(arena.robot_start),
            },
        },
        msg_id,
    )


def error_reply(line: int, message: str) -> dict[str, Any]:
    return {"type": "error", "line": line, "error": message}


def iter_line_batches(
    stream: Any, limit: int = MAX_LINE_BYTES, chunk: int = 1 << 16
) -> Iterator[list[bytes]]:
    """The lines of a binary stream without their ``\n``/``\r\n``, in batches of what one
    read brought. An over-long line is cut to ``limit + 1`` bytes (so that it is
    reported) and the rest of it skipped; a last line without its newline comes as it
    is. These are the bytes ``readline`` gives (a test checks it against that).

    Each batch holds the complete lines of one ``read1`` (one system call on a pipe):
    a lock-step shim's single line is a batch of one; a stream's lines come hundreds
    at a time, so the caller can answer them with one write. Memory stays bounded
    by ``limit + chunk`` whatever comes in.
    """
    read = getattr(stream, "read1", None) or stream.read
    buf = b""
    skipping = False  # inside an over-long line already reported
    while True:
        data = read(chunk)
        if not data:
            if buf and not skipping:
                yield [buf]  # a last line without its newline keeps a trailing \r, as readline does
            return
        parts = data.split(b"\n")
        batch: list[bytes] = []
        if len(parts) == 1:
            if not skipping:
                buf += data
        else:
            if skipping:  # parts[0] is the rest of the over-long line
                skipping = False
                batch = parts[1:-1]
            else:
                parts[0] = buf + parts[0]
                batch = parts[:-1]
            buf = parts[-1]
            for i, p in enumerate(batch):
                if len(p) > limit:
                    batch[i] = p[: limit + 1]
                elif p.endswith(b"\r"):
                    batch[i] = p[:-1]
        if not skipping and len(buf) > limit:
            batch.append(buf[: limit + 1])
            buf = b""
            skipping = True
        if batch:
            yield batch


def iter_raw_lines(stream: Any, limit: int = MAX_LINE_BYTES) -> Iterator[bytes]:
    """The lines of :func:`iter_line_batches`, one at a time."""
    for batch in iter_line_batches(stream, limit):
        yield from batch
