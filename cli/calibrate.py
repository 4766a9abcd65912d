"""`briq calibrate`, `briq calibrate report` and `briq calibrate predict` (#24).

The run is :func:`briq.abcsmc.calibrate` (the ``calibrate`` extra, imported inside the
commands); the lines are :mod:`briq.calibration`'s. Here: the options, the folder's
lock, the executor, the progress bar, signals, and the plots.
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import click
import numpy as np

from briq import calibration as cal
from briq.cli.executors import Terminated, check_executor, open_executor, stop_on_signals
from briq.cli.files import SetupError, hold_output, save_png
from briq.cli.progress import bar as progress_bar
from briq.cli.sweep import EX_INTERRUPTED, EX_TERMINATED

POSTERIOR = "posterior.json"
SHIPPED = "calibration_posterior.json"
"""The shipped run's posterior.json (the simulator's defaults are its point estimate)."""


def _abcsmc() -> Any:
    try:
        from briq import abcsmc
    except ImportError as exc:
        raise SetupError(str(exc)) from None
    return abcsmc


def _width(executor: Any, jobs: int | None) -> int:
    """How many evaluations run at once: twice the workers (none idle between two)."""
    if executor is None:
        return 1
    n = getattr(executor, "_max_workers", None) or jobs or 2
    return 2 * int(n)


def run_command(**kw: Any) -> int:
    """`briq calibrate`: the run in ``--out``, begun or gone on with."""
    abcsmc = _abcsmc()
    plan = abcsmc.QUICK if kw["quick"] else abcsmc.Plan()
    given = {k: kw[k] for k in ("pilot", "population", "generations", "max_simulations")
             if kw[k] is not None}  # fmt: skip
    plan = replace(plan, seed=kw["seed"], **given)
    bad = plan.problems()
    if bad:
        raise SetupError("; ".join(p.replace("plan.", "--").replace("_", "-") for p in bad))
    check_executor(kw["executor"], kw["jobs"], kw["scheduler"])
    folder = Path(kw["out"])
    if folder.exists() and not folder.is_dir():
        raise SetupError(f"out {folder}: not a folder")
    folder.mkdir(parents=True, exist_ok=True)
    with contextlib.ExitStack() as stack:
        hold_output(stack, str(folder / POSTERIOR), "out folder", "briq calibrate",
                    "two calibrations in one folder would mix their generations")  # fmt: skip
        executor = stack.enter_context(open_executor(kw["executor"], kw["jobs"], kw["scheduler"]))
        click.echo(
            f"briq calibrate: pilot {plan.pilot}, population {plan.population}, at most "
            f"{plan.generations} generations and {plan.max_simulations} simulations, root seed "
            f"{plan.seed}, folder {folder}{' (--quick: a check, not a posterior)' if kw['quick'] else ''}"
        )
        b = stack.enter_context(progress_bar(plan.pilot, "pilot", kw["quiet"]))

        def tick(p: Any) -> None:
            if b.length != p.total:
                b.length, b.pos = p.total, 0
            b.label = f"{p.stage}: {p.evaluated} evaluated"
            b.update(p.done - b.pos)

        def on_generation(g: Any) -> None:
            click.echo(
                f"generation {g.t}: epsilon {g.epsilon:.4f}, {g.evaluations} evaluations, "
                f"acceptance {g.acceptance:.3f}, effective sample size {g.ess:.1f}", err=True,
            )  # fmt: skip

        try:
            with stop_on_signals(executor):
                result = abcsmc.calibrate(folder, plan, priors=kw["priors"], executor=executor,
                                          width=_width(executor, kw["jobs"]), tick=tick,
                                          on_generation=on_generation)  # fmt: skip
        except (KeyboardInterrupt, Terminated) as exc:
            how = "terminated" if isinstance(exc, Terminated) else "interrupted"
            click.echo(f"\nbriq calibrate: {how}; the finished pilot evaluations and generations "
                       f"are in {folder}: the same command goes on", err=True)  # fmt: skip
            return EX_TERMINATED if isinstance(exc, Terminated) else EX_INTERRUPTED
        except cal.CalibrationError as exc:
            raise SetupError(str(exc)) from None
    click.echo(f"stopped: {result.stopped}")
    click.echo(f"simulations: {result.simulations} (pilot {plan.pilot})")
    for g in result.generations:
        click.echo(f"generation {g.t}: epsilon {g.epsilon:.4f}, {g.evaluations} evaluations, "
                   f"acceptance {g.acceptance:.3f}, effective sample size {g.ess:.1f}")  # fmt: skip
    click.echo(f"posterior: {folder / POSTERIOR} (briq calibrate report {folder})")
    return 0


def read_run(source: str | None) -> tuple[dict[str, Any], cal.Posterior]:
    """A calibration's ``posterior.json`` (a folder's, or the shipped run's when ``source``
    is None) and its posterior."""
    if source is None:
        from importlib import resources

        path: Any = resources.files("briq.data").joinpath(SHIPPED)
        where = f"the shipped briq/data/{SHIPPED}"
    else:
        path = Path(source) / POSTERIOR if Path(source).is_dir() else Path(source)
        where = str(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SetupError(
            f"{source}: no {POSTERIOR}; run briq calibrate --out {source} first"
        ) from None
    except (OSError, ValueError) as exc:
        raise SetupError(f"{where}: unreadable ({exc})") from None
    try:
        post = cal.posterior_from_dict(doc, where)
    except cal.CalibrationError as exc:
        raise SetupError(str(exc)) from None
    return doc, post


def report_command(folder: str | None, plots: str | None) -> int:
    """`briq calibrate report DIR`: the held-in statistics and the parameters."""
    doc, post = read_run(folder)
    try:
        priors = cal.load_priors(doc["priors"])
    except (KeyError, TypeError, cal.CalibrationError) as exc:
        raise SetupError(f"{folder or SHIPPED}: its priors cannot be read ({exc})") from None
    pilot = doc.get("pilot_statistics") or []
    observed = cal.observed_statistics(cal.load_heldin())
    stats = doc.get("statistics") or []  # each particle's own, in the particles' order
    draws = _resampled(stats, list(post.weights), 1000, int(doc.get("seed", 0)))
    click.echo(f"briq calibrate report {folder or '(the shipped run)'}: generation {doc['generation']}, "
               f"{doc['simulations']} simulations, stopped: {doc['stopped']}, "
               f"effective sample size {post.ess():.1f} of {len(post.points)}")  # fmt: skip
    for g in doc.get("generations") or []:
        click.echo(f"generation {g['t']}: epsilon {g['epsilon']:.4f}, {g['evaluations']} "
                   f"evaluations, acceptance {g['acceptance']:.3f}, effective sample size "
                   f"{g['ess']:.1f}")  # fmt: skip
    rows = []
    for name in priors.statistics:
        t = observed[name]
        bound = {"point": "", "at_least": " (>=)", "at_most": " (<=)"}[t.kind]
        rows.append((name + bound, [d.get(name) for d in draws], t.value, None))
    for line in cal.interval_lines("held-in statistics, posterior predictive (the accepted "
                                   "particles' own simulations):", rows):  # fmt: skip
        click.echo(line)
    prior_rows = [
        (n, [p.get(n) for p in pilot], observed[n].value, None) for n in priors.statistics
    ]
    click.echo("")
    for line in cal.interval_lines(f"the same, prior predictive ({len(pilot)} pilot runs):",
                                   prior_rows):  # fmt: skip
        click.echo(line)
    click.echo("")
    click.echo(
        f"{'parameter':32}  {'prior':>19}  {'posterior 90%':>21}  {'point':>9}  {'shipped':>9}"
    )
    est = doc.get("point") or post.point_estimate()
    for p in priors.params:
        a, b = post.quantile(p.name, 0.05), post.quantile(p.name, 0.95)
        click.echo(f"{p.name:32}  {f'[{p.low:g}, {p.high:g}]':>19}  "
                   f"{f'[{a:.4g}, {b:.4g}]':>21}  {est[p.name]:>9.4g}  {p.default:>9.4g}")  # fmt: skip
    cands = doc.get("point_candidates") or []
    if cands:
        best = min(cands, key=lambda r: (r["fresh_distance"], r["index"]))
        click.echo(
            f"point: particle {best['index']} of generation {doc['generation']}, of the "
            f"{len(cands)} whose own runs lay nearest the thesis the one whose fresh runs lie "
            f"nearest (distance {best['distance']:.3f} own, {best['fresh_distance']:.3f} fresh); "
            "shipped: the simulator's defaults, "
            + ("the point to three significant digits" if cal.ships(est) else "not the point")
        )
    if plots is not None:
        _plots(Path(plots), priors, post, draws, pilot, observed)
    return 0


def _resampled(stats: list[Any], weights: list[float], k: int, seed: int) -> list[dict[str, Any]]:
    """``k`` of the particles' statistics drawn by the particles' weights (the posterior
    predictive); a file whose statistics do not match its particles is refused."""
    if not stats:
        return []
    if len(weights) != len(stats):
        raise SetupError(f"posterior: {len(stats)} statistics for {len(weights)} particles")
    w = np.asarray(weights, dtype=float)
    idx = np.random.default_rng(seed).choice(len(stats), size=k, p=w / w.sum())
    return [stats[i] for i in idx]


def _plots(out: Path, priors: cal.Priors, post: cal.Posterior, draws: list[dict[str, Any]],
           pilot: list[dict[str, Any]], observed: dict[str, cal.Target]) -> None:  # fmt: skip
    from briq.cli.files import pyplot

    plt = pyplot()
    out.mkdir(parents=True, exist_ok=True)
    n = len(priors.params)
    cols = 5
    fig, axes = plt.subplots(
        math.ceil(n / cols), cols, figsize=(3.2 * cols, 2.4 * math.ceil(n / cols))
    )
    for ax, p in zip(axes.flat, priors.params, strict=False):
        v = [q[p.name] for q in post.points]
        log = p.shape == "log-uniform"
        bins = np.geomspace(p.low, p.high, 16) if log else np.linspace(p.low, p.high, 16)
        ax.hist(v, bins=bins, weights=post.weights, color="tab:blue", label="posterior")
        ax.axvline(p.default, color="k", linestyle=":", label="shipped before")
        if log:
            ax.set_xscale("log")
        ax.set_title(p.name, fontsize=8)
        ax.set_xlim(p.low, p.high)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("briq calibrate: posterior marginals over the prior's range (x axis)")
    fig.tight_layout()
    save_png(fig, str(out / "calibration-marginals.png"))
    names = list(priors.statistics)
    fig, axes = plt.subplots(math.ceil(len(names) / cols), cols,
                             figsize=(3.2 * cols, 2.2 * math.ceil(len(names) / cols)))  # fmt: skip
    for ax, name in zip(axes.flat, names, strict=False):
        post_v = [d.get(name) for d in draws if d.get(name) is not None]
        prior_v = [d.get(name) for d in pilot if d.get(name) is not None]
        if prior_v:
            ax.hist(prior_v, bins=15, color="0.8", density=True, label="prior predictive")
        if post_v:
            ax.hist(post_v, bins=15, color="tab:blue", alpha=0.6, density=True,
                    label="posterior predictive")  # fmt: skip
        ax.axvline(observed[name].value, color="tab:red", label="thesis")
        ax.set_title(name, fontsize=8)
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("briq calibrate: held-in statistics, prior and posterior predictive, thesis (red)")
    fig.tight_layout()
    save_png(fig, str(out / "calibration-checks.png"))
    click.echo(f"plots: {out / 'calibration-marginals.png'}, {out / 'calibration-checks.png'}")


def _predict_one(values: dict[str, float], seed: int) -> dict[str, dict[str, float]]:
    return {k: cal.predict(values, seed, simple_threshold_mm=mm)
            for k, mm in cal.SIMPLE_THRESHOLDS_MM.items()}  # fmt: skip


def predict_command(folder: str | None, **kw: Any) -> int:
    """`briq calibrate predict DIR`: the held-out tables' posterior-predictive intervals."""
    from briq.experiments import THESIS

    _, post = read_run(folder)
    check_executor(kw["executor"], kw["jobs"], kw["scheduler"])
    rng = np.random.default_rng(np.random.SeedSequence(kw["seed"], spawn_key=(3,)))
    points = post.draw(rng, kw["draws"])
    seeds = [int(s) for s in rng.integers(0, 2**31, size=len(points))]
    click.echo(f"briq calibrate predict {folder or '(the shipped run)'}: {len(points)} posterior draws (root seed "
               f"{kw['seed']}), one thesis-sized run of each experiment per draw")  # fmt: skip
    with contextlib.ExitStack() as stack:
        executor = stack.enter_context(open_executor(kw["executor"], kw["jobs"], kw["scheduler"]))
        b = stack.enter_context(progress_bar(len(points), "draws", kw["quiet"]))
        mapper: Callable[..., Iterator[Any]] = map if executor is None else executor.map
        preds = []
        for p in mapper(_predict_one, points, seeds):
            preds.append(p)
            b.update(1)
    thesis = cal.thesis_heldout(THESIS)
    for reading, mm in cal.SIMPLE_THRESHOLDS_MM.items():
        rows = [(name, [p[reading][name] for p in preds], thesis.get(name), None)
                for name in preds[0][reading]]  # fmt: skip
        click.echo("")
        title = (f"held out, predicted (Algorithm 3's threshold 25 {reading} = {mm:g} mm"
                 f"{', briq default' if reading == 'mm' else ''}):")  # fmt: skip
        for line in cal.interval_lines(title, rows):
            click.echo(line)
    return 0
