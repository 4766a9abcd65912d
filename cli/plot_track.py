"""`briq plot` of the log of a run on a track (a stage whose header names a
``trajectory``: chapter 6's, `briq run --mode ch6 --log`): the insect's paths by block
(Fig. 6.4) and, when the replies carry them (``--explain``), the behaviour states'
value sums (Fig. 6.5-(a)), as PNG (needs the ``plot`` extra). Which plot a log gets is
read from the log, not from a mode's name."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import click

from briq.cli.files import LogError, first_record, json_lines, save_png
from briq.geometry.trajectory import distances

EX_USAGE = 2
BLOCK = 50


def is_track_log(path: str) -> bool:
    """Whether the log's first record is a ``run`` line of a run on a track (it names the
    trajectory to follow)."""
    rec = first_record(path)
    return isinstance(rec, dict) and rec.get("type") == "run" and "trajectory" in rec


def read_track_log(path: str) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """(the first run's header, one record per action: its number, the insect's path over
    it and, from a run with ``--explain``, the behaviour level's value sums after it) of
    a log of runs on a track. The runs of an ``--append``ed log (a run resumed from its
    ``--state``) are read in order and their actions numbered on, as the learner's go
    on; a run on another trajectory is refused, naming it. The actions and their paths
    are the loop's records (:class:`briq.sim.episode.ActPairs`)."""
    from briq.sim.episode import ActPairs

    header: dict[str, Any] | None = None
    its: list[dict[str, Any]] = []
    pairs = ActPairs()
    runs = 0
    for where, rec in json_lines(path):
        kind = rec.get("type") if isinstance(rec, dict) else None
        if kind == "run":
            runs += 1
            pairs = ActPairs()  # an action the last run did not finish has no path
            if header is None:
                header = rec
            elif any(rec.get(k) != header.get(k) for k in ("trajectory", "closed", "size_mm")):
                raise LogError(
                    f"{where}: run {runs} of the log is on another track than run 1; "
                    "plot each run's log alone"
                )
        elif kind in ("step", "sim_end") and isinstance(rec.get("reply"), dict):
            pair = pairs.feed(rec)
            if pair is not None:
                step, trail = pair
                its.append({"iteration": len(its), "path": trail,
                            "value_sums": step["reply"].get("values")})  # fmt: skip
    if header is None or not its or "trajectory" not in header:
        raise LogError(
            f"{path}: no ch6 actions in the log (is it a briq run --mode ch6 --log file?)"
        )
    return {**header, "runs": runs}, its


def plot_track_command(log: str, out: str | None) -> int:
    header, its = read_track_log(log)
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        click.echo('briq plot: needs matplotlib: pip install "briq[plot]"', err=True)
        return EX_USAGE
    prefix = out if out is not None else str(Path(log).with_suffix(""))
    traj = [tuple(p) for p in header["trajectory"]]
    closed = bool(header["closed"])
    w, h = header["size_mm"]
    loop = [*traj, traj[0]] if closed else traj
    blocks = [its[b : b + BLOCK] for b in range(0, len(its), BLOCK)]
    cols = min(5, len(blocks))
    rows = math.ceil(len(blocks) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= len(blocks):
            ax.axis("off")
            continue
        pts = [p for r in blocks[k] for p in r["path"]]
        ax.plot([p[0] for p in loop], [p[1] for p in loop], color="0.6", lw=1.5)
        ax.plot([p[0] for p in pts], [p[1] for p in pts], ".", color="tab:blue", ms=2)
        d = float(distances(pts, traj, closed).mean())
        first, last = blocks[k][0]["iteration"] + 1, blocks[k][-1]["iteration"] + 1
        ax.set_title(f"{first}-{last}: {d:.0f} mm", fontsize=9)
        ax.set_xlim(0, w)
        ax.set_ylim(0, h)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    runs = f" ({header['runs']} runs of the log, numbered on)" if header["runs"] > 1 else ""
    fig.suptitle(
        "insect's path per block of iterations (Fig. 6.4), mean distance to the trajectory" + runs
    )
    paths_png = save_png(fig, f"{prefix}-paths.png")

    if any(r["value_sums"] is None for r in its):
        click.echo(f"{paths_png}\n(no value sums in the log: run with --explain for "
                   "Fig. 6.5-(a))")  # fmt: skip
        return 0
    fig, ax = plt.subplots(figsize=(8, 4.5))
    xs = [r["iteration"] + 1 for r in its]
    for s in range(len(its[0]["value_sums"])):
        ax.plot(xs, [r["value_sums"][s] for r in its], label=f"state {s + 1}")
    ax.set_xlabel("iteration")
    ax.set_ylabel("sum of Q(s, ·)")
    ax.set_title("behaviour level: summed values per state (Fig. 6.5-(a))")
    ax.legend(fontsize=8, ncol=4)
    ax.grid(alpha=0.3)
    values_png = save_png(fig, f"{prefix}-values.png")
    click.echo(f"{paths_png}\n{values_png}")
    return 0
