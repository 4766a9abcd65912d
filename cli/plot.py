"""`briq plot LOG.jsonl`: learning curves like Fig. 4.7 and the insect's path, as PNG.

matplotlib is the optional extra ``plot`` (``pip install "briq[plot]"``); without
it the command says so and exits 2 (after checking that the file is a log). The log is what ``briq run --log`` or
``briq sim --log`` appends: a ``run`` line, then ``step``/``sim_end`` lines and
one ``episode`` line per episode. A log holding several runs (``--append``) is
plotted run by run, each its own curve, told apart by their ``run`` lines. A
``briq step --log`` of real hardware runs is read too: the insect's path from the
observations, an episode from each reply that ended one. The records of
``briq experiment --json`` are drawn as learning curves over seeds instead
(:mod:`briq.cli.plot_experiment`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import click

import briq
from briq.cli.files import LogError, first_record, json_lines, save_png
from briq.cli.plot_experiment import is_experiment, plot_experiment, read_records
from briq.codec import is_finite_number, show

EX_USAGE = 2


@dataclass
class Run:
    """One run of a log: its ``run`` line's label and arena, its episodes and paths."""

    label: str
    arena: str | None = None
    episodes: list[dict[str, Any]] = field(default_factory=list)
    paths: dict[int, list[tuple[float, float]]] = field(default_factory=dict)
    open_episode: dict[str, Any] | None = None  # a step log's episode under way


def _episode_record(where: str, rec: dict[str, Any]) -> dict[str, Any]:
    """An ``episode`` line's fields, checked (a plot of a wrong type is no plot)."""
    ok = (
        type(rec.get("episode")) is int
        and isinstance(rec.get("result"), str)
        and isinstance(rec.get("reason"), str | None)
        and is_finite_number(rec.get("iterations"))
        and is_finite_number(rec.get("lap_s"))
    )
    if not ok:
        raise LogError(f"{where}: an episode line needs episode, result, reason, iterations, lap_s")
    return rec


def _xy(where: str, p: Any) -> tuple[float, float]:
    if not (isinstance(p, list) and len(p) >= 2 and all(is_finite_number(v) for v in p[:2])):
        raise LogError(f"{where}: expected a point [x, y], got {show(p)}")
    return float(p[0]), float(p[1])


def _step_log_line(where: str, run: Run, rec: dict[str, Any]) -> None:
    """A ``briq step --log`` line ({line, in, out}) of real hardware: the insect's path,
    and an episode record when the reply ended the episode."""
    obs, out = rec.get("in"), rec.get("out")
    if not (isinstance(obs, dict) and isinstance(out, dict)) or obs.get("type") != "observation":
        return  # hello, a shim's episode_end, a bad line: nothing to draw
    insect = obs.get("insect")
    if not isinstance(insect, dict) or type(out.get("episode")) is not int:
        return
    t = obs.get("t")
    x, y = _xy(where, [insect.get("x"), insect.get("y")])
    if not is_finite_number(t):
        raise LogError(f"{where}: in.t: expected a number, got {show(t)}")
    ep = out["episode"]
    cur = run.open_episode
    if cur is None or cur["episode"] != ep:
        cur = run.open_episode = {"episode": ep, "t0": float(t)}
    run.paths.setdefault(ep, []).append((x, y))
    if out.get("type") == "episode_end" and isinstance(out.get("result"), str):
        run.episodes.append(_episode_record(where, {
            "episode": ep, "result": out["result"], "reason": str(out.get("reason")),
            "iterations": out.get("iterations"), "lap_s": float(t) - cur["t0"]
        }))  # fmt: skip
        run.open_episode = None


def read_log(path: str) -> list[Run]:
    """The runs of a log, each begun by its ``run`` line (``briq run``/``sim --log``,
    appended with ``--append``), or the one run of a ``briq step --log``."""
    runs: list[Run] = []
    for where, rec in json_lines(path):
        if not isinstance(rec, dict):
            raise LogError(f"{where}: expected a JSON object, got {show(rec)}")
        kind = rec.get("type")
        if kind == "run" or not runs:
            runs.append(Run(label=f"run {len(runs) + 1}"))
        run = runs[-1]
        if kind == "run":
            arena = rec.get("arena_source") or rec.get("arena")
            run.arena = arena if isinstance(arena, str) else None
            if is_finite_number(rec.get("seed")):
                run.label += f" (seed {rec['seed']})"
        elif kind == "episode":
            run.episodes.append(_episode_record(where, rec))
        elif kind in ("step", "sim_end") and "path" in rec:
            if type(rec.get("episode")) is not int or not isinstance(rec["path"], list):
                raise LogError(f"{where}: a {kind} line needs an integer episode and a path")
            run.paths.setdefault(rec["episode"], []).extend(_xy(where, p) for p in rec["path"])
        elif kind is None and "in" in rec and "out" in rec:
            _step_log_line(where, run, rec)
    runs = [r for r in runs if r.episodes]
    if not runs:
        raise LogError(f"{path}: no episode records (is it a briq run/sim/step --log file?)")
    return runs


