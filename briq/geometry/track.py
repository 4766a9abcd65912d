"""Tracks: a platform with a trajectory to follow, chapter 6's arena (``briq/data/arenas/track_ch6.toml``).

A track is data, read like an arena through :func:`briq.data.load` (:data:`TRACKS`:
TOML, strictly); the camera world that plays on it is :mod:`briq.sim.ch6`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from briq.codec import is_finite_number
from briq.data import Kind, load
from briq.geometry.arena import Arena
from briq.geometry.trajectory import as_polyline


class TrackError(ValueError):
    """A track file or spec that cannot be used; says which field and why."""


@dataclass(frozen=True, slots=True)
class Track:
    """A platform with a trajectory to follow (``briq/data/arenas/track_ch6.toml`` is the example)."""

    name: str
    size_mm: tuple[float, float]
    points: tuple[tuple[float, float], ...]
    closed: bool
    insect_start: tuple[float, float, float]
    robot_start: tuple[float, float, float]
    start_jitter_mm: float = 0.0
    description: str = ""

    def arena(self) -> Arena:
        """The platform as an :class:`Arena` for the insect model: its edges, no cells to stop at."""
        w, h = self.size_mm
        edges = ((0.0, 0.0, w, 0.0), (w, 0.0, w, h), (w, h, 0.0, h), (0.0, h, 0.0, 0.0))
        return Arena(
            name=self.name, size_mm=self.size_mm, grid=(1, 1), walls=edges,
            restricted=frozenset(), goal=frozenset(), subgoals=(), transitions=(), start_area=1,
            insect_start=self.insect_start, robot_start=self.robot_start,
            description=self.description,
        )  # fmt: skip


_TRACK_KEYS = {"name", "description", "reconstruction", "size_mm", "closed", "points",
               "insect_start", "robot_start", "start_jitter_mm"}  # fmt: skip
SHIPPED_TRACKS = ("track_ch6",)


def _numbers(where: str, raw: Any, n: int, problems: list[str]) -> tuple[float, ...]:
    ok = isinstance(raw, list | tuple) and len(raw) == n
    if not ok or not all(is_finite_number(v) for v in raw):
        problems.append(f"{where}: expected {n} finite numbers, got {raw!r}")
        return (0.0,) * n
    return tuple(float(v) for v in raw)


def track_from_dict(d: Mapping[str, Any], source: str = "") -> Track:
    """Build and check a track from its dict form; every problem reported at once."""
    where = source or "track"
    if not isinstance(d, Mapping):
        raise TrackError(f"{where}: expected a table/object at the top")
    problems = [f"unknown field {k!r}" for k in d if k not in _TRACK_KEYS]
    problems += [f"missing field {k!r}" for k in ("name", "size_mm", "points", "insect_start",
                                                  "robot_start") if k not in d]  # fmt: skip
    if problems:
        raise TrackError(f"{where}: " + "; ".join(problems))
    w, h = _numbers("size_mm", d["size_mm"], 2, problems)
    raw = d["points"]
    pts = tuple(
        _numbers(f"points[{i}]", p, 2, problems)
        for i, p in enumerate(raw if isinstance(raw, list) else [])
    )
    closed = d.get("closed", False)
    if not isinstance(closed, bool):
        problems.append(f"closed: expected true or false, got {closed!r}")
        closed = False
    ins = _numbers("insect_start", d["insect_start"], 3, problems)
    rob = _numbers("robot_start", d["robot_start"], 3, problems)
    jitter = d.get("start_jitter_mm", 0.0)
    if not is_finite_number(jitter) or jitter < 0:
        problems.append(f"start_jitter_mm: expected a finite number >= 0, got {jitter!r}")
        jitter = 0.0
    if not problems:
        if not (w > 0 and h > 0):
            problems.append(f"size_mm must be positive, got {[w, h]}")
        try:
            as_polyline(pts, closed)
        except ValueError as exc:
            problems.append(f"points: {exc}")
        for name, q in (
            ("insect_start", ins),
            ("robot_start", rob),
            *((f"points[{i}]", p) for i, p in enumerate(pts)),
        ):
            if not (0 <= q[0] <= w and 0 <= q[1] <= h):
                problems.append(
                    f"{name}: ({q[0]!r}, {q[1]!r}) is outside the platform [0, {w!r}] x [0, {h!r}]"
                )
    if problems:
        raise TrackError(f"{where}: " + "; ".join(problems))
    return Track(str(d["name"]), (w, h), tuple((p[0], p[1]) for p in pts), closed,
                 (ins[0], ins[1], ins[2]), (rob[0], rob[1], rob[2]), float(jitter),
                 str(d.get("description", "")))  # fmt: skip


def _track_error(source: str, problem: str) -> TrackError:
    return TrackError(f"{source}: {problem}")


TRACKS: Kind[Track] = Kind(
    "track", "briq.data.arenas", SHIPPED_TRACKS, (".toml",), track_from_dict, _track_error
)
"""Tracks as shipped-or-file data (:func:`briq.data.load`): TOML, read strictly."""


def load_track(name_or_path: str | Path) -> Track:
    """A shipped track by name (:data:`SHIPPED_TRACKS`) or a ``.toml`` file."""
    return load(TRACKS, name_or_path)
