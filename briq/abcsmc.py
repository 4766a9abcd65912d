"""The calibration run of issue #24: pyabc's ABC-SMC over :mod:`briq.calibration`.

The ``calibrate`` extra (pyabc), outside the pure core like :mod:`briq.hw`: nothing in
``briq/`` imports this module, ``import briq`` does not, and ``briq.calibrate`` and
``briq calibrate`` (cli/calibrate.py) import it when called. It writes one folder:

- ``manifest.json``: the :class:`Plan`, briq's version, the SHA-256 of the parameter
  space (bounds and shapes) and of the held-in data, and the distance's scale floors
  (:data:`briq.calibration.SCALE_FLOORS`); a second call on the folder refuses a
  different one, naming the field;
- ``pilot.jsonl``: the prior predictive pilot, one evaluation a line, appended as each
  finishes (a cut-off last line is dropped and run again); the distance's scales
  (:func:`briq.calibration.robust_scales`) and the first tolerance (the pilot's median
  distance) are computed from it, so a resumed run computes the same;
- ``abc.db``: pyabc's history (SQLite), one generation a transaction;
- ``posterior.json``: the last generation's weighted particles, their statistics and the
  run's figures, rewritten atomically after each generation.

**Reproducible from the seed, on any executor.** pyabc's own parallel samplers take
whichever proposal finishes first and reseed numpy from the OS, so a run is not a
function of its seed. :class:`StaticSampler` is: proposal ``i`` of generation ``t`` is
drawn and simulated with numpy's global generator seeded from ``(seed, t, i)`` (in the
worker, or saved and restored here), and a generation is the proposals ``0, 1, …`` up
to the ``n``-th accepted, in that order, however many run at once (the few that run
past it are discarded). The proposals draw from numpy's global generator (pyabc's
kernels and priors do), so a worker must run one proposal at a time: a process pool, or
Dask workers of one thread each (``--scheduler local:N`` starts them so; a remote
cluster's workers must be started with ``--nthreads 1``). Every generation is one
``ABCSMC.load`` and ``run`` of one
population, so an uninterrupted run and one resumed after an interruption take the
same steps: a generation cut off is sampled again from the same seeds.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import itertools
import json
import logging
import math
import os
import random
from collections import deque
from collections.abc import Callable, Generator, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, Future
from dataclasses import asdict, dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any, cast

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy import stats as scipy_stats

from briq import calibration as cal
from briq._version import __version__

try:
    import cloudpickle
    import pyabc
    from pyabc.sampler import Sampler
except ImportError as exc:  # pragma: no cover - the extra's absence is tested by message
    raise ImportError(
        'briq calibrate needs pyabc, which is not installed: pip install "briq[calibrate]" '
        "(the optional extra 'calibrate')"
    ) from exc

FORMAT = "briq.calibration/1"
"""The folder's format, in ``manifest.json`` and ``posterior.json``."""


@dataclass(frozen=True, slots=True)
class Plan:
    """How much a calibration runs. The default fits the issue's budget (about 60 minutes
    on 2 cores at 3 s an evaluation: docs/calibration.md gives the measured run).

    Attributes:
        seed: the root seed (the pilot's draws, every proposal's, every simulation's).
        pilot: prior predictive evaluations for the scales and the first tolerance.
        population: particles per generation.
        generations: at most this many generations.
        max_simulations: no new generation when the pilot's and the generations'
            evaluations, plus the next one's expected (the population over the last
            acceptance), would pass this.
        min_acceptance: no new generation after one accepting fewer than this share.
        episodes, operator_episodes, probe_trials: one evaluation's size
            (:func:`briq.calibration.simulate`): the thesis' 32 and 10, 200 trials a side.
    """

    seed: int = 0
    pilot: int = 100
    population: int = 100
    generations: int = 8
    max_simulations: int = 1500
    min_acceptance: float = 0.02
    episodes: int = 32
    operator_episodes: int = 10
    probe_trials: int = 200

    def problems(self) -> list[str]:
        """Every field out of range, named."""
        out = []
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "min_acceptance":
                if not (isinstance(v, float | int) and 0.0 <= v < 1.0):
                    out.append(f"plan.min_acceptance: expected a share in [0, 1), got {v!r}")
            elif (
                isinstance(v, bool) or not isinstance(v, int) or v < (0 if f.name == "seed" else 1)
            ):
                what = "non-negative" if f.name == "seed" else "positive"
                out.append(f"plan.{f.name}: expected a {what} integer, got {v!r}")
        if not out and self.pilot < 2:
            out.append(f"plan.pilot: at least 2 evaluations to measure a spread, got {self.pilot}")
        if not out and self.episodes < cal.FIRST:
            out.append(
                f"plan.episodes: at least {cal.FIRST} (the untrained phase), got {self.episodes}"
            )
        return out


