"""`briq run`, `briq sim` and `briq experiment`: the closed loop on the simulator.

`briq run` drives ``briq step``'s own handler in process; `briq sim` drives any
controller command over pipes; `briq experiment ch4` runs Exp. 1 (fuzzy reward)
and Exp. 2 (simple reward) over many seeds in a process pool and sets the
results beside Table 4.2.
"""

from __future__ import annotations

import contextlib
import io
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import IO, NamedTuple

import click
import numpy as np

import briq
from briq import sim, stats
from briq.cli.loop import (
    Controller,
    Episode,
    InProcess,
    LoopError,
    Pipe,
    Record,
    run_episodes,
    sim_rng,
    write_record,
)
from briq.cli.statefile import StateFileError, StateLock
from briq.cli.step import (
    MODES,
    Session,
    SetupError,
    _read_mapping,
    build_config,
    lock_state,
    open_log,
    open_session,
)

EX_SOFTWARE = 1

# Table 4.2 of the thesis (32 episodes each; three insects).
THESIS = {
    "ch4": {
        "label": "thesis Exp. 1",
        "episodes": 32,
        "successes": 16,
        "iterations": 1251,
        "time_s": 11225,
        "per_insect": (0.40, 0.4167, 0.70),
    },
    "ch4-simple": {
        "label": "thesis Exp. 2",
        "episodes": 32,
        "successes": 6,
        "iterations": 1307,
        "time_s": 12014,
        "per_insect": (0.25, 0.125, 0.20),
    },
}


def load_sim_params(path: str | None) -> sim.SimParams:
    if path is None:
        return sim.SimParams()
    try:
        return sim.sim_params_from_dict(_read_mapping(path, "sim-config"))
    except sim.SimError as exc:
        raise SetupError(f"sim-config {path}: {exc}") from None


def _rate(k: int, n: int) -> str:
    return f"{k} ({100 * k / n:.4g}%)" if n else "0"


def summary_table(mode: str, episodes: Sequence[Episode], n_insects: int) -> list[str]:
    """Table 4.2's rows for this run, beside the thesis' figures for the same mode."""
    n = len(episodes)
    k = sum(e.result == "success" for e in episodes)
    th = THESIS.get(mode)
    rows: list[tuple[str, str, str]] = [
        ("The number of episodes", str(n), str(th["episodes"]) if th else "-"),
        ("Success episodes (Rate)", _rate(k, n), _rate(th["successes"], th["episodes"]) if th else "-"),
        ("Failure episodes (Rate)", _rate(n - k, n),
         _rate(th["episodes"] - th["successes"], th["episodes"]) if th else "-"),
        ("The number of whole iterations", str(sum(e.iterations for e in episodes)),
         str(th["iterations"]) if th else "-"),
        ("Total learning time (sec)", f"{sum(e.lap_s for e in episodes):.0f}",
         str(th["time_s"]) if th else "-"),
    ]  # fmt: skip
    for i in range(n_insects):
        mine = [e for e in episodes if e.insect == i]
        rate = (
            f"{100 * sum(e.result == 'success' for e in mine) / len(mine):.4g} %" if mine else "-"
        )
        theirs = f"{100 * th['per_insect'][i]:.4g} %" if th and i < len(th["per_insect"]) else "-"
        rows.append((f"Success rate of bio-insect {i + 1}", rate, theirs))
    reasons: dict[str, int] = {}
    for e in episodes:
        reasons[e.reason] = reasons.get(e.reason, 0) + 1
    rows.append(("Episode ends", ", ".join(f"{r} {c}" for r, c in sorted(reasons.items())), "-"))
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in [*rows, ("", "briq (simulated)", "")])
    head = f"{'':<{w0}}  {'briq (simulated)':<{w1}}  {th['label'] if th else ''}"
    return [head.rstrip()] + [f"{a:<{w0}}  {b:<{w1}}  {c}".rstrip() for a, b, c in rows]


def _run_with_progress(
    controller: Controller,
    arena: briq.Arena,
    params: sim.SimParams,
    episodes: int,
    rng: np.random.Generator,
    first: int,
    record: Record | None,
    quiet: bool,
) -> list[Episode]:
    """:func:`run_episodes` with a progress bar on stderr (episodes, successes, iterations)."""
    done: list[Episode] = []
    out = io.StringIO() if quiet else sys.stderr
    with click.progressbar(
        length=episodes, label="starting", file=out, show_eta=False, width=20
    ) as bar:

        def tick(ep: Episode) -> None:
            done.append(ep)
            k = sum(e.result == "success" for e in done)
            bar.label = (
                f"episode {ep.episode + 1}: {ep.result} ({ep.reason}, {ep.iterations} it.)"
                f"  success {k}/{len(done)}  iterations {sum(e.iterations for e in done)}"
            )
            bar.update(1)

        run_episodes(controller, arena, params, episodes, rng, first, record, tick)
    return done


