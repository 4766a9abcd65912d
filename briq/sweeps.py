"""Parameter sweeps: the simulator's and the learner's values crossed, on paired seeds.

A sweep runs one experiment (a chapter's :class:`~briq.experiments.Sweepable` design:
the thesis' ``ch3``, scripted policies, ``ch4``, one robot's learner, and ``ch5``, the
two-robot team, or a plugin's) in every *cell* of a design over named parameters, each
over ``seeds`` seeds. The design says what its arms are (``--mode``), builds the base
every cell starts from, applies a cell's values and runs one seed; this module knows
no chapter.

- :class:`Axis`: a parameter and its values. A name under ``insect.``, ``odor.``,
  ``robot.`` or a top-level simulator key (``n_insects``, ``max_episode_s``, …)
  goes to the simulator (:func:`briq.sim.sim_params_from_dict`); any other name is
  a learner's config key (``standoff_mm``, ``alpha``, …: the keys of a ``--config``
  file, :func:`briq.config_from_dict`), which chapter 3's policies do not have.
- The design: ``"grid"`` is the Cartesian product of the axes' values (the first
  axis varies slowest); ``"one-at-a-time"`` is the base (every axis at its base
  value) and then each value of each axis alone, the others at the base.
- **Paired seeds.** Seed i is the i-th ``SeedSequence`` child of the root seed in
  every cell (:func:`briq.experiments.run_seed`), so cell against cell differs by
  the parameters alone, and seeds 0…n−1 of a longer sweep are those of a shorter
  one (a sweep extended with ``--seeds`` re-runs nothing).
- **Tasks.** The work is cut per (cell, seed): :func:`run_task` runs every mode of
  one seed in one cell and returns its records. :func:`run_sweep` hands the tasks
  to any :class:`concurrent.futures.Executor` (a process pool, dask.distributed's
  ``Client.get_executor()``) or runs them in turn; the results do not depend on
  it, nor on the order in which tasks finish.
- **Records.** One plain dict per cell, mode, seed and episode (:func:`task_records`),
  with the cell's parameter values as columns, so a list of them loads into pandas
  as it is (:meth:`SweepResult.to_pandas`). :func:`finished` reads the records of an
  interrupted sweep back, checks that they are this sweep's, and keeps the
  (cell, seed) pairs that are complete, so a resumed sweep re-runs only the rest.
- :meth:`SweepResult.rows`: success per cell and mode with its Wilson and bootstrap
  95 % intervals, the halves, iterations per episode, and the first four episodes'
  length (the untrained learner of calibration target 2).

Nothing here does I/O: the executor is the caller's, and the records are values.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor, Future, as_completed
from dataclasses import dataclass, fields
from typing import Any, TypeAlias

import numpy as np

from briq._version import __version__
from briq.chapters import THESIS as THESIS_CHAPTERS
from briq.codec import JsonError, dumps, loads, show
from briq.experiments import (
    ExperimentSetup,
    SeedRun,
    Sweepable,
    SweepBase,
    records,
    seed_children,
    success_cells,
)
from briq.sim.model import SimError, SimParams, sim_params_from_dict
from briq.tasks.observation import RESULTS

Scalar: TypeAlias = bool | int | float


def sweepable(chapters: Iterable[Any] | None = None) -> dict[str, Sweepable]:
    """The experiments ``briq sweep`` can run, by name: each :class:`~briq.experiments.Sweepable`
    design of ``chapters`` (default: the thesis', ``ch3``, ``ch4`` and ``ch5``)."""
    found = THESIS_CHAPTERS.by_mode.values() if chapters is None else chapters
    return {
        name: d
        for c in dict.fromkeys(found)
        for name, d in c.experiments.items()
        if isinstance(d, Sweepable)
    }


DESIGNS = ("grid", "one-at-a-time")
SIM_GROUPS = ("insect", "odor", "robot")
SIM_TOP = tuple(sorted({f.name for f in fields(SimParams)} - set(SIM_GROUPS)))
"""The simulator's top-level keys (``n_insects``, ``max_episode_s``, …)."""
MAX_TASKS = 1_000_000
UNTRAINED = 4
"""The first episodes of a seed's run that count as the untrained learner (target 2)."""
RECORD_KEYS = ("mode", "seed", "episode", "insect", "outcome", "reason", "iterations",
               "lap_s", "reactivity")  # fmt: skip
"""An experiment record's keys (:func:`briq.experiments.records`); a sweep's adds the cell's."""


class SweepError(ValueError):
    """A sweep that cannot run as asked, or records that are not this sweep's; says which."""


# ----------------------------------------------------------------------------- the design


def side_of(name: str) -> str:
    """``"sim"`` for a simulator parameter (a group's key or a top-level key), else ``"learner"``.

    >>> side_of("insect.follow_speed_mm_s"), side_of("max_episode_s"), side_of("standoff_mm")
    ('sim', 'sim', 'learner')
    """
    return "sim" if name.split(".")[0] in SIM_GROUPS or name in SIM_TOP else "learner"


@dataclass(frozen=True, slots=True)
class Axis:
    """One parameter of a sweep and the values it takes (numbers or true/false)."""

    name: str
    values: tuple[Scalar, ...]

    @property
    def side(self) -> str:
        return side_of(self.name)

    def problems(self) -> list[str]:
        p = []
        if not isinstance(self.name, str):
            return [f"parameter name must be a string, got {show(self.name)}"]
        if not self.name or any(not part for part in self.name.split(".")):
            p.append(f"parameter name must be a dotted name, got {self.name!r}")
        if not self.values:
            p.append(f"{self.name}: give at least one value")
        for v in self.values:
            if type(v) not in (bool, int, float) or (isinstance(v, float) and not math.isfinite(v)):
                p.append(
                    f"{self.name}: value {show(v)} is not a finite number or true/false "
                    "(a Python bool, int or float)"
                )
            elif type(v) is int and abs(v) > MAX_INT:
                p.append(f"{self.name}: value {show(v)} is beyond ±2^53 (JSON readers lose it)")
        seen: set[tuple[type, Scalar]] = set()
        for v in self.values:
            if (type(v), v) in seen:
                p.append(f"{self.name}: value {show(v)} is given twice")
            seen.add((type(v), v))
        return p


MAX_INT = 2**53
"""Integers of a sweep (values, the root seed) stay within ±2^53: every JSON reader
(pandas', JavaScript's) reads them exactly."""


def _value(name: str, word: str) -> Scalar:
    """One value of ``--set``: JSON's ``true``/``false`` or a JSON number
    (:func:`briq.codec.loads`: an int without a fraction or exponent, else a float),
    named as typed when refused."""
    try:
        v = loads(word)
    except JsonError:
        v = None
    if type(v) not in (bool, int, float):
        raise SweepError(f"--set {name}: value {word!r} is not a JSON number or true/false")
    if type(v) is int and abs(v) > MAX_INT:
        raise SweepError(f"--set {name}: value {word!r} is beyond ±2^53 (JSON readers lose it)")
    return v  # type: ignore[no-any-return]


def parse_axis(text: str) -> Axis:
    """``"name=v1,v2,…"`` (the CLI's ``--set``) as an :class:`Axis`; values are JSON numbers
    or ``true``/``false``, kept as typed (``15`` an int, ``15.0`` a float).

    >>> parse_axis("insect.follow_speed_mm_s=15,30,60")
    Axis(name='insect.follow_speed_mm_s', values=(15, 30, 60))
    """
    name, eq, rest = text.partition("=")
    name = name.strip()
    if not eq or not name:
        raise SweepError(f"--set must be NAME=V1,V2,..., got {text!r}")
    axis = Axis(name, tuple(_value(name, raw.strip()) for raw in rest.split(",")))
    problems = axis.problems()
    if problems:
        raise SweepError("; ".join(problems))
    return axis


@dataclass(frozen=True, slots=True)
class Cell:
    """One cell of a design: the values it sets (one per axis in a grid; one or none in the
    one-at-a-time design, the rest at the base)."""

    index: int
    values: tuple[tuple[str, Scalar], ...]

    def columns(self, axes: Sequence[Axis]) -> dict[str, Scalar | None]:
        """Every axis' value in this cell, ``None`` where the cell leaves it at the base."""
        mine = dict(self.values)
        return {a.name: mine.get(a.name) for a in axes}

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={_text(v)}" for k, v in self.values) or "(base)"


def _text(v: Scalar) -> str:
    return ("true" if v else "false") if isinstance(v, bool) else repr(v)


def design_cells(axes: Sequence[Axis], design: str = "grid") -> tuple[Cell, ...]:
    """The cells of ``design`` over ``axes`` (module docstring), numbered from 0.

    >>> [c.label for c in design_cells([Axis("a", (1, 2)), Axis("b", (3,))])]
    ['a=1, b=3', 'a=2, b=3']
    >>> [c.label for c in design_cells([Axis("a", (1, 2)), Axis("b", (3,))], "one-at-a-time")]
    ['(base)', 'a=1', 'a=2', 'b=3']
    """
    if design == "grid":
        combos = itertools.product(*(tuple((a.name, v) for v in a.values) for a in axes))
        return tuple(Cell(i, tuple(c)) for i, c in enumerate(combos))
    if design == "one-at-a-time":
        singles = [((a.name, v),) for a in axes for v in a.values]
        return tuple(Cell(i, c) for i, c in enumerate([(), *singles]))
    raise SweepError(f"design must be one of {', '.join(DESIGNS)}, got {design!r}")


def _nested(values: Iterable[tuple[str, Scalar]]) -> dict[str, Any]:
    """Dotted names as nested tables: ``insect.c_half=0.3`` → ``{"insect": {"c_half": 0.3}}``."""
    out: dict[str, Any] = {}
    for name, v in values:
        *groups, key = name.split(".")
        table = out
        for g in groups:
            table = table.setdefault(g, {})
            if not isinstance(table, dict):
                raise SweepError(f"{name}: {g} is a value, not a table")
        table[key] = v
    return out


def cell_params(cell: Cell, base: SimParams) -> SimParams:
    """The simulator's parameters of ``cell``: ``base`` with the cell's simulator values."""
    mine = [(k, v) for k, v in cell.values if side_of(k) == "sim"]
    try:
        return sim_params_from_dict(_nested(mine), base) if mine else base
    except SimError as exc:
        raise SweepError(f"cell {cell.label}: {exc}") from None


def cell_arms(
    cell: Cell, experiment: Sweepable, base: SweepBase, params: SimParams
) -> tuple[tuple[str, Any], ...]:
    """Each arm's value in ``cell`` (a mode's learner config, a policy's arena): ``base``'s,
    with the cell's learner values applied as a ``--config`` file's keys (``alpha=0.5`` is
    a constant α), checked against the cell's simulator ``params``."""
    mine = {k: v for k, v in cell.values if side_of(k) == "learner"}
    dotted = [k for k in mine if "." in k]
    if dotted:
        raise SweepError(
            f"{dotted[0]}: not a simulator parameter (insect., odor., robot. or "
            f"{', '.join(SIM_TOP)}), and a learner's key has no dots"
        )
    try:
        return experiment.sweep_cell(base, mine, params)
    except ValueError as exc:
        raise SweepError(f"cell {cell.label}: {exc}") from None


# ----------------------------------------------------------------------------- the plan


@dataclass(frozen=True, slots=True)
class SweepPlan:
    """Everything a sweep runs, checked: its cells with their parameters, arms and seeds."""

    chapter: str  # the experiment's name (``briq sweep NAME``)
    experiment: Sweepable
    axes: tuple[Axis, ...]
    design: str
    modes: tuple[str, ...]
    seeds: int
    episodes: int
    root_seed: int
    cells: tuple[Cell, ...]
    params: tuple[SimParams, ...]  # per cell
    arms: tuple[tuple[tuple[str, Any], ...], ...]  # per cell: (mode, its config or arena)
    fingerprint: str  # of everything but the seed count: briq's version, the axes, the bases

    @property
    def n_tasks(self) -> int:
        return len(self.cells) * self.seeds


def plan_sweep(
    chapter: str,
    axes: Sequence[Axis] | Mapping[str, Sequence[Scalar]],
    *,
    design: str = "grid",
    modes: Sequence[str] | None = None,
    seeds: int = 20,
    episodes: int | None = None,
    seed: int = 0,
    params: SimParams | None = None,
    configs: Mapping[str, Any] | None = None,
    arena: Any = None,
    setup: ExperimentSetup | None = None,
    experiment: Sweepable | None = None,
) -> SweepPlan:
    """Check a sweep and build every cell's parameters before anything runs.

    Args:
        chapter: the experiment to sweep, by name: ``"ch3"`` (scripted policies),
            ``"ch4"`` or ``"ch5"`` (:func:`sweepable`), or any name with ``experiment``
            (a plugin's :class:`~briq.experiments.Sweepable` design).
        axes: :class:`Axis` values, or a mapping ``{name: values}``.
        design: ``"grid"`` or ``"one-at-a-time"``.
        modes: the experiment's arms (modes; policies for ch3) to run in each cell;
            default its first (``ch4``: Exp. 1; ``ch5``: Exp. B; ``ch3``: the operator).
        seeds: seeds per cell; episodes: per seed and mode (default: the thesis' count).
        seed: the root seed.
        params: the simulator's base (default: the experiment's own, as ``briq experiment``).
        configs: a base learner config per mode (default: each mode's shipped arena and
            rule base).
        arena: ch3 only, the policies' arena (default ``open_ch3``).
        setup: the command line's options and files (``--arena``, ``--rulebase``,
            ``--config``, ``--sim-config``), as ``briq experiment`` reads them; the
            objects above override them.

    Raises:
        SweepError: naming the axis, cell or value that cannot run.
    """
    if experiment is None:
        known = sweepable()
        if chapter not in known:
            raise SweepError(f"chapter must be one of {', '.join(known)}, got {chapter!r}")
        experiment = known[chapter]
    arms = experiment.arms
    axes = _axes(axes)
    if isinstance(modes, str):
        raise SweepError(f"modes must be a list of mode names, got the string {modes!r}")
    problems = [p for a in axes for p in a.problems()]
    names = [a.name for a in axes]
    problems += [
        f"{n}: the axis is given twice" for n in sorted({n for n in names if names.count(n) > 1})
    ]
    problems += [
        f"{a}: a value, and {b}: a table inside it; give one or the other"
        for a in sorted(set(names)) for b in sorted(set(names))
        if isinstance(a, str) and isinstance(b, str) and b.startswith(a + ".")
    ]  # fmt: skip
    modes = tuple(modes) if modes else arms[:1]
    problems += [
        f"mode {m!r} is not one of chapter {chapter}'s ({', '.join(arms)})"
        for m in modes
        if m not in arms
    ]
    if len(set(modes)) != len(modes):
        problems.append(f"a mode is given twice in {', '.join(modes)}")
    for what, v in (("seeds", seeds), ("episodes", episodes), ("seed", seed)):
        low = 0 if what == "seed" else 1
        if v is not None and (type(v) is not int or not low <= v < MAX_INT):
            problems.append(f"{what} must be an integer in [{low}, 2^53), got {show(v)}")
    if params is not None and not isinstance(params, SimParams):
        problems.append(f"params must be a SimParams, got {type(params).__name__}")
    if problems:
        raise SweepError("; ".join(problems))
    if design not in DESIGNS:
        raise SweepError(f"design must be one of {', '.join(DESIGNS)}, got {design!r}")
    learner_keys = [a.name for a in axes if a.side == "learner"]
    try:
        base = experiment.sweep_base(
            modes, setup or ExperimentSetup(seeds), params=params, configs=configs, arena=arena,
            learner_keys=learner_keys,
        )  # fmt: skip
    except ValueError as exc:
        raise SweepError(str(exc)) from None
    sizes = [len(a.values) for a in axes]
    n_cells = math.prod(sizes) if design == "grid" else 1 + sum(sizes)
    if n_cells * seeds > MAX_TASKS:  # before the cells are built: 100^4 of them take minutes
        raise SweepError(f"{n_cells} cells x {seeds} seeds is more than {MAX_TASKS} tasks")
    cells = design_cells(axes, design)
    by_cell_params = tuple(cell_params(c, base.params) for c in cells)
    by_cell_arms = tuple(
        cell_arms(c, experiment, base, p) for c, p in zip(cells, by_cell_params, strict=True)
    )
    n = experiment.episodes if episodes is None else episodes
    identity = (__version__, chapter, axes, design, modes, n, seed, base.params, base.identity)
    fingerprint = hashlib.sha256(repr(identity).encode("utf-8")).hexdigest()[:16]
    return SweepPlan(chapter, experiment, axes, design, modes, seeds, n, seed, cells,
                     by_cell_params, by_cell_arms, fingerprint)  # fmt: skip


def _axes(axes: Any) -> tuple[Axis, ...]:
    """A sequence of :class:`Axis`, or a mapping ``{name: values}`` (numpy scalars become
    Python numbers), as axes; anything else is refused."""
    if isinstance(axes, Mapping):
        out = []
        for k, v in axes.items():
            if isinstance(v, (str, bytes)) or not isinstance(v, (Sequence, np.ndarray)):
                name = k if isinstance(k, str) else show(k)
                raise SweepError(f"{name}: the values must be a list, got {show(v)}")
            out.append(Axis(k, tuple(x.item() if isinstance(x, np.generic) else x for x in v)))
        return tuple(out)
    if isinstance(axes, (str, bytes)) or not isinstance(axes, Sequence):
        raise SweepError(
            f"axes must be a mapping {{name: values}} or Axis objects, got {show(axes)}"
        )
    if not all(isinstance(a, Axis) for a in axes):
        raise SweepError("axes must be a mapping {name: values} or a list of Axis objects")
    return tuple(axes)


# ----------------------------------------------------------------------------- tasks


@dataclass(frozen=True, slots=True)
class SweepTask:
    """One (cell, seed) of a sweep, picklable: what a worker needs and nothing more."""

    cell: int
    columns: tuple[tuple[str, Scalar | None], ...]
    fingerprint: str
    root_seed: int
    experiment: Sweepable
    job: Any  # the experiment's seed_job

    @property
    def key(self) -> tuple[int, int]:
        return (self.cell, self.job.index)


@dataclass(frozen=True, slots=True)
class TaskDone:
    """A finished task: its (cell, seed) and its records, in canonical order."""

    cell: int
    seed: int
    records: tuple[dict[str, Any], ...]

    @property
    def key(self) -> tuple[int, int]:
        return (self.cell, self.seed)


def sweep_tasks(plan: SweepPlan) -> list[SweepTask]:
    """Every (cell, seed) task of ``plan``, cell by cell; seed i is the same child in each."""
    children = seed_children(np.random.SeedSequence(plan.root_seed), plan.seeds)
    out = []
    for cell, params, arms in zip(plan.cells, plan.params, plan.arms, strict=True):
        columns = tuple(cell.columns(plan.axes).items())
        for i, child in enumerate(children):
            job = plan.experiment.seed_job(i, child, plan.episodes, params, arms)
            out.append(SweepTask(cell.index, columns, plan.fingerprint, plan.root_seed,
                                 plan.experiment, job))  # fmt: skip
    return out


def task_records(task: SweepTask, run: SeedRun) -> tuple[dict[str, Any], ...]:
    """The task's records: ``cell``, the axes' values, ``sweep`` (the plan's fingerprint),
    ``root_seed``, then an experiment's record (:func:`briq.experiments.records`), mode
    by mode, episode by episode."""
    head = {"cell": task.cell, **dict(task.columns), "sweep": task.fingerprint,
            "root_seed": task.root_seed}  # fmt: skip
    return tuple({**head, **r} for r in records([run]))


def run_task(task: SweepTask) -> TaskDone:
    """Run one (cell, seed): every mode on the seed's simulator stream (the paired design)."""
    return TaskDone(
        task.cell, task.job.index, task_records(task, task.experiment.run_job(task.job))
    )


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True, slots=True)
class SweepResult:
    """A sweep's records by (cell, seed), and the plan they answer."""

    plan: SweepPlan
    by_task: Mapping[tuple[int, int], tuple[dict[str, Any], ...]]

    @property
    def records(self) -> list[dict[str, Any]]:
        """Every record, by cell, seed, mode and episode: the same list whatever ran the
        tasks and in whatever order they finished."""
        return [r for key in sorted(self.by_task) for r in self.by_task[key]]

    def to_pandas(self) -> Any:
        """The records as a ``pandas.DataFrame`` (needs pandas: ``pip install "briq[pandas]"``)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError(
                'SweepResult.to_pandas needs pandas: pip install "briq[pandas]" '
                "(SweepResult.records is a list of plain dicts without it)"
            ) from None
        return pd.DataFrame.from_records(self.records)

    def rows(self) -> list[list[str]]:
        """The summary: a header and one row per cell and mode, as strings."""
        return summary_rows(self.plan, self.records)


def summary_rows(plan: SweepPlan, recs: Sequence[Mapping[str, Any]]) -> list[list[str]]:
    """Per cell and mode: success with its 95 % intervals (Wilson over episodes, bootstrap
    over seeds), the first and second halves, iterations per episode, and the first
    :data:`UNTRAINED` episodes' length (calibration target 2's untrained learner).

    The bootstrap of cell c and the m-th mode draws from ``default_rng([root_seed, c, m])``:
    the same rows for the same sweep, whatever ran it and in whatever order (another
    design, another order of the axes or of ``--mode`` numbers the cells and modes
    otherwise, and so draws other bootstrap resamples).
    """
    grid = plan.design == "grid"
    head = [*(a.name for a in plan.axes)] if grid else ["cell"]
    header = ["#", *head, "mode", "success", "95% CI (Wilson)", "95% CI (bootstrap, seeds)",
              "1st / 2nd half", "it./episode", f"it., first {UNTRAINED} ep."]  # fmt: skip
    by: dict[tuple[int, str], dict[int, list[Mapping[str, Any]]]] = {}
    for r in recs:
        by.setdefault((r["cell"], r["mode"]), {}).setdefault(r["seed"], []).append(r)
    rows = [header]
    for cell in plan.cells:
        cols = cell.columns(plan.axes)
        label = (
            [_text(v) if v is not None else "-" for v in cols.values()] if grid else [cell.label]
        )
        for m_i, mode in enumerate(plan.modes):
            runs = [sorted(eps, key=lambda r: r["episode"]) for _, eps in
                    sorted(by.get((cell.index, mode), {}).items())]  # fmt: skip
            rows.append([str(cell.index), *label, mode,
                         *_summary(runs, np.random.default_rng([plan.root_seed, cell.index, m_i]))])  # fmt: skip
    return rows


def _summary(runs: list[list[Mapping[str, Any]]], rng: np.random.Generator) -> list[str]:
    eps = [e for run in runs for e in run]
    if not eps:
        return ["-"] * 6
    untrained = [e["iterations"] for run in runs for e in run[:UNTRAINED]]
    return [
        *success_cells([[e["outcome"] == "success" for e in run] for run in runs], rng),
        f"{np.mean([e['iterations'] for e in eps]):.1f}",
        f"{np.mean(untrained):.1f}",
    ]


# ----------------------------------------------------------------------------- resuming


def _same(a: Any, b: Any) -> bool:
    """The same JSON text (``15`` is not ``15.0``, nor ``0.0`` ``-0.0``: the bytes would differ)."""
    return dumps(a) == dumps(b)


_EPISODE_FIELDS: tuple[tuple[str, type], ...] = (
    ("insect", int), ("outcome", str), ("reason", str), ("iterations", int), ("lap_s", float),
    ("reactivity", float),
)  # fmt: skip


def _field_problem(r: Mapping[str, Any]) -> str | None:
    """What is wrong with a record's own fields (types, ranges), if anything."""
    for key, kind in _EPISODE_FIELDS:
        v = r[key]
        wrong = type(v) is not kind or (isinstance(v, float) and not math.isfinite(v))
        if wrong:
            return f"{key} must be {'an' if kind is int else 'a'} {kind.__name__}, got {show(v)}"
    if r["outcome"] not in RESULTS:
        return f"outcome must be one of {', '.join(RESULTS)}, got {show(r['outcome'])}"
    if r["insect"] < 1 or r["iterations"] < 0 or r["lap_s"] < 0:
        return "insect must be >= 1, iterations and lap_s >= 0"
    return None