QUICK = Plan(pilot=4, population=3, generations=2, max_simulations=200, episodes=8,
             operator_episodes=2, probe_trials=10)  # fmt: skip
"""``briq calibrate --quick``: every step of a run, in about a minute on one core
(8-episode learners, 3 operator episodes): a check that it works, not a posterior."""


POINT_CANDIDATES = 10
"""The point estimate is chosen among this many particles: those whose own simulation
came closest to the thesis (:func:`choose_point`)."""
POINT_RUNS = 4
"""Fresh runs of each candidate, pooled, by which the closest is chosen."""


class CalibrationRunError(cal.CalibrationError):
    """A folder that belongs to another run, or a run that cannot go on."""


@dataclass(frozen=True, slots=True)
class Progress:
    """What a run reports as it goes: ``stage`` "pilot" or "generation t"; ``done`` of
    ``total`` (pilot evaluations, or the generation's accepted particles); ``evaluated``,
    the stage's evaluations so far."""

    stage: str
    done: int
    total: int
    evaluated: int


@dataclass(frozen=True, slots=True)
class Generation:
    """One finished generation: its tolerance, evaluations, acceptance and effective size."""

    t: int
    epsilon: float
    evaluations: int
    acceptance: float
    ess: float


@dataclass(frozen=True, slots=True)
class Result:
    """A finished (or stopped) run: the posterior, its generations, why it stopped, and its
    point estimate (:func:`choose_point`)."""

    posterior: cal.Posterior
    generations: tuple[Generation, ...]
    stopped: str
    simulations: int
    scales: dict[str, float]
    folder: Path
    point: dict[str, float]


# ----------------------------------------------------------------------------- one evaluation


def evaluate(values: Mapping[str, float], plan: Plan) -> dict[str, float]:
    """The held-in statistics at ``values`` (the pilot's and pyabc's model): seeded by the
    point (:func:`briq.calibration.particle_seed`), NaN where the run gives none."""
    stats = cal.simulate(
        values, cal.particle_seed(values, plan.seed), episodes=plan.episodes,
        operator_episodes=plan.operator_episodes, probe_trials=plan.probe_trials,
    )  # fmt: skip
    return {k: (math.nan if v is None else float(v)) for k, v in stats.items()}


def _model(par: Mapping[str, float], *, priors: cal.Priors, plan: Plan) -> dict[str, float]:
    return evaluate(cal.values_of(priors, par), plan)


def _none(stats: Mapping[str, float]) -> dict[str, float | None]:
    return {k: (None if not math.isfinite(v) else v) for k, v in stats.items()}


def _distance(
    x: Mapping[str, float], x0: Mapping[str, float], *, observed: Mapping[str, cal.Target],
    scales: Mapping[str, float], names: Sequence[str],
) -> float:  # fmt: skip
    return cal.distance(_none(x), observed, scales, names)


# ----------------------------------------------------------------------------- the sampler


def _seed_words(root: int, t: int, i: int) -> npt.NDArray[np.uint32]:
    words = np.random.SeedSequence([root, t + 1, i]).generate_state(4, dtype=np.uint32)
    return cast(npt.NDArray[np.uint32], words)


@contextlib.contextmanager
def _global_rngs(words: npt.NDArray[np.uint32]) -> Iterator[None]:
    """numpy's and Python's global generators seeded from ``words``, restored after."""
    np_state, py_state = np.random.get_state(), random.getstate()
    np.random.seed(words)
    random.seed(int(words[0]))
    try:
        yield
    finally:
        np.random.set_state(np_state)
        random.setstate(py_state)


def _propose(blob: bytes, words: npt.NDArray[np.uint32]) -> Any:
    """One proposal of pyabc's ``simulate_one`` (cloudpickled), in a worker or here."""
    simulate_one = cloudpickle.loads(blob)
    with _global_rngs(words):
        return simulate_one()