def run_command(
    *,
    mode: str,
    arena: str,
    rulebase: str,
    config_file: str | None,
    sim_config: str | None,
    episodes: int,
    seed: int | None,
    state: str | None,
    log: str | None,
    quiet: bool,
) -> int:
    """`briq run`: returns the exit code."""
    lock: StateLock | None = None
    session: Session | None = None
    log_fh: IO[str] | None = None
    try:
        config = build_config(mode, arena, rulebase, config_file)
        params = load_sim_params(sim_config)
        state_path = Path(state) if state else None
        if state_path is not None:
            lock = lock_state(state_path)
        try:
            # Saved at every episode's end and at exit, not after every update.
            session = open_session(mode, config, seed, state_path, save_every=10**9)
        except StateFileError as exc:
            raise SetupError(str(exc)) from None
        if log is not None:
            log_fh = open_log(log)
        assert session.seed is not None  # open_session always sets it
        first = session.learner.episode
        record = None if log_fh is None else write_record(log_fh)
        if record is not None:
            record({"type": "run", "briq": briq.__version__, "mode": mode, "arena": config.arena.name,
                    "arena_source": arena,
                    "seed": session.seed, "first_episode": first, "episodes": episodes,
                    "sim": sim.sim_params_to_dict(params)})  # fmt: skip
        done = _run_with_progress(
            InProcess(session), config.arena, params, episodes, sim_rng(session.seed, first),
            first, record, quiet,
        )  # fmt: skip
        if state_path is not None:
            session.save(force=True)
        click.echo(f"briq run: mode {mode}, arena {config.arena.name}, seed {session.seed}, "
                   f"episodes {first + 1}-{first + episodes}")  # fmt: skip
        for line in summary_table(mode, done, params.n_insects):
            click.echo(line)
        return 0
    except SetupError as exc:
        click.echo(f"briq run: {exc}", err=True)
        return exc.code
    except LoopError as exc:
        click.echo(f"briq run: {exc}", err=True)
        return EX_SOFTWARE
    finally:
        if session is not None and session.state_path is not None:
            with contextlib.suppress(OSError):
                session.save(force=True)
        if log_fh is not None:
            log_fh.close()
        if lock is not None:
            lock.release()


def sim_command(
    *, arena: str, sim_config: str | None, episodes: int, seed: int, log: str | None,
    mode_label: str, controller: Sequence[str],
) -> int:  # fmt: skip
    """`briq sim -- CONTROLLER...`: play the simulator to a controller command over pipes."""
    log_fh: IO[str] | None = None
    pipe: Pipe | None = None
    try:
        if not controller:
            raise SetupError(
                "give the controller command after --, e.g. briq sim -- briq step --mode ch4"
            )
        try:
            the_arena = briq.load_arena(arena)
        except briq.ArenaError as exc:
            raise SetupError(str(exc)) from None
        params = load_sim_params(sim_config)
        if log is not None:
            log_fh = open_log(log)
        pipe = Pipe(controller)
        hello = pipe({"type": "hello"})
        if hello.get("type") == "hello":
            their = (hello.get("arena") or {}).get("name")
            if their is not None and their != the_arena.name:
                raise SetupError(
                    f"the controller runs arena {their!r}, the simulator {the_arena.name!r}"
                )
        record = None if log_fh is None else write_record(log_fh)
        if record is not None:
            record({"type": "run", "briq": briq.__version__, "controller": list(controller),
                    "arena": the_arena.name, "arena_source": arena, "seed": seed, "episodes": episodes,
                    "sim": sim.sim_params_to_dict(params)})  # fmt: skip
        done = _run_with_progress(
            pipe, the_arena, params, episodes, sim_rng(seed, 0), 0, record, quiet=False
        )
        code = pipe.close()
        pipe = None
        click.echo(f"briq sim: arena {the_arena.name}, seed {seed}, controller {' '.join(controller)} "
                   f"(exit {code})")  # fmt: skip
        for line in summary_table(mode_label, done, params.n_insects):
            click.echo(line)
        return 0 if code == 0 else EX_SOFTWARE
    except SetupError as exc:
        click.echo(f"briq sim: {exc}", err=True)
        return exc.code
    except LoopError as exc:
        click.echo(f"briq sim: {exc}", err=True)
        return EX_SOFTWARE
    finally:
        if pipe is not None:
            pipe.close()
        if log_fh is not None:
            log_fh.close()


# ----------------------------------------------------------------------------- experiment


class SeedResult(NamedTuple):
    index: int
    by_mode: dict[str, list[Episode]]


def experiment_seed(
    job: tuple[int, np.random.SeedSequence, int, str | None, str, str],
) -> SeedResult:
    """One seed of `briq experiment ch4`: both modes on the same simulator stream (paired)."""
    index, child, episodes, sim_config, arena, rulebase = job
    learner_ss, sim_ss = child.spawn(2)
    params = load_sim_params(sim_config)
    by_mode = {}
    for mode in MODES:
        config = build_config(mode, arena, rulebase, None)
        session = Session(mode, briq.init_learner(config), np.random.default_rng(learner_ss), None,
                          save_every=10**9)  # fmt: skip
        by_mode[mode] = run_episodes(
            InProcess(session), config.arena, params, episodes, np.random.default_rng(sim_ss)
        )
    return SeedResult(index, by_mode)


