"""Experiments on the simulator: runs of a learner, the paired-seed design, Table 4.2 beside ours.

- :func:`learn_on_sim` runs one chapter-4 learner for some episodes and returns the
  episodes' records.
- :func:`experiment` runs Exp. 1 (fuzzy reward) and Exp. 2 (simple reward) over
  many seeds. Seed i is the i-th ``SeedSequence`` child of the root seed; it is
  split into a learner stream and a simulator stream, and both modes get the
  *same* simulator stream (paired design: the same insects and days, so the
  difference between the modes is the learner's). ``mapper`` runs the seeds (the
  builtin ``map`` serially, a process pool's ``map`` in parallel): the results do
  not depend on it.
- :func:`summary_rows` and :func:`experiment_rows` set the results beside the
  thesis' figures (:data:`THESIS`, from ``briq/data/thesis.toml``), with Wilson and
  bootstrap 95 % intervals and a paired sign-flip test (:mod:`briq.stats`).

Everything returns plain records and rows of strings; the CLI only prints them.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from importlib import resources
from typing import Any

import numpy as np

from briq import stats
from briq.agents.tabular import LearnerConfig, LearnerError, init_learner
from briq.protocol.controller import MODES, Controller, ControllerParams, ControllerState
from briq.sim.episode import EpisodeRecord, Record, run_episodes
from briq.sim.model import SimParams

THESIS: dict[str, dict[str, Any]] = tomllib.loads(
    resources.files("briq.data").joinpath("thesis.toml").read_text("utf-8")
)
"""Table 4.2 of the thesis by mode: episodes, successes, iterations, time, per-insect rates."""


def learn_on_sim(
    mode: str,
    config: LearnerConfig,
    params: SimParams,
    episodes: int,
    learner_rng: np.random.Generator,
    sim_rng: np.random.Generator,
    *,
    state: ControllerState | None = None,
    seed: int | None = None,
    explain: bool = False,
    on_record: Record | None = None,
    on_episode: Callable[[EpisodeRecord], None] | None = None,
) -> tuple[list[EpisodeRecord], ControllerState]:
    """``episodes`` episodes of a chapter-4 learner (fresh, or ``state``) on the simulator."""
    start = ControllerState(init_learner(config)) if state is None else state
    agent = Controller(ControllerParams(mode, config, seed, explain), learner_rng)
    return run_episodes(
        agent, start, config.task.arena, params, episodes, sim_rng,
        start.learner.episode, on_record, on_episode,
    )  # fmt: skip


@dataclass(frozen=True, slots=True)
class SeedJob:
    """One seed of :func:`experiment` (picklable, for a process pool)."""

    index: int
    seed: np.random.SeedSequence
    episodes: int
    params: SimParams
    configs: tuple[tuple[str, LearnerConfig], ...]


@dataclass(frozen=True, slots=True)
class SeedRun:
    """The episodes of every mode for one seed."""

    index: int
    by_mode: dict[str, list[EpisodeRecord]]


def run_seed(job: SeedJob) -> SeedRun:
    """Every mode of one seed on the same simulator stream (the paired design)."""
    learner_ss, sim_ss = job.seed.spawn(2)
    by_mode = {}
    for mode, config in job.configs:
        records, _ = learn_on_sim(
            mode, config, job.params, job.episodes,
            np.random.default_rng(learner_ss), np.random.default_rng(sim_ss),
        )  # fmt: skip
        by_mode[mode] = records
    return SeedRun(job.index, by_mode)


def experiment(
    configs: dict[str, LearnerConfig],
    params: SimParams,
    *,
    seeds: int = 20,
    episodes: int = 32,
    seed: int = 0,
    mapper: Callable[[Callable[[SeedJob], SeedRun], Iterable[SeedJob]], Iterator[SeedRun]] = map,
) -> list[SeedRun]:
    """Each mode of ``configs`` (e.g. ``{"ch4": …, "ch4-simple": …}``) over ``seeds`` seeds.

    ``mapper`` runs the seeds: the builtin ``map`` serially, a process pool's ``map``
    in parallel; the results do not depend on it.
    """
    for mode in configs:
        if mode not in MODES:
            raise LearnerError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    children = np.random.SeedSequence(seed).spawn(seeds)
    jobs = [SeedJob(i, c, episodes, params, tuple(configs.items())) for i, c in enumerate(children)]
    return sorted(mapper(run_seed, jobs), key=lambda r: r.index)


def _rate(k: int, n: int) -> str:
    return f"{k} ({100 * k / n:.4g}%)" if n else "0"


def summary_rows(
    mode: str, episodes: Sequence[EpisodeRecord], n_insects: int
) -> list[tuple[str, str, str]]:
    """Table 4.2's rows (label, this run, the thesis) for one run of ``mode``."""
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
    return rows


