"""What the camera sees: poses at one instant, and an observation that ends one action.

Every task reads these. :func:`check_observation` is the one place that decides
whether an observation can be used: finite numbers, positions on the platform,
time going forward (SPEC.md: positions in mm, angles in degrees). Its platform and
time rules, :func:`check_on_platform` and :func:`check_time`, also judge chapter 6's
observations (:func:`briq.protocol.ch6.handle_ch6`).
"""

from __future__ import annotations

from dataclasses import dataclass

from briq.codec import is_finite_number as is_finite_number  # re-exported

RESULTS = ("success", "failure", "aborted")
"""How an episode can end."""
MAX_ROBOTS = 8
"""Most robots around one insect, for a team and the simulator (chapter 5 uses two)."""


class ObservationError(ValueError):
    """An observation a learner cannot take; says which field and why."""


@dataclass(frozen=True, slots=True)
class Snapshot:
    """Poses at one instant: the insect (x, y, heading°) and the robot (x, y), mm.

    With several robots (chapter 5), ``robot`` is the first and ``others`` the rest,
    in the order of the observation's ``robots`` list; :attr:`robots` gives them all.
    """

    t: float
    insect: tuple[float, float, float]
    robot: tuple[float, float]
    others: tuple[tuple[float, float], ...] = ()

    @property
    def robots(self) -> tuple[tuple[float, float], ...]:
        """Every robot's (x, y), the first robot first."""
        return (self.robot, *self.others)


@dataclass(frozen=True, slots=True)
class Observation:
    """What the camera saw at time t, and optionally the poses when spraying began (t_s).

    ``robot_heading`` (degrees) is carried for controllers that use it; the
    chapter-4 learner does not. With several robots (chapter 5) ``robot`` and
    ``robot_heading`` are the first robot's, ``others`` and ``other_headings`` the
    rest's, in the order of the observation's ``robots`` list.
    """

    t: float
    insect: tuple[float, float, float]
    robot: tuple[float, float]
    spray_start: Snapshot | None = None
    robot_heading: float | None = None
    others: tuple[tuple[float, float], ...] = ()
    other_headings: tuple[float | None, ...] = ()

    @property
    def robots(self) -> tuple[tuple[float, float], ...]:
        """Every robot's (x, y), the first robot first."""
        return (self.robot, *self.others)

    def snapshot(self) -> Snapshot:
        return Snapshot(self.t, self.insect, self.robot, self.others)


_NAMES = ("t", "insect.x", "insect.y", "insect.heading", "robot.x", "robot.y")


def _check_numbers(prefix: str, values: tuple[object, ...]) -> None:
    for name, v in zip(_NAMES, values, strict=True):
        if not is_finite_number(v):
            raise ObservationError(f"{prefix}{name} must be a finite number, got {v!r}")


def check_on_platform(name: str, xy: tuple[float, float], size_mm: tuple[float, float]) -> None:
    """Raise :class:`ObservationError` unless the position ``name`` lies on the platform [0, w] × [0, h]."""
    (x, y), (w, h) = xy, size_mm
    if not (0.0 <= x <= w and 0.0 <= y <= h):
        raise ObservationError(
            f"{name} position ({x!r}, {y!r}) is outside the platform [0, {w!r}] x [0, {h!r}] mm"
        )


def check_time(t: float, last_t: float | None) -> None:
    """Raise :class:`ObservationError` if ``t`` goes back from ``last_t``, the previous
    observation's time in this episode (None at an episode's start: a new episode may
    start its clock anew)."""
    if last_t is not None and t < last_t:
        raise ObservationError(f"t went backwards: {t!r} after {last_t!r}")


def check_observation(obs: Observation, last_t: float | None, size_mm: tuple[float, float]) -> None:
    """Raise :class:`ObservationError` unless ``obs`` is usable after time ``last_t``.

    Every number (``robot_heading`` too, when given) must be a finite int or float;
    insect and robot positions (also at ``spray_start``) must lie on the platform
    [0, w] × [0, h]; t must not go
    backwards, and ``spray_start.t`` must lie between ``last_t`` and t.
    """
    s = obs.spray_start
    _check_numbers("", (obs.t, *obs.insect, *obs.robot))
    if s is not None:
        _check_numbers("spray_start.", (s.t, *s.insect, *s.robot))
    if s is not None and len(s.others) != len(obs.others):
        raise ObservationError(
            f"spray_start has {1 + len(s.others)} robot(s), the observation {1 + len(obs.others)}"
        )
    for prefix, snap in (("", obs), ("spray_start.", s)):
        for i, xy in enumerate(() if snap is None else snap.others, start=1):
            if not (isinstance(xy, tuple | list) and len(xy) == 2):
                raise ObservationError(f"{prefix}robots[{i}] must be an (x, y) pair, got {xy!r}")
            for name, v in zip(("x", "y"), xy, strict=True):
                if not is_finite_number(v):
                    raise ObservationError(
                        f"{prefix}robots[{i}].{name} must be a finite number, got {v!r}"
                    )
    if len(obs.other_headings) > len(obs.others):
        raise ObservationError(
            f"other_headings: {len(obs.other_headings)} heading(s) for {len(obs.others)} other robot(s)"
        )
    for i, hd in enumerate((obs.robot_heading, *obs.other_headings)):
        if hd is not None and not is_finite_number(hd):
            where = "robot.heading" if i == 0 else f"robots[{i}].heading"
            raise ObservationError(f"{where} must be a finite number or absent, got {hd!r}")
    points = [("insect", obs.insect), ("robot", obs.robot)]
    points += [(f"robots[{i}]", xy) for i, xy in enumerate(obs.others, start=1)]
    if s is not None:
        points += [("spray_start.insect", s.insect), ("spray_start.robot", s.robot)]
        points += [(f"spray_start.robots[{i}]", xy) for i, xy in enumerate(s.others, start=1)]
    for name, p in points:
        check_on_platform(name, (p[0], p[1]), size_mm)
    check_time(obs.t, last_t)
    if s is not None and not ((last_t is None or s.t >= last_t) and s.t <= obs.t):
        raise ObservationError(
            f"spray_start.t must lie between the previous observation ({last_t!r}) and t ({obs.t!r}), got {s.t!r}"
        )