class StaticSampler(Sampler):  # type: ignore[misc]
    """A pyabc sampler whose generations are functions of the seed (module docstring).

    ``executor`` (a ``concurrent.futures.Executor``: briq's process pool, Dask's
    ``client.get_executor()``) runs ``width`` proposals at once; None runs them here.
    ``tick(Progress)`` is called after each evaluation.
    """

    def __init__(
        self, root: int, executor: Executor | None = None, width: int = 1,
        tick: Callable[[Progress], None] | None = None,
    ) -> None:  # fmt: skip
        super().__init__()
        self.root, self.executor, self.width = root, executor, max(1, width)
        self.tick = tick

    def sample_until_n_accepted(
        self, n: int, simulate_one: Callable[[], Any], t: int, *, max_eval: float = math.inf,
        all_accepted: bool = False, ana_vars: Any = None,
    ) -> Any:  # fmt: skip
        blob = cloudpickle.dumps(simulate_one)
        sample = self._create_empty_sample()
        proposals = ((blob, _seed_words(self.root, t, i)) for i in itertools.count())
        evaluated = accepted = 0
        results = _map_ordered(self.executor, self.width, _propose, proposals)
        try:
            for particle in results:
                sample.append(particle)
                evaluated += 1
                accepted += bool(particle.accepted)
                if self.tick is not None:
                    self.tick(Progress(f"generation {t}", accepted, n, evaluated))
                if accepted >= n:
                    break
        finally:
            results.close()  # the proposals still running are cancelled
        self.nr_evaluations_ = evaluated
        return sample


def _map_ordered(
    executor: Executor | None, width: int, fn: Callable[..., Any], args: Iterable[tuple[Any, ...]]
) -> Generator[Any, None, None]:
    """``fn(*a)`` for each of ``args``, yielded in order, ``width`` at a time on ``executor``."""
    if executor is None:
        for a in args:
            yield fn(*a)
        return
    pending: deque[Future[Any]] = deque()
    it = iter(args)
    try:
        for a in it:
            pending.append(executor.submit(fn, *a))
            if len(pending) >= width:
                break
        while pending:
            yield pending.popleft().result()
            for a in it:
                pending.append(executor.submit(fn, *a))
                break
    finally:
        for f in pending:
            f.cancel()


# ----------------------------------------------------------------------------- the folder


def _sha256(name_or_path: str, shipped: str) -> str:
    """The SHA-256 of a data file: the shipped ``shipped`` when ``name_or_path`` names it,
    else the file at ``name_or_path``."""
    if name_or_path in (shipped, f"{shipped}.toml"):
        data = resources.files("briq.data").joinpath(f"{shipped}.toml").read_bytes()
    else:
        data = Path(name_or_path).read_bytes()
    return hashlib.sha256(data).hexdigest()


def space_sha256(priors: cal.Priors) -> str:
    """The SHA-256 of what a run samples: each parameter's name, bounds and prior shape,
    and the statistics used (not the defaults, the simulator's, nor the sources' text)."""
    space = [[p.name, p.low, p.high, p.shape] for p in priors.params]
    text = json.dumps({"params": space, "statistics": list(priors.statistics)})
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def manifest(plan: Plan, priors: str = "calibration_priors") -> dict[str, Any]:
    """What a folder's run is: checked field by field when a call goes on with it."""
    return {
        "format": FORMAT,
        "plan": asdict(plan),
        "briq": __version__,
        "priors": priors,
        "space_sha256": space_sha256(cal.load_priors(priors)),
        "heldin_sha256": _sha256("heldin", "heldin"),
        "scale_floors": dict(cal.SCALE_FLOORS),
    }


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _differences(old: Any, new: Any, at: str) -> list[str]:
    if isinstance(old, dict) and isinstance(new, dict):
        return [d for k in sorted(set(old) | set(new))
                for d in _differences(old.get(k), new.get(k), f"{at}.{k}" if at else k)]  # fmt: skip
    return [] if old == new else [f"{at}: the folder's run has {old!r}, this call {new!r}"]


