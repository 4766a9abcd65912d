"""`briq plot LOG.jsonl`: learning curves like Fig. 4.7 and the insect's path, as PNG.

matplotlib is the optional extra ``plot`` (``pip install "briq[plot]"``); without
it the command says so and exits 2 (after checking that the file is a log). The log is what ``briq run --log`` or
``briq sim --log`` appends: a ``run`` line, then ``step``/``sim_end`` lines and
one ``episode`` line per episode. A log holding several runs is plotted as one
sequence of episodes, in order. The records of ``briq experiment --json`` are
drawn as learning curves over seeds instead (:mod:`briq.cli.plot_experiment`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

import briq
from briq import codec
from briq.cli.plot_experiment import is_experiment, plot_experiment, read_records

EX_USAGE = 2


def read_log(
    path: str,
) -> tuple[list[dict[str, Any]], dict[int, list[tuple[float, float]]], str | None]:
    """(episode records, insect path per episode, arena source) from a run log."""
    episodes: list[dict[str, Any]] = []
    paths: dict[int, list[tuple[float, float]]] = {}
    arena = None
    with open(path, encoding="utf-8") as fh:
        for n, line in enumerate(fh, start=1):
            if not line.strip():
                continue
            try:
                rec = codec.loads(line)
            except codec.JsonError:
                raise click.ClickException(f"{path}: line {n} is not JSON") from None
            kind = rec.get("type") if isinstance(rec, dict) else None
            if kind == "run":
                arena = rec.get("arena_source") or rec.get("arena")
            elif kind == "episode":
                episodes.append(rec)
            elif kind in ("step", "sim_end") and "path" in rec:
                paths.setdefault(int(rec["episode"]), []).extend(
                    (float(p[0]), float(p[1])) for p in rec["path"]
                )
    if not episodes:
        raise click.ClickException(f"{path}: no episode records (is it a briq run/sim --log file?)")
    return episodes, paths, arena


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


def _first_record(path: str) -> Any:
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if line.strip():
                try:
                    return codec.loads(line)
                except codec.JsonError:
                    return None
    return None


def plot_command(log: str, out: str | None, episode: int | None) -> int:
    experiment = is_experiment(_first_record(log))
    # A file that is neither a log nor experiment records is refused before matplotlib is needed.
    records = read_records(log) if experiment else []
    episodes, paths, arena_src = ([], {}, None) if experiment else read_log(log)
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        click.echo('briq plot: needs matplotlib: pip install "briq[plot]"', err=True)
        return EX_USAGE
    prefix = out if out is not None else str(Path(log).with_suffix(""))
    if experiment:
        click.echo(plot_experiment(records, prefix, plt))
        return 0
    xs = list(range(1, len(episodes) + 1))
    ok = [e["result"] == "success" for e in episodes]

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax, key, name in ((a1, "iterations", "iterations"), (a2, "lap_s", "lap time (s)")):
        ys = [e[key] for e in episodes]
        ax.plot([x for x, s in zip(xs, ok, strict=True) if s], [y for y, s in zip(ys, ok, strict=True) if s],
                "-o", color="tab:blue", label="success")  # fmt: skip
        ax.plot([x for x, s in zip(xs, ok, strict=True) if not s],
                [y for y, s in zip(ys, ok, strict=True) if not s], "x", color="tab:red",
                label="failure")  # fmt: skip
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    a1.legend()
    a2.set_xlabel("episode")
    a1.set_title(f"{sum(ok)}/{len(ok)} successes")
    fig.tight_layout()
    curves = f"{prefix}-curves.png"
    fig.savefig(curves, dpi=100)
    plt.close(fig)

    if episode is None:
        chosen = next((e for e in reversed(episodes) if e["result"] == "success"), episodes[-1])
    else:
        chosen = next((e for e in episodes if e["episode"] == episode), None)
        if chosen is None:
            known = ", ".join(str(e["episode"]) for e in episodes[:10])
            click.echo(
                f"briq plot: no episode {episode} in {log} (episodes: {known}, ...)", err=True
            )
            return EX_USAGE
    fig, ax = plt.subplots(figsize=(8, 6.5))
    if arena_src is not None:
        try:
            _draw_arena(ax, briq.load_arena(arena_src))
        except briq.ArenaError:
            click.echo(
                f"briq plot: arena {arena_src!r} cannot be loaded: path drawn alone", err=True
            )
    p = paths.get(int(chosen["episode"]), [])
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
    fig.tight_layout()
    path_png = f"{prefix}-path.png"
    fig.savefig(path_png, dpi=100)
    plt.close(fig)
    click.echo(f"{curves}\n{path_png}")
    return 0
