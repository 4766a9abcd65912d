"""The robot's camera (eq. 6.1–6.2): where the insect is, from the camera's pan and tilt.

The camera sits on two servos, ``r1`` ahead of the robot's centre on its heading
θ1, on an arm of length ``l`` whose pivot is ``h1`` above the floor. Panned by the
azimuth θ2 (counter-clockwise from the robot's heading) and tilted by the
elevation θ3, it sees the floor point (eq. 6.1–6.2, as printed)::

    b = r + r1 (cos θ1, sin θ1) + (r2 + r3) (cos(θ1 + θ2), sin(θ1 + θ2))
    r2 = l cos θ3,  h2 = l sin θ3,  r3 = (h1 + h2) / tan(90° − θ3)

The domain is 0° < θ3 < 90°: at 90° the tangent is 0 (the camera looks at the
horizon), at 0° it is infinite, outside it is negative (the camera would look
behind itself or up). Raising θ3 looks farther: the ground distance from the pivot,
``r2 + r3``, grows strictly from ``l`` (θ3 → 0) to infinity (θ3 → 90°), so
:func:`aim` inverts it in closed form: ``D cos θ3 − h1 sin θ3 = l``.

The angles are taken less their whole turns (``math.fmod``, exact and the identity within
±360°), so that a heading and an azimuth of 1e308 are a direction like any other (#22).

The thesis prints no value of r1, l or h1; briq's reading is in ``briq/data/ch6.toml``
(:func:`briq.tasks.ch6.load_ch6_params`). Angles in degrees, lengths in mm.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from briq.arguments import point, real

FloatArray = npt.NDArray[np.float64]


class CameraError(ValueError):
    """A camera reading or an aim outside eq. 6.1–6.2's domain, or bad dimensions.

    ``param`` names the argument at fault (None: the dimensions) and ``problem`` says
    what is wrong with it, so that a caller can name its own field instead (the
    protocol names ``observation.camera.elevation``, not ``cam_elevation_deg``).
    """

    def __init__(self, problem: str, param: str | None = None) -> None:
        super().__init__(problem if param is None else f"{param} {problem}")
        self.param = param
        self.problem = problem


def _dimensions(r1: float, l: float, h1: float) -> None:  # noqa: E741 (the thesis' l)
    for name, v, positive in (("r1", r1, False), ("l", l, True), ("h1", h1, True)):
        v = real(f"camera dimension {name}", v, CameraError, finite=False)
        if not (math.isfinite(v) and (v > 0 if positive else v >= 0)):
            want = "> 0" if positive else ">= 0"
            raise CameraError(f"camera dimension {name} must be a finite number {want}, got {v!r}")


def _refuse_elevation(e0: float) -> None:
    """The CameraError for an elevation outside (0°, 90°), saying why."""
    why = (
        "tan(90° − θ3) is infinite (the camera looks straight down at its own pivot)"
        if e0 == 0.0
        else "tan(90° − θ3) is zero (the camera looks at the horizon)"
        if e0 == 90.0
        else "tan(90° − θ3) is negative (the camera looks above the horizon or behind)"
        if e0 > 90.0 or e0 < 0.0
        else "it is not a number"
    )
    raise CameraError(f"must be in (0, 90), got {e0!r}: {why}", "cam_elevation_deg")


def insect_xy(
    robot_xy: tuple[float, float],
    robot_heading_deg: float,
    cam_azimuth_deg: float,
    cam_elevation_deg: float,
    *,
    r1: float,
    l: float,  # noqa: E741 (the thesis' l)
    h1: float,
) -> tuple[float, float]:
    """One reading's floor position (eq. 6.1–6.2), in plain floats: the learner's scalar path.

    The same equation as :func:`insect_position` (a property test holds them equal),
    computed with :mod:`math`, so that ``briq step`` answers the same bytes on every
    numpy version; the same errors.

    >>> insect_xy((0.0, 0.0), 0.0, 0.0, 45.0, r1=10.0, l=20.0, h1=30.0)[0].__round__(6)
    68.284271
    """
    _dimensions(r1, l, h1)
    x, y = float(robot_xy[0]), float(robot_xy[1])
    t1, t2, t3 = float(robot_heading_deg), float(cam_azimuth_deg), float(cam_elevation_deg)
    for name, v in (
        ("robot_xy", x),
        ("robot_xy", y),
        ("robot_heading_deg", t1),
        ("cam_azimuth_deg", t2),
    ):
        if not math.isfinite(v):
            raise CameraError(f"must be finite, got {v!r}", name)
    if not 0.0 < t3 < 90.0:
        _refuse_elevation(t3)
    t1, t2 = math.fmod(t1, 360.0), math.fmod(t2, 360.0)  # exact; θ1 + θ2 cannot overflow (#22)
    e = math.radians(t3)
    reach = l * math.cos(e) + (h1 + l * math.sin(e)) / math.tan(math.radians(90.0 - t3))
    a1, a12 = math.radians(t1), math.radians(t1 + t2)
    return (
        x + r1 * math.cos(a1) + reach * math.cos(a12),
        y + r1 * math.sin(a1) + reach * math.sin(a12),
    )


def insect_position(
    robot_xy: npt.ArrayLike,
    robot_heading_deg: npt.ArrayLike,
    cam_azimuth_deg: npt.ArrayLike,
    cam_elevation_deg: npt.ArrayLike,
    *,
    r1: float,
    l: float,  # noqa: E741 (the thesis' l)
    h1: float,
) -> FloatArray:
    """The insect's floor position b (eq. 6.1–6.2), batched by numpy broadcasting.

    ``robot_xy`` has shape (..., 2); the angles broadcast against ``robot_xy[..., 0]``.
    Returns an array of shape (..., 2). An elevation outside (0°, 90°), where
    tan(90° − θ3) is infinite, zero or negative, is a :class:`CameraError` naming the
    first such value; so is any non-finite input.

    >>> insect_position([0.0, 0.0], 0.0, 0.0, 45.0, r1=10.0, l=20.0, h1=30.0).round(6).tolist()
    [68.284271, 0.0]
    """
    _dimensions(r1, l, h1)
    r = np.asarray(robot_xy, dtype=np.float64)
    if r.ndim == 0 or r.shape[-1] != 2:
        raise CameraError(f"robot_xy must have shape (..., 2), got {r.shape}")
    t1 = np.asarray(robot_heading_deg, dtype=np.float64)
    t2 = np.asarray(cam_azimuth_deg, dtype=np.float64)
    t3 = np.asarray(cam_elevation_deg, dtype=np.float64)
    for name, v in (("robot_xy", r), ("robot_heading_deg", t1), ("cam_azimuth_deg", t2)):
        if not np.isfinite(v).all():
            raise CameraError(f"must be finite, got {float(v[~np.isfinite(v)].flat[0])!r}", name)
    bad = ~((t3 > 0.0) & (t3 < 90.0))  # NaN is bad too
    if bad.any():
        _refuse_elevation(float(t3[bad].flat[0]))
    t1, t2 = np.fmod(t1, 360.0), np.fmod(t2, 360.0)  # exact, as in insect_xy
    e = np.radians(t3)
    r2 = l * np.cos(e)
    h2 = l * np.sin(e)
    r3 = (h1 + h2) / np.tan(np.radians(90.0 - t3))
    a1 = np.radians(t1)
    a12 = np.radians(t1 + t2)
    reach = r2 + r3
    bx = r[..., 0] + r1 * np.cos(a1) + reach * np.cos(a12)
    by = r[..., 1] + r1 * np.sin(a1) + reach * np.sin(a12)
    return np.stack(np.broadcast_arrays(bx, by), axis=-1)


def aim(
    robot_pose: tuple[float, float, float],
    insect_xy: tuple[float, float],
    *,
    r1: float,
    l: float,  # noqa: E741 (the thesis' l)
    h1: float,
) -> tuple[float, float]:
    """(azimuth, elevation) in degrees that make the camera see ``insect_xy``: eq. 6.1–6.2 inverted.

    The azimuth is in (−180, 180], counter-clockwise from the robot's heading; the
    elevation solves ``D cos θ3 − h1 sin θ3 = l`` for the ground distance D from the
    pivot: θ3 = arccos(l / √(D² + h1²)) − atan2(h1, D), in (0°, 90°) exactly when
    D > l. A point no farther than ``l`` from the pivot cannot be seen: a
    :class:`CameraError`.

    >>> az, el = aim((0.0, 0.0, 90.0), (0.0, 68.284271), r1=10.0, l=20.0, h1=30.0)
    >>> round(az, 6), round(el, 4)
    (0.0, 45.0)
    """
    _dimensions(r1, l, h1)
    x, y, h = point("robot_pose", robot_pose, CameraError, 3)
    bx, by = point("insect_xy", insect_xy, CameraError)
    a1 = math.radians(h)
    px, py = x + r1 * math.cos(a1), y + r1 * math.sin(a1)
    dx, dy = bx - px, by - py
    d = math.hypot(dx, dy)
    if not d > l:
        raise CameraError(
            f"the insect at ({bx!r}, {by!r}) is {d:.6g} mm from the camera's pivot, "
            f"no farther than l = {l!r} mm: no elevation in (0, 90) degrees sees it"
        )
    az = (math.degrees(math.atan2(dy, dx)) - h + 180.0) % 360.0 - 180.0
    az = 180.0 if az == -180.0 else az
    el = math.degrees(math.acos(l / math.hypot(d, h1)) - math.atan2(h1, d))
    return az, el