def _check_manifest(folder: Path, want: dict[str, Any]) -> None:
    path = folder / "manifest.json"
    if not path.exists():
        if any((folder / n).exists() for n in ("pilot.jsonl", "abc.db", "posterior.json")):
            raise CalibrationRunError(f"{folder}: holds a calibration's files but no manifest.json")
        _write_atomic(path, json.dumps(want, indent=1) + "\n")
        return
    try:
        have = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise CalibrationRunError(f"{path}: unreadable ({exc})") from None
    diff = _differences(have, want, "")
    if diff:
        raise CalibrationRunError(
            f"{folder} holds another calibration ({'; '.join(diff)}): give another folder, "
            "or the same options as the run that made it"
        )


def _read_pilot(path: Path, points: Sequence[Mapping[str, float]]) -> dict[int, dict[str, float]]:
    """The pilot journal's finished evaluations, by index; a cut-off or foreign line is dropped."""
    done: dict[int, dict[str, float]] = {}
    if not path.exists():
        return done
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            rec = json.loads(line)
            i = rec["i"]
            if rec["values"] == dict(points[i]):
                done[i] = {
                    k: (math.nan if v is None else float(v)) for k, v in rec["statistics"].items()
                }
        except (ValueError, KeyError, TypeError, IndexError):
            continue
    return done


def _pilot_points(priors: cal.Priors, plan: Plan) -> list[dict[str, float]]:
    rng = np.random.default_rng(np.random.SeedSequence(plan.seed, spawn_key=(1,)))
    return [cal.draw_prior(priors, rng) for _ in range(plan.pilot)]


def run_pilot(
    folder: Path, priors: cal.Priors, plan: Plan, executor: Executor | None, width: int,
    tick: Callable[[Progress], None] | None = None,
) -> list[dict[str, float]]:  # fmt: skip
    """The pilot's statistics, in draw order: those in ``pilot.jsonl`` kept, the rest run
    and appended as each finishes."""
    points = _pilot_points(priors, plan)
    path = folder / "pilot.jsonl"
    done = _read_pilot(path, points)
    todo = [i for i in range(plan.pilot) if i not in done]
    text = "".join(
        json.dumps({"i": i, "values": points[i], "statistics": _none(done[i])}) + "\n"
        for i in sorted(done)
    )
    _write_atomic(path, text)  # the journal holds exactly the kept lines
    with open(path, "a", encoding="utf-8") as journal:
        results = _map_ordered(executor, width, evaluate, [(points[i], plan) for i in todo])
        for k, (i, stats) in enumerate(zip(todo, results, strict=False)):
            done[i] = stats
            journal.write(
                json.dumps({"i": i, "values": points[i], "statistics": _none(stats)}) + "\n"
            )
            journal.flush()
            if tick is not None:
                tick(Progress("pilot", len(done), plan.pilot, k + 1))
    return [done[i] for i in range(plan.pilot)]


# ----------------------------------------------------------------------------- the run


class _PilotMedian(pyabc.MedianEpsilon):  # type: ignore[misc]
    """The median tolerance, starting at the pilot's median distance; on every ``load``
    (each generation is one, see :func:`calibrate`) the weighted median of the last
    population's distances, as pyabc's update would give it."""

    def initialize(
        self, t: int, get_weighted_distances: Callable[[], Any], *a: Any, **k: Any
    ) -> None:
        if t == 0:
            self._look_up = {0: self._initial_epsilon}
        else:
            self._update(t, get_weighted_distances())