def _keys_problem(got: Sequence[str], keys: Sequence[str]) -> str:
    missing = [k for k in keys if k not in got]
    extra = [k for k in got if k not in keys]
    if missing or extra:
        return ("not a record of this sweep: " + "; ".join(
            ([f"no {', '.join(missing)}"] if missing else [])
            + ([f"unknown {', '.join(map(str, extra))}"] if extra else [])))  # fmt: skip
    return f"not a record of this sweep: its keys are in another order ({', '.join(got)})"


def finished(
    plan: SweepPlan, recs: Iterable[Mapping[str, Any]]
) -> dict[tuple[int, int], tuple[dict[str, Any], ...]]:
    """The complete (cell, seed) pairs among the records of an earlier run of ``plan``.

    Every record must be this sweep's: its fingerprint (briq's version, the axes, the
    design, the modes, the episodes, the root seed and the base parameters and configs:
    everything but the number of seeds), its cell's values, a mode, a seed and an
    episode in range, no record twice, and fields of the right types. A pair is
    complete with every mode's every episode. Only the last pair in the file may be
    incomplete (a write cut short); its records are dropped, and the pair runs again.
    Anything else raises :class:`SweepError` naming the record (1-based), so no one's
    data is silently dropped or mixed with another sweep's.
    """
    keys = ("cell", *(a.name for a in plan.axes), "sweep", "root_seed", *RECORD_KEYS)
    pairs: dict[tuple[int, int], dict[tuple[int, int], dict[str, Any]]] = {}
    order: list[tuple[int, int]] = []
    for n, r in enumerate(recs, 1):
        where = f"record {n}"
        if not isinstance(r, Mapping):
            raise SweepError(f"{where}: not a record of this sweep, but {show(r, 40)}")
        if tuple(r) != keys:
            raise SweepError(f"{where}: {_keys_problem(list(r), keys)}")
        c = r["cell"]
        if isinstance(c, bool) or not isinstance(c, int) or not 0 <= c < len(plan.cells):
            raise SweepError(
                f"{where}: cell {show(c)} is not one of this sweep's 0-{len(plan.cells) - 1}"
            )
        for name, v in plan.cells[c].columns(plan.axes).items():
            if not _same(r[name], v):
                raise SweepError(f"{where}: cell {c} has {name}={show(v)} in this sweep, "
                                 f"the record {show(r[name])}")  # fmt: skip
        if not _same(r["root_seed"], plan.root_seed):
            raise SweepError(
                f"{where}: root seed {show(r['root_seed'])}, this sweep's is {plan.root_seed}"
            )
        if r["mode"] not in plan.modes:
            raise SweepError(
                f"{where}: mode {show(r['mode'])} is not one of {', '.join(plan.modes)}"
            )
        s, e = r["seed"], r["episode"]
        for what, v, top in (("seed", s, plan.seeds), ("episode", e, plan.episodes)):
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < top:
                raise SweepError(f"{where}: {what} {show(v)} is not in this sweep's 0-{top - 1}")
        problem = _field_problem(r)
        if problem is not None:
            raise SweepError(f"{where}: {problem}")
        if r["sweep"] != plan.fingerprint:
            raise SweepError(
                f"{where} was written by another sweep (fingerprint {show(r['sweep'])}, this "
                f"one's {plan.fingerprint!r}): other --config, --sim-config, --arena, --rulebase, "
                "--episodes, --mode, --design or values, or another briq"
            )
        pair, slot = (c, s), (plan.modes.index(r["mode"]), e)
        if pair not in pairs:
            pairs[pair] = {}
            order.append(pair)
        if slot in pairs[pair]:
            raise SweepError(f"{where}: cell {c}, seed {s}, mode {r['mode']}, episode {e} twice")
        pairs[pair][slot] = dict(r)
    full = len(plan.modes) * plan.episodes
    out = {}
    for pair in order:
        have = pairs[pair]
        if len(have) == full:
            out[pair] = tuple(have[k] for k in sorted(have))
        elif pair != order[-1]:
            raise SweepError(
                f"cell {pair[0]}, seed {pair[1]} has {len(have)} of {full} records and is not "
                "the last in the file: not an interrupted run of this sweep "
                "(other --episodes or --mode?)"
            )
    return out


