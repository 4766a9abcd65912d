"""Membership functions, eq. 2.7–2.9 as corrected in SPEC.md §1: tables x → μ."""

import math
import re

import numpy as np
import pytest

from briq import MembershipError, l_shoulder, r_shoulder, trapezoid, triangle

INF = math.inf

# The chapter-4 distance terms of SPEC.md §1: VB = L(-50,-25), BD = tri(-50,-25,0), ...
L_CASES = [  # u, a, b, expected
    (-INF, -50, -25, 1.0),
    (-100, -50, -25, 1.0),
    (-50, -50, -25, 1.0),  # u <= a: 1 (the printed eq. 2.7 would give 0 here)
    (-40, -50, -25, 0.6),
    (-30, -50, -25, 0.2),
    (-25, -50, -25, 0.0),
    (0, -50, -25, 0.0),
    (INF, -50, -25, 0.0),
    (3, 3, 3, 1.0),  # vertical edge: the left-limit value on the edge
    (3.0000001, 3, 3, 0.0),
]
R_CASES = [
    (-INF, 25, 50, 0.0),
    (25, 25, 50, 0.0),
    (30, 25, 50, 0.2),
    (40, 25, 50, 0.6),
    (50, 25, 50, 1.0),
    (1e9, 25, 50, 1.0),
    (INF, 25, 50, 1.0),
    (3, 3, 3, 0.0),
    (3.0000001, 3, 3, 1.0),
]
TRI_CASES = [
    (-INF, -25, 0, 25, 0.0),
    (-25, -25, 0, 25, 0.0),
    (-10, -25, 0, 25, 0.6),
    (0, -25, 0, 25, 1.0),
    (10, -25, 0, 25, 0.6),
    (25, -25, 0, 25, 0.0),
    (INF, -25, 0, 25, 0.0),
    (10, 0, 25, 50, 0.4),
    (0, 0, 0, 1, 0.0),  # rising edge vertical: left-limit 0 on the edge
    (0.25, 0, 0, 1, 0.75),
    (1, 0, 1, 1, 1.0),  # falling edge vertical: left-limit 1 on the edge
    (1.5, 0, 1, 1, 0.0),
]
TRAP_CASES = [
    (0, 0, 1, 2, 3, 0.0),
    (0.5, 0, 1, 2, 3, 0.5),
    (1, 0, 1, 2, 3, 1.0),
    (1.5, 0, 1, 2, 3, 1.0),
    (2, 0, 1, 2, 3, 1.0),
    (2.75, 0, 1, 2, 3, 0.25),
    (3, 0, 1, 2, 3, 0.0),
    (-INF, 0, 1, 2, 3, 0.0),
    (INF, 0, 1, 2, 3, 0.0),
]


@pytest.mark.parametrize(("u", "a", "b", "expected"), L_CASES)
def test_l_shoulder_table(u, a, b, expected):
    assert l_shoulder(u, a, b) == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize(("u", "a", "b", "expected"), R_CASES)
def test_r_shoulder_table(u, a, b, expected):
    assert r_shoulder(u, a, b) == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize(("u", "a", "b", "c", "expected"), TRI_CASES)
def test_triangle_table(u, a, b, c, expected):
    assert triangle(u, a, b, c) == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize(("u", "a", "b", "c", "d", "expected"), TRAP_CASES)
def test_trapezoid_table(u, a, b, c, d, expected):
    assert trapezoid(u, a, b, c, d) == pytest.approx(expected, abs=1e-15)


def test_float_in_float_out_and_array_in_array_out():
    assert type(triangle(1.0, 0, 1, 2)) is float
    assert type(l_shoulder(1, 0, 1)) is float
    arr = triangle(np.array([[0.0, 0.5], [1.0, 1.5]]), 0, 1, 2)
    assert isinstance(arr, np.ndarray)
    assert arr.shape == (2, 2)
    np.testing.assert_array_equal(arr, [[0.0, 0.5], [1.0, 0.5]])


def test_input_array_is_not_mutated():
    u = np.array([0.0, 0.5, 2.0])
    before = u.copy()
    trapezoid(u, 0, 1, 1.5, 2)
    np.testing.assert_array_equal(u, before)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: triangle(0.0, 2, 1, 3),
            "triangle: parameters must satisfy a <= b <= c, got a=2 > b=1",
        ),
        (
            lambda: triangle(0.0, 0, 3, 1),
            "triangle: parameters must satisfy a <= b <= c, got b=3 > c=1",
        ),
        (
            lambda: l_shoulder(0.0, 1, 0),
            "l_shoulder: parameters must satisfy a <= b, got a=1 > b=0",
        ),
        (
            lambda: r_shoulder(0.0, 1, 0),
            "r_shoulder: parameters must satisfy a <= b, got a=1 > b=0",
        ),
        (
            lambda: trapezoid(0.0, 0, 1, 3, 2),
            "trapezoid: parameters must satisfy a <= b <= c <= d, got c=3 > d=2",
        ),
        (lambda: triangle(0.0, 0, math.nan, 1), "triangle: parameter b must be finite, got nan"),
    ],
)
def test_parameters_out_of_order_are_named(call, message):
    with pytest.raises(MembershipError, match=re.escape(message)):
        call()


def test_nan_input_raises():
    with pytest.raises(MembershipError, match=re.escape("membership input u contains NaN")):
        triangle(np.array([0.0, math.nan]), 0, 1, 2)
    with pytest.raises(ValueError):
        l_shoulder(math.nan, 0, 1)
