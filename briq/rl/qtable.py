"""Tabular Q-learning (eq. 2.5, 5.1) with ε-greedy selection and per-episode schedules."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


class QLearningError(ValueError):
    """Bad Q-table indices, rates or schedules."""


def _rate(name: str, v: float) -> float:
    if not (math.isfinite(v) and 0.0 <= v <= 1.0):
        raise QLearningError(f"{name} must be in [0, 1], got {v!r}")
    return float(v)


def q_update(
    q: FloatArray,
    s: int,
    a: int,
    reward: float,
    s_next: int,
    *,
    alpha: float,
    gamma: float,
    terminal: bool = False,
) -> FloatArray:
    """A new Q-table after one step (eq. 2.5): only Q(s, a) changes.

    Q(s, a) ← (1 − α) Q(s, a) + α (τ + Γ max_a' Q(s', a')); a terminal s' contributes 0.

    >>> q = q_update(np.zeros((2, 2)), 0, 1, 1.0, 1, alpha=0.5, gamma=0.9)
    >>> q.tolist()
    [[0.0, 0.5], [0.0, 0.0]]
    """
    if q.ndim != 2:
        raise QLearningError(f"q must be a 2-D table (states x actions), got shape {q.shape}")
    n_s, n_a = q.shape
    for name, v, n in (("s", s, n_s), ("s_next", s_next, n_s), ("a", a, n_a)):
        if not (isinstance(v, int | np.integer) and not isinstance(v, bool) and 0 <= v < n):
            raise QLearningError(f"{name} must be an integer in [0, {n}), got {v!r}")
    if not math.isfinite(reward):
        raise QLearningError(f"reward must be finite, got {reward!r}")
    alpha, gamma = _rate("alpha", alpha), _rate("gamma", gamma)
    future = 0.0 if terminal else max(q[s_next].tolist())
    out = q.copy()
    out[s, a] = bellman(float(q[s, a]), float(reward), future, alpha, gamma)
    return out


def bellman(old: float, reward: float, future: float, alpha: float, gamma: float) -> float:
    """The new Q(s, a) of eq. 2.5: (1 − α) old + α (τ + Γ future), future = max_a' Q(s', a')."""
    return (1.0 - alpha) * old + alpha * (reward + gamma * future)


def epsilon_greedy(
    q_row: npt.ArrayLike,
    epsilon: float,
    rng: np.random.Generator,
    allowed: Sequence[int] | None = None,
) -> tuple[int, bool]:
    """(action, explored): uniform among ``allowed`` with probability ε, else a best one.

    Ties among the best (an unvisited all-zero row is one big tie) are broken
    uniformly at random. Each call draws one ``rng.random()`` for the ε test and one
    more for a random pick (none when a single best action is taken). The comparison
    is the one of Algorithm 2 (explore when a uniform draw is below ε); Algorithm 4
    prints it the other way round, a typo (SPEC.md §2).
    """
    vals = np.asarray(q_row, dtype=np.float64).tolist()
    if not isinstance(vals, list) or not vals or isinstance(vals[0], list):
        raise QLearningError(f"q_row must be a non-empty 1-D array, got {q_row!r}")
    eps = _rate("epsilon", epsilon)
    n = len(vals)
    acts = list(range(n)) if allowed is None else [int(k) for k in allowed]
    if not acts:
        raise QLearningError("allowed is empty: no action can be chosen")
    if min(acts) < 0 or max(acts) >= n:
        raise QLearningError(f"allowed actions must lie in [0, {n}), got {sorted(set(acts))}")
    return choose(vals, acts, eps, rng)


def choose(
    vals: Sequence[float], acts: list[int] | None, eps: float, rng: np.random.Generator
) -> tuple[int, bool]:
    """ε-greedy on a plain list without argument checks (``acts`` None: every index).

    Uniform picks are floor(u · n) of one ``rng.random()`` draw: uniform up to 2**-53,
    at a quarter of the cost of ``rng.integers`` on the hot path.
    """
    if acts is None:
        if rng.random() < eps:
            return min(int(rng.random() * len(vals)), len(vals) - 1), True
        top = max(vals)
        best = [k for k, v in enumerate(vals) if v == top]
    else:
        if rng.random() < eps:
            return acts[min(int(rng.random() * len(acts)), len(acts) - 1)], True
        top = max(vals[k] for k in acts)
        best = [k for k in acts if vals[k] == top]
    if len(best) == 1:
        return best[0], False
    return best[min(int(rng.random() * len(best)), len(best) - 1)], False


@dataclass(frozen=True, slots=True)
class Schedule:
    """A per-episode parameter: v_ep = max(start − Δ·ep, floor) (eq. 4.9, 4.10, 5.24, 5.25).

    ``delta = 0`` is a constant. Episodes count from 0. Within 1e-12 of the floor
    counts as the floor, so that 0.95 − 40 × 0.0075 reaches 0.65 after the
    ⌈(start − floor)/Δ⌉ = 40 episodes it should.
    """

    start: float
    delta: float = 0.0
    floor: float = 0.0

    def __post_init__(self) -> None:
        for n in ("start", "delta", "floor"):
            v = getattr(self, n)
            if not (isinstance(v, int | float) and math.isfinite(v)):
                raise QLearningError(f"Schedule.{n} must be a finite number, got {v!r}")
        if self.delta < 0:
            raise QLearningError(f"Schedule.delta must be >= 0, got {self.delta!r}")
        if self.floor > self.start:
            raise QLearningError(
                f"Schedule.floor ({self.floor!r}) must not exceed start ({self.start!r})"
            )

    @classmethod
    def constant(cls, value: float) -> Schedule:
        return cls(value, 0.0, value)

    def value_at(self, episode: int) -> float:
        if type(episode) is not int or episode < 0:
            raise QLearningError(f"episode must be a non-negative integer, got {episode!r}")
        v = self.start - self.delta * episode
        return self.floor if v <= self.floor + 1e-12 * max(1.0, abs(self.floor)) else v

    def to_dict(self) -> dict[str, float]:
        return {"start": self.start, "delta": self.delta, "floor": self.floor}


@dataclass(frozen=True, slots=True)
class Schedules:
    """α, Γ and ε of one learner."""

    alpha: Schedule
    gamma: Schedule
    epsilon: Schedule


PRESETS: dict[str, Schedules] = {
    # Chapter 4 (eq. 4.9, 4.10): α and ε decay, Γ fixed.
    "ch4": Schedules(
        Schedule(0.95, 0.0075, 0.65), Schedule.constant(0.95), Schedule(0.25, 0.0085, 0.01)
    ),
    # Chapter 5 as printed (eq. 5.24, 5.25): Γ and ε decay, α fixed.
    "ch5": Schedules(
        Schedule.constant(0.85), Schedule(0.95, 0.008, 0.6), Schedule(0.3, 0.02, 0.03)
    ),
    # Chapter 6: α = 0.9, Γ = 0.85 at both levels; the thesis gives no ε schedule there,
    # so briq reuses chapter 5's (an assumption).
    "ch6": Schedules(Schedule.constant(0.9), Schedule.constant(0.85), Schedule(0.3, 0.02, 0.03)),
}
"""The thesis' schedules (SPEC.md §2)."""