# ----------------------------------------------------------------------------- running


def run_sweep(
    plan: SweepPlan,
    *,
    executor: Executor | None = None,
    done: Mapping[tuple[int, int], tuple[dict[str, Any], ...]] | None = None,
    on_task: Callable[[TaskDone], None] | None = None,
) -> SweepResult:
    """Run the tasks of ``plan`` not in ``done`` (:func:`finished`).

    ``executor`` runs them (``None``: one after another, here); ``on_task`` hears of each
    as it finishes (in the order they finish: a journal, a progress bar). If a task
    fails, the tasks not yet started are cancelled and the error is raised; what
    ``on_task`` heard of is the work to keep.
    """
    by_task: dict[tuple[int, int], tuple[dict[str, Any], ...]] = dict(done or {})
    todo = [t for t in sweep_tasks(plan) if t.key not in by_task]

    def keep(d: TaskDone) -> None:
        by_task[d.key] = d.records
        if on_task is not None:
            on_task(d)

    if executor is None:
        for t in todo:
            keep(run_task(t))
    else:
        futures: list[Future[TaskDone]] = [executor.submit(run_task, t) for t in todo]
        try:
            for f in as_completed(futures):
                keep(f.result())
        finally:
            for f in futures:
                f.cancel()
    return SweepResult(plan, by_task)


def sweep(
    chapter: str,
    axes: Sequence[Axis] | Mapping[str, Sequence[Scalar]],
    *,
    executor: Executor | None = None,
    on_task: Callable[[TaskDone], None] | None = None,
    **plan: Any,
) -> SweepResult:
    """Plan and run a sweep in one call: :func:`plan_sweep`'s arguments, then :func:`run_sweep`'s.

    >>> r = sweep("ch4", {"insect.follow_speed_mm_s": [15, 30]}, seeds=1, episodes=1)
    >>> [(x["insect.follow_speed_mm_s"], x["mode"], x["seed"], x["episode"]) for x in r.records]
    [(15, 'ch4', 0, 0), (30, 'ch4', 0, 0)]
    """
    return run_sweep(plan_sweep(chapter, axes, **plan), executor=executor, on_task=on_task)
