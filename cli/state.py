"""`briq state show FILE`: what a saved brain holds, as text or JSON."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click
import numpy as np

import briq
from briq import codec
from briq.cli.files import SetupError, build_config
from briq.cli.statefile import StateFileError, load_state
from briq.protocol import MODES, TEAM_MODES, brain_from_dict, brain_in_progress


def state_summary(path: Path) -> dict[str, Any]:
    """A state file's summary: mode, arena, rule base, episodes and tallies, the update
    count, seed, the current ε, α and Γ (of the chapter-4 schedules: a ``--config``
    of the run that wrote it is not recorded), and the Q-table's best action per state
    (null for a state never updated, whose row is all zero). A chapter-5 team's state
    gives them per robot and field (``best_action[k][l][s]``), with the expertise
    scores of its last episode end."""
    try:
        saved = load_state(path)
    except StateFileError as exc:
        raise SetupError(str(exc)) from None
    if saved is None:
        raise SetupError(f"state file {path}: no such file")
    mode = saved.get("mode")
    learned = saved.get("learner")
    if (mode not in MODES and mode not in TEAM_MODES) or not isinstance(learned, dict):
        raise SetupError(f"state file {path}: unknown mode {mode!r} or no learner")
    arena, rulebase = learned.get("arena"), learned.get("rulebase")
    if not (isinstance(arena, str) and isinstance(rulebase, str)):
        raise SetupError(f"state file {path}: the learner names no arena or rule base")
    config = build_config(mode, arena, rulebase, None)
    try:
        lr = brain_from_dict(learned, config)
    except briq.LearnerError as exc:
        raise SetupError(f"state file {path}: {exc}") from None
    visited = np.any(lr.q != 0.0, axis=-1)
    best = np.argmax(lr.q, axis=-1)
    best_action = np.where(visited, best, -1).tolist()
    out = {
        "file": str(path),
        "mode": mode,
        "arena": arena,
        "rulebase": rulebase,
        "seed": saved.get("seed"),
        "updates": saved.get("updates", 0),
        "episodes": lr.episode,
        "episode_in_progress": brain_in_progress(lr),
        "successes": lr.successes,
        "failures": lr.failures,
        "aborted": lr.aborted,
        "total_iterations": lr.total_iterations,
        "epsilon": config.schedules.epsilon.value_at(lr.episode),
        "alpha": config.schedules.alpha.value_at(lr.episode),
        "gamma": config.schedules.gamma.value_at(lr.episode),
        "states_visited": int(visited.sum()),
        "best_action": _nulls(best_action),
    }
    if isinstance(lr, briq.Team) and isinstance(config, briq.TeamConfig):
        out["fields"] = list(config.task.fields)  # best_action[k][l] is area fields[l]'s
        out["scores"] = None if lr.scores is None else [list(r) for r in lr.scores]
        out["shared"] = lr.shared
    return out


def _nulls(v: Any) -> Any:
    """-1 (a state never updated) as null, at any depth."""
    return [_nulls(x) for x in v] if isinstance(v, list) else (None if v < 0 else int(v))


def summary_lines(s: dict[str, Any]) -> list[str]:
    """The summary as text: one line per field, the best actions eight states a row."""
    lines = [
        f"state file {s['file']}",
        f"mode {s['mode']}, arena {s['arena']}, rule base {s['rulebase']}, seed {s['seed']}",
        f"episodes {s['episodes']}"
        + (" (one in progress)" if s["episode_in_progress"] else "")
        + f": {s['successes']} successes, {s['failures']} failures, {s['aborted']} aborted;"
        f" {s['total_iterations']} iterations, {s['updates']} updates",
        f"epsilon {s['epsilon']:.4g}, alpha {s['alpha']:.4g}, gamma {s['gamma']:.4g}",
        f"best action per state ({s['states_visited']} of {len(s['best_action'])} visited; . = never):",
    ]
    acts = s["best_action"]
    if acts and isinstance(acts[0], list):  # a team: per robot, per field
        n = sum(len(f) for r in acts for f in r)
        lines[-1] = (
            f"best action per robot, field and state ({s['states_visited']} of {n} visited; . = never):"
        )
        for k, per_field in enumerate(acts):
            for f, row_acts in enumerate(per_field):
                lines.append(f" robot {k + 1}, field {f} (area {s['fields'][f]}):")
                lines += _rows(row_acts)
        if s.get("scores") is not None:
            lines.append(
                f"expertise scores at the last episode end ({'shared' if s['shared'] else 'not shared'}): "
                + "; ".join(
                    f"robot {k + 1}: " + " ".join(f"{v:.3f}" for v in r)
                    for k, r in enumerate(s["scores"])
                )
            )
        return lines
    return lines + _rows(acts)


def _rows(acts: list[int | None]) -> list[str]:
    out = []
    for row in range(0, len(acts), 8):
        cells = " ".join("." if a is None else str(a) for a in acts[row : row + 8])
        out.append(f"  states {row:>2}-{row + 7:>2}: {cells}")
    return out


def show_command(file: str, as_json: bool) -> int:
    try:
        s = state_summary(Path(file))
    except SetupError as exc:
        click.echo(f"briq state show: {exc}", err=True)
        return exc.code
    if as_json:
        click.echo(codec.dumps(s))
    else:
        for line in summary_lines(s):
            click.echo(line)
    return 0