class DefensiveTransition(pyabc.MultivariateNormalTransition):  # type: ignore[misc]
    """pyabc's Gaussian kernel mixture mixed with the prior: ``q = (1 − share) K + share π``.

    An ABC-SMC weight is ``π(θ) / q(θ)``. With 25 parameters and 100 particles, pyabc's
    kernel mixture alone is far denser near its centres than between them, and the
    weights collapse (measured at 98779c3 on the default plan: an effective sample size
    of 100, 6.8, 2.3 in generations 0, 1, 2), after which the next kernel, fitted to a
    few particles, is narrower still. Mixing in the prior (defensive importance
    sampling, Hesterberg 1995) bounds every weight by ``1 / share`` times the prior's
    density and keeps the proposal's support the prior's; any such ``q`` gives valid
    importance weights, and the share of prior draws is the price in acceptance.
    ``low`` and ``high`` are the prior's box in sampling coordinates
    (:func:`briq.calibration.coordinate`).
    """

    def __init__(
        self, low: Mapping[str, float], high: Mapping[str, float], share: float = 0.25
    ) -> None:
        super().__init__()
        self.low, self.high, self.share = dict(low), dict(high), float(share)
        self.volume = math.prod(self.high[k] - self.low[k] for k in self.low)

    def fit(self, X: pd.DataFrame, w: npt.NDArray[np.float64]) -> None:
        """The kernel's covariance is the particles' unweighted covariance times pyabc's
        Silverman factor for their number: a few heavy particles must not shrink it to
        nothing (with pyabc's weighted one, a population whose effective size is near 1
        gives a singular or NaN covariance and the run stops; measured on ``--quick``)."""
        x = X.to_numpy(dtype=float)
        n, d = x.shape
        cov = np.atleast_2d(np.cov(x, rowvar=False)) if n > 1 else np.zeros((d, d))
        width = np.array([self.high[k] - self.low[k] for k in X.columns])
        cov = cov + np.diag((1e-6 * width) ** 2)  # never singular, even for one particle
        self._X_arr = x
        self.cov = cov * self.bandwidth_selector(n, d) ** 2 * self.scaling
        self.normal = scipy_stats.multivariate_normal(cov=self.cov, allow_singular=True)
        self._range = np.arange(n)

    def rvs_single(self) -> Any:
        if np.random.uniform() < self.share:
            return pyabc.Parameter(
                {k: float(np.random.uniform(self.low[k], self.high[k])) for k in self.X.columns}
            )
        return super().rvs_single()

    def rvs(self, size: int | None = None) -> Any:
        if size is None:
            return self.rvs_single()
        return pd.DataFrame([dict(self.rvs_single()) for _ in range(size)])

    def pdf(self, x: Any) -> Any:
        kernel = super().pdf(x)
        if isinstance(x, pyabc.Parameter | pd.Series | dict):
            v = np.array([x[k] for k in self.X.columns], dtype=float)
        else:
            v = x[self.X.columns].to_numpy(dtype=float)
        lo = np.array([self.low[k] for k in self.X.columns])
        hi = np.array([self.high[k] for k in self.X.columns])
        inside = np.all((v >= lo) & (v <= hi), axis=-1)
        return (1.0 - self.share) * kernel + self.share * inside / self.volume


def _abc(
    priors: cal.Priors, plan: Plan, observed: Mapping[str, cal.Target],
    scales: Mapping[str, float], eps0: float, sampler: StaticSampler,
) -> Any:  # fmt: skip
    prior = pyabc.Distribution(**{
        p.name: pyabc.RV("uniform", cal.coordinate(p, p.low),
                         cal.coordinate(p, p.high) - cal.coordinate(p, p.low))
        for p in priors.params
    })  # fmt: skip
    model = functools.partial(_model, priors=priors, plan=plan)
    dist = functools.partial(
        _distance, observed=observed, scales=dict(scales), names=tuple(priors.statistics)
    )
    low = {p.name: cal.coordinate(p, p.low) for p in priors.params}
    high = {p.name: cal.coordinate(p, p.high) for p in priors.params}
    return pyabc.ABCSMC(model, prior, dist, population_size=plan.population, sampler=sampler,
                        transitions=DefensiveTransition(low, high),
                        eps=_PilotMedian(initial_epsilon=eps0))  # fmt: skip


def _generations(history: Any) -> list[Generation]:
    pops = history.get_all_populations()
    out = []
    for _, row in pops[pops["t"] >= 0].iterrows():
        t = int(row["t"])
        _, w = history.get_distribution(0, t)
        ess = float(1.0 / np.sum(np.asarray(w) ** 2))
        n = int(row["samples"])
        out.append(Generation(t, float(row["epsilon"]), n, int(row["particles"]) / n, ess))
    return out


def _stop_reason(gens: Sequence[Generation], plan: Plan) -> str | None:
    if not gens:
        return None
    sims = plan.pilot + sum(g.evaluations for g in gens)
    last = gens[-1]
    if len(gens) >= plan.generations:
        return f"{len(gens)} generations (plan.generations)"
    expected = plan.population / last.acceptance if last.acceptance > 0 else math.inf
    if sims + expected > plan.max_simulations:
        return (
            f"{sims} simulations; the next generation would pass plan.max_simulations "
            f"{plan.max_simulations} (about {expected:.0f} more at the last one's acceptance)"
        )
    if last.acceptance < plan.min_acceptance:
        return f"generation {last.t} accepted {last.acceptance:.3f} < plan.min_acceptance {plan.min_acceptance}"
    return None