def _draw_arena(ax: Any, arena: briq.Arena) -> None:
    from matplotlib.patches import Rectangle

    cw, ch = arena.cell_size_mm()
    for cells, colour in ((arena.restricted, "#f4b6b6"), (arena.goal, "#b9e3b0")):
        for ix, iy in cells:
            ax.add_patch(Rectangle((ix * cw, iy * ch), cw, ch, color=colour, lw=0))
    for x0, y0, x1, y1 in arena.walls:
        ax.plot([x0, x1], [y0, y1], color="black", lw=2.5)
    for area, x, y in arena.subgoals:
        ax.plot(x, y, marker="*", ms=12, color="tab:orange")
        ax.annotate(
            f"sub-goal {area}", (x, y), textcoords="offset points", xytext=(6, 6), fontsize=8
        )
    w, h = arena.size_mm
    ax.set_xlim(0, w)
    ax.set_ylim(0, h)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")


def _draw_curves(plt: Any, runs: list[Run], curves: str) -> None:
    """Iterations and lap time per episode, one line per run (like Fig. 4.7)."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax, key, name in ((a1, "iterations", "iterations"), (a2, "lap_s", "lap time (s)")):
        for k, run in enumerate(runs):
            colour = f"C{k % 10}"
            xs = [e["episode"] + 1 for e in run.episodes]
            ys = [e[key] for e in run.episodes]
            ok = [e["result"] == "success" for e in run.episodes]
            ax.plot(
                xs, ys, "-", color=colour, alpha=0.5, label=run.label if len(runs) > 1 else None
            )
            ax.plot([x for x, s in zip(xs, ok, strict=True) if s],
                    [y for y, s in zip(ys, ok, strict=True) if s], "o", color=colour,
                    label="success" if k == 0 else None)  # fmt: skip
            ax.plot([x for x, s in zip(xs, ok, strict=True) if not s],
                    [y for y, s in zip(ys, ok, strict=True) if not s], "x", color=colour,
                    label="failure" if k == 0 else None)  # fmt: skip
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    a1.legend(fontsize=8)
    a2.set_xlabel("episode")
    tallies = "; ".join(
        f"{r.label}: {sum(e['result'] == 'success' for e in r.episodes)}/{len(r.episodes)}"
        for r in runs
    )
    a1.set_title(
        f"successes  {tallies}" if len(runs) > 1 else f"{tallies.split(': ')[1]} successes"
    )
    save_png(fig, curves)


def plot_command(log: str, out: str | None, episode: int | None) -> int:
    experiment = is_experiment(first_record(log))
    # A file that is neither a log nor experiment records is refused before matplotlib is needed.
    records = read_records(log) if experiment else []
    runs = [] if experiment else read_log(log)
    prefix = out if out is not None else str(Path(log).with_suffix(""))
    if not Path(prefix).parent.is_dir():
        click.echo(f"briq plot: -o {prefix}: no folder {Path(prefix).parent}", err=True)
        return EX_USAGE
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        click.echo('briq plot: needs matplotlib: pip install "briq[plot]"', err=True)
        return EX_USAGE
    if experiment:
        click.echo(plot_experiment(records, prefix, plt))
        return 0
    # The path drawn: of the last run that has the episode asked for (default: its last success).
    last = runs[-1]
    if episode is None:
        chosen = next(
            (e for e in reversed(last.episodes) if e["result"] == "success"), last.episodes[-1]
        )
    else:
        found = [(r, e) for r in runs for e in r.episodes if e["episode"] == episode]
        if not found:
            known = ", ".join(str(e["episode"]) for e in last.episodes[:10])
            click.echo(
                f"briq plot: no episode {episode} in {log} (episodes: {known}, ...)", err=True
            )
            return EX_USAGE
        last, chosen = found[-1]
    curves = f"{prefix}-curves.png"
    _draw_curves(plt, runs, curves)

    fig, ax = plt.subplots(figsize=(8, 6.5))
    if last.arena is not None:
        try:
            _draw_arena(ax, briq.load_arena(last.arena))
        except briq.ArenaError:
            click.echo(
                f"briq plot: arena {last.arena!r} cannot be loaded: path drawn alone", err=True
            )
    p = last.paths.get(chosen["episode"], [])
    if p:
        ax.plot([q[0] for q in p], [q[1] for q in p], color="tab:blue", lw=1.2)
        ax.plot(p[0][0], p[0][1], "o", color="tab:green", label="start")
        ax.plot(p[-1][0], p[-1][1], "s", color="tab:red" if chosen["result"] != "success" else "tab:blue",
                label="end")  # fmt: skip
        ax.legend(loc="upper left", fontsize=8)
    ax.set_title(
        f"episode {chosen['episode'] + 1}: {chosen['result']} ({chosen['reason']}), "
        f"{chosen['iterations']} iterations, {chosen['lap_s']:.0f} s"
    )
    path_png = save_png(fig, f"{prefix}-path.png")
    click.echo(f"{curves}\n{path_png}")
    return 0