def experiment_table(results: Sequence[SeedResult], episodes: int, seed: int) -> list[str]:
    """Success rates with 95 % intervals, iterations and lap time, beside Table 4.2."""
    rng = np.random.default_rng(seed)
    lines = []
    rates: dict[str, list[float]] = {}
    head = f"{'':<28}{'briq Exp. 1 (fuzzy)':<30}{'briq Exp. 2 (simple)':<30}{'thesis Exp. 1':<15}thesis Exp. 2"
    lines.append(head)
    cols: dict[str, list[str]] = {m: [] for m in MODES}
    for m in MODES:
        runs = [r.by_mode[m] for r in results]
        k = sum(e.result == "success" for run in runs for e in run)
        n = sum(len(run) for run in runs)
        per_seed = [sum(e.result == "success" for e in run) / len(run) for run in runs]
        rates[m] = per_seed
        lo, hi = stats.wilson_interval(k, n)
        blo, bhi = stats.bootstrap_mean_interval(per_seed, rng)
        succ = [e.lap_s for run in runs for e in run if e.result == "success"]
        its = [sum(e.iterations for e in run) for run in runs]
        times = [sum(e.lap_s for e in run) for run in runs]
        cols[m] = [
            f"{100 * k / n:.1f}% ({k}/{n})",
            f"[{100 * lo:.1f}, {100 * hi:.1f}]%",
            f"[{100 * blo:.1f}, {100 * bhi:.1f}]%",
            f"{np.mean(its):.0f}",
            f"{np.mean(times):.0f}",
            f"{np.median(succ):.0f}" if succ else "-",
            f"{np.mean([e.iterations for run in runs for e in run if e.result == 'success']):.1f}"
            if succ else "-",
        ]  # fmt: skip
    t1, t2 = THESIS["ch4"], THESIS["ch4-simple"]
    thesis_cols = [
        [f"{100 * t['successes'] / 32:.2f}% ({t['successes']}/32)",
         "[{:.1f}, {:.1f}]%".format(*(100 * v for v in stats.wilson_interval(t["successes"], 32))),
         "-", str(t["iterations"]), str(t["time_s"]), "-", "-"]
        for t in (t1, t2)
    ]  # fmt: skip
    labels = [
        "success rate",
        "95% CI (Wilson, pooled)",
        "95% CI (bootstrap, seeds)",
        f"iterations per {episodes} ep.",
        f"learning time per {episodes} ep. (s)",
        "median lap, successes (s)",
        "iterations per success",
    ]
    for i, lab in enumerate(labels):
        lines.append(f"{lab:<28}{cols['ch4'][i]:<30}{cols['ch4-simple'][i]:<30}"
                     f"{thesis_cols[0][i]:<15}{thesis_cols[1][i]}")  # fmt: skip
    diffs = [a - b for a, b in zip(rates["ch4"], rates["ch4-simple"], strict=True)]
    p = stats.sign_flip_p(diffs, rng)
    p_thesis = stats.fisher_exact_p(t1["successes"], 32, t2["successes"], 32)
    verdict = "significant" if p < 0.05 else "not significant"
    lines.append(
        f"Exp. 1 - Exp. 2: {100 * float(np.mean(diffs)):+.1f} points over {len(diffs)} seeds, "
        f"paired sign-flip test p = {p:.3g} ({verdict} at 5%); "
        f"thesis: +31.25 points, Fisher exact p = {p_thesis:.3g}"
    )
    return lines


def experiment_command(
    *, which: str, seeds: int, episodes: int, seed: int, jobs: int, sim_config: str | None,
    arena: str, rulebase: str,
) -> int:  # fmt: skip
    """`briq experiment ch4`: Exp. 1 against Exp. 2 over ``seeds`` seeds."""
    try:
        if which != "ch4":
            raise SetupError(f"experiment {which!r} is not available (available: ch4)")
        load_sim_params(sim_config)  # fail before starting workers
        build_config("ch4", arena, rulebase, None)
        children = np.random.SeedSequence(seed).spawn(seeds)
        jobs_list = [(i, c, episodes, sim_config, arena, rulebase) for i, c in enumerate(children)]
        if jobs <= 1:
            results = [experiment_seed(j) for j in jobs_list]
        else:
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                results = list(pool.map(experiment_seed, jobs_list))
        results.sort(key=lambda r: r.index)
        click.echo(f"briq experiment ch4: {seeds} seeds x {episodes} episodes per mode, "
                   f"root seed {seed}, arena {arena}")  # fmt: skip
        for line in experiment_table(results, episodes, seed):
            click.echo(line)
        return 0
    except SetupError as exc:
        click.echo(f"briq experiment: {exc}", err=True)
        return exc.code
