"""Chapter 6's geometry by hand: eq. 6.1-6.2 and its inverse, the contour heading, the trajectory goal."""

import math
import re

import numpy as np
import pytest

from briq.geometry.camera import CameraError, aim, insect_position, insect_xy
from briq.geometry.contour import ContourError, heading_from_contour
from briq.geometry.trajectory import TrajectoryError, as_polyline, distances, goal, nearest
from briq.sim.camera import CameraParams, render_contour

DIMS = {"r1": 30.0, "l": 40.0, "h1": 60.0}


def test_insect_position_by_hand():
    # θ1 = 90, θ2 = 30, θ3 = 60: r2 = 40 cos 60 = 20, h2 = 40 sin 60 = 34.641016,
    # r3 = (60 + 34.641016) / tan 30 = 163.923048, r2 + r3 = 183.923048;
    # pivot (100, 200 + 30) = (100, 230); direction 120: b = (100 - 91.961524, 230 + 159.282032).
    b = insect_position([100.0, 200.0], 90.0, 30.0, 60.0, **DIMS)
    assert b == pytest.approx([8.038476, 389.282032], abs=1e-6)


def test_insect_position_batched_broadcasts():
    robots = np.array([[0.0, 0.0], [100.0, 200.0], [5.0, 5.0]])
    el = np.array([45.0, 60.0, 10.0])
    b = insect_position(
        robots, np.array([0.0, 90.0, 180.0]), np.array([0.0, 30.0, 0.0]), el, **DIMS
    )
    assert b.shape == (3, 2)
    assert b[1] == pytest.approx([8.038476, 389.282032], abs=1e-6)
    # θ3 = 10, θ1 = 180: reach = 40 cos 10 + (60 + 40 sin 10) tan 10 = 39.392310 + 11.804373
    assert b[2] == pytest.approx([5.0 - 30.0 - 51.196683, 5.0], abs=1e-5)


@pytest.mark.parametrize(
    ("elevation", "why"),
    [
        (0.0, "tan(90° − θ3) is infinite"),
        (90.0, "tan(90° − θ3) is zero"),
        (95.0, "tan(90° − θ3) is negative"),
        (-1.0, "tan(90° − θ3) is negative"),
        (math.nan, "it is not a number"),
    ],
)
def test_insect_position_outside_domain(elevation, why):
    with pytest.raises(
        CameraError,
        match=re.escape(f"cam_elevation_deg must be in (0, 90), got {elevation!r}: {why}"),
    ):
        insect_position([0.0, 0.0], 0.0, 0.0, [30.0, elevation], **DIMS)


def test_insect_xy_by_hand_and_its_errors():
    assert insect_xy((100.0, 200.0), 90.0, 30.0, 60.0, **DIMS) == pytest.approx(
        (8.038476, 389.282032), abs=1e-6
    )
    with pytest.raises(
        CameraError,
        match=re.escape("cam_elevation_deg must be in (0, 90), got 90.0: tan(90° − θ3) is zero"),
    ):
        insect_xy((0.0, 0.0), 0.0, 0.0, 90.0, **DIMS)
    with pytest.raises(CameraError, match=re.escape("cam_azimuth_deg must be finite, got nan")):
        insect_xy((0.0, 0.0), 0.0, math.nan, 30.0, **DIMS)


def test_insect_position_bad_arguments():
    with pytest.raises(
        CameraError, match=re.escape("camera dimension l must be a finite number > 0, got 0.0")
    ):
        insect_position([0.0, 0.0], 0.0, 0.0, 30.0, r1=1.0, l=0.0, h1=1.0)
    with pytest.raises(CameraError, match=re.escape("robot_xy must have shape (..., 2), got (3,)")):
        insect_position([0.0, 0.0, 0.0], 0.0, 0.0, 30.0, **DIMS)
    with pytest.raises(CameraError, match=re.escape("robot_heading_deg must be finite, got inf")):
        insect_position([0.0, 0.0], math.inf, 0.0, 30.0, **DIMS)


def test_aim_by_hand_inverts_the_hand_case():
    az, el = aim((100.0, 200.0, 90.0), (8.038475772933722, 389.2820323027551), **DIMS)
    assert (az, el) == pytest.approx((30.0, 60.0), abs=1e-9)
    # straight behind the robot: azimuth 180 (never -180)
    az, _ = aim((0.0, 0.0, 0.0), (-300.0, 0.0), **DIMS)
    assert az == 180.0


def test_aim_refuses_a_point_under_the_pivot():
    with pytest.raises(
        CameraError,
        match=re.escape("is 10 mm from the camera's pivot, no farther than l = 40.0 mm"),
    ):
        aim((0.0, 0.0, 0.0), (40.0, 0.0), **DIMS)


# ----------------------------------------------------------------------------- contour


def beetle(rng, heading):
    """A synthetic silhouette: random body and jaw sizes, noisy, any start, shuffled order."""
    cam = CameraParams(
        body_half_length_mm=rng.uniform(18.0, 30.0),
        body_half_width_mm=rng.uniform(9.0, 16.0),
        jaw_mm=rng.uniform(10.0, 16.0),
        jaw_angle_deg=rng.uniform(10.0, 22.0),
        contour_points=int(rng.integers(48, 200)),
        contour_sd_mm=rng.uniform(0.2, 1.2),
    )
    pts = np.array(
        render_contour((rng.uniform(-500, 500), rng.uniform(-500, 500), heading), rng, cam)
    )
    rng.shuffle(pts)
    return pts


