"""Geometry of the platform: angles and sectors, arenas and their area rules (Algorithms 1, 6)."""

from briq.geometry.angles import AngleError, direction_deg, sector8, sector_center_deg, wrap_angle
from briq.geometry.arena import (
    Arena,
    ArenaError,
    Transition,
    arena_from_dict,
    in_goal,
    is_restricted,
    load_arena,
    location_cell,
    next_area,
    subgoal,
    validate_arena,
)

__all__ = [
    "AngleError",
    "Arena",
    "ArenaError",
    "Transition",
    "arena_from_dict",
    "direction_deg",
    "in_goal",
    "is_restricted",
    "load_arena",
    "location_cell",
    "next_area",
    "sector8",
    "sector_center_deg",
    "subgoal",
    "validate_arena",
    "wrap_angle",
]
