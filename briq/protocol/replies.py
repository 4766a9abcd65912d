"""The replies of ``briq step``'s protocol, built as JSON-ready dicts (docs/protocol.md)."""

from __future__ import annotations

from typing import Any

from briq._version import __version__
from briq.agents.tabular import Decision
from briq.fuzzy.inference import Explanation, explain
from briq.fuzzy.rulebase import RuleBase
from briq.geometry.arena import Arena
from briq.protocol.messages import PROTOCOL_VERSION


def _with_id(reply: dict[str, Any], msg_id: Any) -> dict[str, Any]:
    if msg_id is not None:
        reply["id"] = msg_id
    return reply


def explanation_to_dict(e: Explanation, rb: RuleBase) -> dict[str, Any]:
    """An :class:`~briq.Explanation` as JSON-ready data (``briq fuzzy --explain``, ``briq step --explain``)."""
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


def decision_reply(
    d: Decision, robot_id: Any, msg_id: Any, explain_with: RuleBase | None = None
) -> dict[str, Any]:
    """The reply to an observation: ``actions``, or ``episode_end`` when briq ended the episode."""
    common: dict[str, Any] = {"reward": d.reward, "dd": d.dd, "de": d.de}
    if explain_with is not None and d.dd is not None and d.de is not None:
        common["explain"] = explanation_to_dict(explain(explain_with, d.dd, d.de), explain_with)
    if d.outcome is not None or d.target is None:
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
    mode: str, arena: Arena, episodes: int, seed: int | None, msg_id: Any
) -> dict[str, Any]:
    """The reply to ``hello``: who answers, in which mode, on which arena."""
    return _with_id(
        {
            "type": "hello",
            "briq": __version__,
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
    """The reply to a bad line: its number and what was wrong."""
    return {"type": "error", "line": line, "error": message}