def _particles(
    history: Any, priors: cal.Priors, t: int
) -> tuple[cal.Posterior, list[dict[str, float | None]]]:
    """Generation ``t``'s particles: the posterior (values and weights) and each one's own
    statistics, in one order."""
    particles = history.get_population(t=t).particles
    points = [cal.values_of(priors, {n: float(q.parameter[n]) for n in priors.names()})
              for q in particles]  # fmt: skip
    w = np.asarray([q.weight for q in particles], dtype=float)
    post = cal.Posterior(priors.names(), tuple(points), tuple(float(x) for x in w / w.sum()))
    return post, [_none({k: float(v) for k, v in q.sum_stat.items()}) for q in particles]


def _posterior_file(
    folder: Path, post: cal.Posterior, stats: Sequence[Mapping[str, float | None]],
    gens: Sequence[Generation], stopped: str | None, scales: Mapping[str, float], eps0: float,
    plan: Plan, pilot: Sequence[Mapping[str, float]], priors_source: str,
    point: tuple[dict[str, float], list[dict[str, Any]]] | None = None,
) -> None:  # fmt: skip
    """Write ``posterior.json``: the last generation's particles (:func:`_particles`), the
    run's figures, the pilot's statistics and, once the run stopped, the point estimate
    (:func:`choose_point`)."""
    t = gens[-1].t
    doc = {
        "format": FORMAT,
        "plan": asdict(plan),
        "priors": priors_source,
        "seed": plan.seed,
        "generation": t,
        "stopped": stopped,
        "simulations": plan.pilot + sum(g.evaluations for g in gens),
        "generations": [asdict(g) for g in gens],
        "scales": {k: (None if math.isinf(v) else v) for k, v in scales.items()},
        "epsilon0": eps0,
        **cal.posterior_to_dict(post),
        # each particle's own simulation: the posterior predictive of the held-in data
        "statistics": list(stats),
        # the pilot's: the prior predictive of the held-in data
        "pilot_statistics": [_none(s) for s in pilot],
    }
    if point is not None:
        doc["point"], doc["point_candidates"] = point
    _write_atomic(folder / "posterior.json", json.dumps(doc, indent=1, allow_nan=False) + "\n")


def _point_run(values: Mapping[str, float], plan: Plan) -> dict[str, float]:
    """``POINT_RUNS`` fresh runs of ``values`` pooled (seeds apart from the ABC's own)."""
    seed = (cal.particle_seed(values, plan.seed) + 1) % 2**128
    stats = cal.simulate(
        values, seed, runs=POINT_RUNS, episodes=plan.episodes,
        operator_episodes=plan.operator_episodes, probe_trials=plan.probe_trials,
    )  # fmt: skip
    return {k: (math.nan if v is None else float(v)) for k, v in stats.items()}


def choose_point(
    post: cal.Posterior, statistics: Sequence[Mapping[str, float | None]],
    observed: Mapping[str, cal.Target], scales: Mapping[str, float], names: Sequence[str],
    plan: Plan, executor: Executor | None = None, width: int = 1,
) -> tuple[dict[str, float], list[dict[str, Any]]]:  # fmt: skip
    """The posterior's point estimate: of the :data:`POINT_CANDIDATES` particles whose own
    simulation (``statistics[i]``) lies nearest the thesis, the one whose
    :data:`POINT_RUNS` fresh runs, pooled, lie nearest.

    Why not each parameter's weighted median: with 25 weakly identified parameters the
    medians combine into a point no particle is near; measured on the shipped run, the
    medians missed 7 of the 10 held-in bands of tests/unit/test_calibrated_defaults.py
    (the seconds per iteration at 6.5 against 8.97, no untrained success in 96
    episodes). A particle is a point the data accepted as a whole. The choice uses the
    held-in data only; its runs are seeded by the point, so it is a function of the seed.

    Returns:
        the chosen values, and each candidate's ``{"index", "distance", "fresh_distance"}``.
    """
    own = [cal.distance(dict(s), observed, scales, names) for s in statistics]
    order = sorted(range(len(own)), key=lambda i: (own[i], i))[: min(POINT_CANDIDATES, len(own))]
    runs = _map_ordered(executor, width, _point_run, [(post.points[i], plan) for i in order])
    fresh = [cal.distance(_none(r), observed, scales, names) for r in runs]
    best = min(zip(fresh, order, strict=True))[1]
    rows: list[dict[str, Any]] = [
        {"index": i, "distance": own[i], "fresh_distance": f}
        for i, f in zip(order, fresh, strict=True)
    ]
    return dict(post.points[best]), rows


