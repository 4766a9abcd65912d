"""Per-episode schedules of α, Γ and ε (eq. 4.9, 4.10, 5.24, 5.25) and the thesis' presets."""

from __future__ import annotations

import math
from dataclasses import dataclass

from briq.rl.qtable import QLearningError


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