def _mode_column(runs: list[list[EpisodeRecord]], rng: np.random.Generator) -> list[str]:
    k = sum(e.result == "success" for run in runs for e in run)
    n = sum(len(run) for run in runs)
    per_seed = [sum(e.result == "success" for e in run) / len(run) for run in runs]
    lo, hi = stats.wilson_interval(k, n)
    blo, bhi = stats.bootstrap_mean_interval(per_seed, rng)
    wins = [e for run in runs for e in run if e.result == "success"]
    return [
        f"{100 * k / n:.1f}% ({k}/{n})",
        f"[{100 * lo:.1f}, {100 * hi:.1f}]%",
        f"[{100 * blo:.1f}, {100 * bhi:.1f}]%",
        f"{np.mean([sum(e.iterations for e in run) for run in runs]):.0f}",
        f"{np.mean([sum(e.lap_s for e in run) for run in runs]):.0f}",
        f"{np.median([e.lap_s for e in wins]):.0f}" if wins else "-",
        f"{np.mean([e.iterations for e in wins]):.1f}" if wins else "-",
    ]


def _thesis_column(t: dict[str, Any]) -> list[str]:
    lo, hi = stats.wilson_interval(t["successes"], t["episodes"])
    return [
        f"{100 * t['successes'] / t['episodes']:.2f}% ({t['successes']}/{t['episodes']})",
        f"[{100 * lo:.1f}, {100 * hi:.1f}]%",
        "-",
        str(t["iterations"]),
        str(t["time_s"]),
        "-",
        "-",
    ]


def experiment_rows(
    results: Sequence[SeedRun], episodes: int, seed: int
) -> tuple[list[list[str]], str]:
    """Exp. 1 against Exp. 2 beside Table 4.2: a header and rows of strings, and the verdict.

    Columns: label, briq Exp. 1, briq Exp. 2, thesis Exp. 1, thesis Exp. 2. The
    verdict line gives the mean per-seed difference with its paired sign-flip p
    and the thesis' difference with its Fisher exact p.
    """
    rng = np.random.default_rng(seed)
    modes = ("ch4", "ch4-simple")
    cols = [_mode_column([r.by_mode[m] for r in results], rng) for m in modes]
    cols += [_thesis_column(THESIS[m]) for m in modes]
    labels = [
        "success rate",
        "95% CI (Wilson, pooled)",
        "95% CI (bootstrap, seeds)",
        f"iterations per {episodes} ep.",
        f"learning time per {episodes} ep. (s)",
        "median lap, successes (s)",
        "iterations per success",
    ]
    header = ["", "briq Exp. 1 (fuzzy)", "briq Exp. 2 (simple)", "thesis Exp. 1", "thesis Exp. 2"]
    rows = [header] + [[lab, *(c[i] for c in cols)] for i, lab in enumerate(labels)]
    rates = {
        m: [sum(e.result == "success" for e in r.by_mode[m]) / len(r.by_mode[m]) for r in results]
        for m in modes
    }
    diffs = [a - b for a, b in zip(rates["ch4"], rates["ch4-simple"], strict=True)]
    p = stats.sign_flip_p(diffs, rng)
    t1, t2 = THESIS["ch4"], THESIS["ch4-simple"]
    p_thesis = stats.fisher_exact_p(
        t1["successes"], t1["episodes"], t2["successes"], t2["episodes"]
    )
    gap = 100 * (t1["successes"] / t1["episodes"] - t2["successes"] / t2["episodes"])
    verdict = "significant" if p < 0.05 else "not significant"
    line = (
        f"Exp. 1 - Exp. 2: {100 * float(np.mean(diffs)):+.1f} points over {len(diffs)} seeds, "
        f"paired sign-flip test p = {p:.3g} ({verdict} at 5%); "
        f"thesis: {gap:+.2f} points, Fisher exact p = {p_thesis:.3g}"
    )
    return rows, line
