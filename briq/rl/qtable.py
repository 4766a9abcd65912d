"""Tabular Q-learning (eq. 2.5, 5.1) and ε-greedy selection among allowed actions.

A Q-table is a read-only float64 array of shape (n_states, n_actions), its sizes
taken from a task's spaces (:mod:`briq.rl.spaces`); :func:`q_update` returns a new
table and leaves its argument unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from briq.arguments import instance, real
from briq.codec import show

FloatArray = npt.NDArray[np.float64]


class QLearningError(ValueError):
    """Bad Q-table indices, rates or schedules."""


def _rate(name: str, v: float) -> float:
    v = real(name, v, QLearningError, finite=False)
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
    """A new, read-only Q-table after one step (eq. 2.5): only Q(s, a) changes.

    Q(s, a) ← (1 − α) Q(s, a) + α (τ + Γ max_a' Q(s', a')); a terminal s' contributes 0.

    >>> q = q_update(np.zeros((2, 2)), 0, 1, 1.0, 1, alpha=0.5, gamma=0.9)
    >>> q.tolist()
    [[0.0, 0.5], [0.0, 0.0]]
    """
    if not isinstance(q, np.ndarray):
        raise QLearningError(f"q must be a 2-D numpy array (states x actions), got {show(q)}")
    if q.ndim != 2:
        raise QLearningError(f"q must be a 2-D table (states x actions), got shape {q.shape}")
    n_s, n_a = q.shape
    for name, v, n in (("s", s, n_s), ("s_next", s_next, n_s), ("a", a, n_a)):
        if not (isinstance(v, int | np.integer) and not isinstance(v, bool) and 0 <= v < n):
            raise QLearningError(f"{name} must be an integer in [0, {n}), got {v!r}")
    reward = real("reward", reward, QLearningError)
    alpha, gamma = _rate("alpha", alpha), _rate("gamma", gamma)
    future = 0.0 if terminal else max(q[s_next].tolist())
    out = q.copy()
    out[s, a] = bellman(float(q[s, a]), float(reward), future, alpha, gamma)
    out.setflags(write=False)
    return out


def zero_table(n_states: int, n_actions: int) -> FloatArray:
    """A fresh read-only Q-table: every action of every state a tie at 0."""
    for name, v in (("n_states", n_states), ("n_actions", n_actions)):
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
            raise QLearningError(f"{name} must be a positive integer, got {v!r}")
    try:
        q = np.zeros((n_states, n_actions))
    except (ValueError, MemoryError):
        raise QLearningError(
            f"n_states x n_actions = {show(n_states)} x {show(n_actions)} is too large a table"
        ) from None
    q.setflags(write=False)
    return q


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
    try:
        vals = np.asarray(q_row, dtype=np.float64).tolist()
    except (ValueError, TypeError, OverflowError):
        vals = None
    if not isinstance(vals, list) or not vals or isinstance(vals[0], list):
        raise QLearningError(f"q_row must be a non-empty 1-D array of numbers, got {show(q_row)}")
    if not math.isfinite(sum(vals)) and not all(map(math.isfinite, vals)):
        raise QLearningError(f"q_row must hold finite values, got {show(vals)}")
    eps = _rate("epsilon", epsilon)
    instance("rng", rng, np.random.Generator, QLearningError)
    n = len(vals)
    if allowed is None:
        acts = list(range(n))
    elif isinstance(allowed, str | bytes) or not hasattr(allowed, "__iter__"):
        raise QLearningError(f"allowed must be a sequence of action indices, got {show(allowed)}")
    else:
        acts = [_action(k) for k in allowed]
    if not acts:
        raise QLearningError("allowed is empty: no action can be chosen")
    if min(acts) < 0 or max(acts) >= n:
        raise QLearningError(f"allowed actions must lie in [0, {n}), got {sorted(set(acts))}")
    return _choose(vals, acts, eps, rng)


def _action(k: object) -> int:
    if isinstance(k, bool) or not isinstance(k, int | np.integer):
        raise QLearningError(f"allowed must hold integer action indices, got {show(k)}")
    return int(k)


def _choose(
    vals: Sequence[float], acts: Sequence[int], eps: float, rng: np.random.Generator
) -> tuple[int, bool]:
    """ε-greedy among ``acts`` on a plain list of values, arguments already checked.

    Uniform picks are floor(u · n) of one ``rng.random()`` draw: uniform up to 2**-53,
    at a quarter of the cost of ``rng.integers``.
    """
    if rng.random() < eps:
        return acts[min(int(rng.random() * len(acts)), len(acts) - 1)], True
    top = max(vals[k] for k in acts)
    best = [k for k in acts if vals[k] == top]
    if len(best) == 1:
        return best[0], False
    return best[min(int(rng.random() * len(best)), len(best) - 1)], False
