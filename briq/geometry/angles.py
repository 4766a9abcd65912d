"""Angles in degrees, counter-clockwise from +x, normalised to [0, 360) (SPEC.md conventions)."""

from __future__ import annotations

import math

from briq.codec import show


class AngleError(ValueError):
    """An angle or a direction that is not defined (NaN, ±inf, coincident points)."""


def wrap_angle(angle_deg: float) -> float:
    """The angle in [0, 360).

    >>> wrap_angle(-90.0), wrap_angle(360.0), wrap_angle(725.0)
    (270.0, 0.0, 5.0)
    """
    try:
        finite = math.isfinite(angle_deg)
    except (TypeError, OverflowError):
        finite = None
    if finite is None or type(angle_deg) is bool:
        raise AngleError(f"angle_deg must be a finite real number, got {show(angle_deg)}")
    if not finite:
        raise AngleError(f"angle_deg must be finite, got {angle_deg!r}")
    a = math.fmod(angle_deg, 360.0)
    if a < 0.0:
        a += 360.0
    return 0.0 if a >= 360.0 else a  # -1e-17 + 360 rounds to 360


def sector8(angle_deg: float) -> int:
    """The 45° sector 1…8 of an angle (thesis ch. 4, SPEC.md §3), right-closed.

    Sector 1 = (337.5°, 22.5°], sector k = (45k − 67.5°, 45k − 22.5°] for k = 2…8:
    exactly 22.5° is sector 1, 22.5° + ε is sector 2, 360° ≡ 0° is sector 1.

    >>> sector8(0.0), sector8(22.5), sector8(22.6), sector8(337.5), sector8(-90.0)
    (1, 1, 2, 8, 7)
    """
    a = wrap_angle(angle_deg)
    # (a - 22.5) / 45 in (k - 2, k - 1] means sector k; ceil maps the right end in.
    k = math.ceil((a - 22.5) / 45.0) + 1
    return 1 if k in (1, 9) else k


def sector_center_deg(sector: int) -> float:
    """The centre angle of sector 1…8: 0°, 45°, …, 315°."""
    if not (isinstance(sector, int) and not isinstance(sector, bool) and 1 <= sector <= 8):
        raise AngleError(f"sector must be an integer 1..8, got {sector!r}")
    return 45.0 * (sector - 1)


def direction_deg(from_xy: tuple[float, float], to_xy: tuple[float, float]) -> float:
    """Direction of the vector from ``from_xy`` to ``to_xy`` in [0, 360)."""
    try:
        dx, dy = to_xy[0] - from_xy[0], to_xy[1] - from_xy[1]
        dx, dy = float(dx), float(dy)
    except (TypeError, ValueError, IndexError, KeyError):
        raise AngleError(
            f"from_xy and to_xy must be (x, y) number pairs, got {show(from_xy)} and {show(to_xy)}"
        ) from None
    if dx == 0.0 and dy == 0.0:
        raise AngleError(f"direction from {from_xy!r} to the same point is undefined")
    return wrap_angle(math.degrees(math.atan2(dy, dx)))