@contextlib.contextmanager
def _quiet_pyabc() -> Iterator[None]:
    log = logging.getLogger("ABC")
    level = log.level
    log.setLevel(logging.WARNING)
    try:
        yield
    finally:
        log.setLevel(level)


def calibrate(
    folder: str | Path,
    plan: Plan = Plan(),
    *,
    priors: str = "calibration_priors",
    executor: Executor | None = None,
    width: int = 1,
    tick: Callable[[Progress], None] | None = None,
    on_generation: Callable[[Generation], None] | None = None,
) -> Result:
    """Run (or go on with) the calibration in ``folder``: the pilot, then ABC-SMC generations
    until the plan stops them (module docstring: the files, the seeding, the resume).

    ``priors``: the shipped ``calibration_priors`` or a file of that shape, validated
    before anything runs (:func:`briq.calibration.validate`: an unknown parameter,
    bounds that contradict one another, a statistic the simulator cannot produce, each
    named). ``executor`` runs ``width`` evaluations at once (None: here, one at a
    time); the result does not depend on either.

    Raises:
        CalibrationError: the plan or the priors are invalid (every problem named).
        CalibrationRunError: ``folder`` holds another run's files.
    """
    problems = plan.problems()
    space = cal.load_priors(priors)
    problems += cal.validate(space)
    if problems:
        raise cal.CalibrationError("; ".join(problems))
    observed = cal.observed_statistics(cal.load_heldin())
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    _check_manifest(folder, manifest(plan, priors))
    pilot = run_pilot(folder, space, plan, executor, width, tick)
    names = tuple(space.statistics)
    scales = {
        k: v
        for k, v in cal.robust_scales([_none(s) for s in pilot], cal.SCALE_FLOORS).items()
        if k in names
    }
    scales |= {k: math.inf for k in names if k not in scales}
    eps0 = float(np.median([cal.distance(_none(s), observed, scales, names) for s in pilot]))
    db = folder / "abc.db"
    url = f"sqlite:///{db}"
    sampler = StaticSampler(plan.seed, executor, width, tick)
    with _quiet_pyabc():
        gens: list[Generation] = []
        if db.exists():
            history = pyabc.History(url)
            if history.n_populations == 0 or history.max_t < 0:
                db.unlink()  # made, but no generation finished: nothing of it is kept
            else:
                gens = _generations(history)
        stopped = _stop_reason(gens, plan)
        while stopped is None:
            abc = _abc(space, plan, observed, scales, eps0, sampler)
            if not gens:
                abc.new(url, {k: observed[k].value for k in names},
                        meta_info={"briq": __version__, "seed": str(plan.seed)})  # fmt: skip
            else:
                abc.load(url, 1)
            history = abc.run(max_nr_populations=1)
            gens = _generations(history)
            stopped = _stop_reason(gens, plan)
            if on_generation is not None:
                on_generation(gens[-1])
            if stopped is None:  # the last one is written below
                post, stats = _particles(history, space, gens[-1].t)
                _posterior_file(folder, post, stats, gens, stopped, scales, eps0, plan, pilot,
                                priors)  # fmt: skip
        post, stats = _particles(pyabc.History(url), space, gens[-1].t)
        # written before the point is chosen too (its fresh runs take minutes): a run cut
        # off then still has its last generation on file, and goes on to the point
        _posterior_file(folder, post, stats, gens, stopped, scales, eps0, plan, pilot, priors)
        point = choose_point(post, stats, observed, scales, names, plan, executor, width)
        _posterior_file(folder, post, stats, gens, stopped, scales, eps0, plan, pilot, priors,
                        point)  # fmt: skip
    return Result(post, tuple(gens), stopped, plan.pilot + sum(g.evaluations for g in gens),
                  scales, folder, point[0])  # fmt: skip