def test_heading_from_contour_on_synthetic_beetles():
    rng = np.random.default_rng(20150614)
    n, ok = 400, 0
    for _ in range(n):
        h = float(rng.uniform(0.0, 360.0))
        try:
            err = abs((heading_from_contour(beetle(rng, h)) - h + 180.0) % 360.0 - 180.0)
        except ContourError:  # refusing a contour counts as a miss
            continue
        ok += err <= 10.0
    assert ok / n >= 0.95


def test_heading_from_contour_does_not_depend_on_order_or_start():
    rng = np.random.default_rng(3)
    pts = beetle(rng, 123.0)
    a = heading_from_contour(pts)
    assert heading_from_contour(pts[::-1]) == pytest.approx(a, abs=1e-9)
    assert heading_from_contour(np.roll(pts, 7, axis=0)) == pytest.approx(a, abs=1e-9)


@pytest.mark.parametrize(
    ("points", "message"),
    [
        ([[0, 0]] * 7, "a contour needs at least 8 points, got 7"),
        (
            [[i, 2 * i] for i in range(10)],
            "degenerate contour: its points lie on one line or one point",
        ),
        ([[1, 1]] * 9, "degenerate contour: its points lie on one line or one point"),
        (
            [[math.cos(k * math.pi / 8), math.sin(k * math.pi / 8)] for k in range(16)],
            "the contour's farthest points have no common direction (no jaws stick out)",
        ),
        ([[0, 0]] * 8 + [[math.nan, 1]], "contour points must be finite, got a NaN or an infinity"),
        ([1, 2, 3], "points must have shape (n, 2), got (3,)"),
    ],
)
def test_heading_from_contour_errors(points, message):
    with pytest.raises(ContourError, match=re.escape(message)):
        heading_from_contour(points)


# ----------------------------------------------------------------------------- trajectory

SQUARE = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)]


def test_nearest_by_hand():
    n = nearest((50.0, -30.0), SQUARE)
    assert n == (50.0, 0.0, 30.0, 0, 50.0)
    n = nearest(
        (-10.0, 50.0), SQUARE
    )  # open: no left side; (0, 0) and (0, 100) tie, the first wins
    assert (n.x, n.y, n.segment, n.s) == (0.0, 0.0, 0, 0.0) and n.distance == pytest.approx(
        math.hypot(10, 50)
    )
    n = nearest((-10.0, 50.0), SQUARE, closed=True)  # closed: the segment 3 -> 0 is
    assert n == (0.0, 50.0, 10.0, 3, 350.0)


def test_goal_far_and_near_by_hand():
    g = goal((50.0, -30.0), SQUARE, 20.0)
    assert g == pytest.approx((50.0, -10.0, "far", 30.0, 50.0))
    # near: the insect 10 below the bottom side, m = 20: the circle meets y = 0 at x = 50 + sqrt(300)
    g = goal((50.0, -10.0), SQUARE, 20.0)
    assert (g.mode, g.x, g.y, g.s) == (
        "near",
        pytest.approx(50.0 + math.sqrt(300.0)),
        0.0,
        pytest.approx(50.0 + math.sqrt(300.0)),
    )
    # near the corner (100, 0): the forward crossing is on the next side, x = 100
    g = goal((95.0, 5.0), SQUARE, 20.0)
    assert (g.x, g.y) == pytest.approx((100.0, 5.0 + math.sqrt(375.0)))
    # open path ending inside the circle: toward the end point, on the circle
    g = goal((0.0, 95.0), SQUARE, 20.0)
    assert (g.x, g.y, g.mode) == pytest.approx((0.0, 75.0, "near")) or math.hypot(
        g.x, g.y - 95
    ) == pytest.approx(20.0)


def test_goal_closed_lap_comes_back_round():
    tri = [(0.0, 0.0), (10.0, 0.0), (5.0, 8.0)]
    with pytest.raises(
        TrajectoryError, match=re.escape("lies wholly within m = 50.0 of the insect")
    ):
        goal((5.0, 3.0), tri, 50.0, closed=True)


def test_distances_batched_matches_nearest():
    pts = np.array([[50.0, -30.0], [-10.0, 50.0], [30.0, 40.0]])
    want = [nearest(tuple(p), SQUARE, True).distance for p in pts]
    assert distances(pts, SQUARE, True) == pytest.approx(want)


@pytest.mark.parametrize(
    ("poly", "closed", "message"),
    [
        ([(0.0, 0.0)], False, "a trajectory must be at least 2 points of (x, y), got shape (1, 2)"),
        (
            [(0.0, 0.0), (0.0, 0.0), (1.0, 1.0)],
            False,
            "trajectory points 0 and 1 coincide at [0.0, 0.0]",
        ),
        (
            [(0.0, 0.0), (1.0, 1.0), (0.0, 0.0)],
            True,
            "trajectory points 2 and 0 coincide at [0.0, 0.0]",
        ),
        ([(0.0, 0.0), (math.inf, 1.0)], False, "trajectory points must be finite"),
    ],
)
def test_polyline_errors(poly, closed, message):
    with pytest.raises(TrajectoryError, match=re.escape(message)):
        as_polyline(poly, closed)


def test_goal_refuses_a_bad_radius():
    with pytest.raises(TrajectoryError, match=re.escape("m must be a positive number, got 0.0")):
        goal((0.0, 0.0), SQUARE, 0.0)
