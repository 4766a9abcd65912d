"""Properties of briq.calibration's statistics and distance (#24's groundwork) that a wrong
implementation cannot pass: quantiles are observed values and monotone; the distance is 0
at the observation, bounded, unit-free and a root mean square of its parts; the robust
scale follows a shift and a scaling of the data; the maze's band only grows with its width."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from briq import calibration as cal
from briq.calibration import Target
from briq.geometry.maze import MazeGeometry, restricted_cells

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
values = st.lists(finite, min_size=1, max_size=40)
probs = st.sampled_from(cal.QUANTILES)


@given(values, probs, probs)
def test_quantile_is_a_value_and_monotone(v, q1, q2):
    a, b = cal.quantile(v, min(q1, q2)), cal.quantile(v, max(q1, q2))
    assert a in v and b in v
    assert a <= b
    # inverted_cdf: the smallest value whose empirical CDF reaches q
    s = sorted(v)
    k = max(1, math.ceil(min(q1, q2) * len(s) - 1e-12))
    assert a == s[k - 1]


names = st.lists(st.text("abcxyz", min_size=1, max_size=4), min_size=1, max_size=6, unique=True)


@st.composite
def problem(draw):
    ns = draw(names)
    kinds = {n: draw(st.sampled_from(cal.TARGET_KINDS)) for n in ns}
    obs = {n: Target(draw(finite), kinds[n]) for n in ns}
    scales = {n: draw(st.floats(1e-3, 1e3)) for n in ns}
    sim = {n: draw(st.one_of(st.none(), finite)) for n in ns}
    return obs, scales, sim


@given(problem())
def test_distance_is_zero_at_the_observation(p):
    obs, scales, _ = p
    assert cal.distance({n: t.value for n, t in obs.items()}, obs, scales) == 0.0


@given(problem())
def test_distance_is_bounded_and_the_rms_of_its_terms(p):
    obs, scales, sim = p
    d = cal.distance(sim, obs, scales)
    assert 0.0 <= d <= cal.MISSING_TERM + 1e-12
    terms = [cal.deviation(sim[n], obs[n], scales[n]) for n in obs]
    assert math.isclose(d * d * len(terms), sum(t * t for t in terms), rel_tol=1e-9, abs_tol=1e-12)


@given(problem(), st.floats(1e-3, 1e3))
def test_distance_is_unit_free(p, c):
    obs, scales, sim = p
    scaled_obs = {n: Target(t.value * c, t.kind) for n, t in obs.items()}
    scaled_sim = {n: None if v is None else v * c for n, v in sim.items()}
    scaled_scales = {n: s * c for n, s in scales.items()}
    assert math.isclose(
        cal.distance(scaled_sim, scaled_obs, scaled_scales),
        cal.distance(sim, obs, scales),
        rel_tol=1e-6,
        abs_tol=1e-9,
    )


@given(problem())
def test_one_sided_targets_never_punish_the_allowed_side(p):
    obs, scales, _ = p
    for n, t in obs.items():
        if t.kind == "at_least":
            assert cal.deviation(t.value + abs(scales[n]), t, scales[n]) == 0.0
        if t.kind == "at_most":
            assert cal.deviation(t.value - abs(scales[n]), t, scales[n]) == 0.0


@given(
    st.lists(st.integers(-1000, 1000), min_size=2, max_size=30),
    st.integers(-1000, 1000),
    st.floats(1e-2, 1e2),
)
def test_robust_scale_follows_shift_and_scaling(v, shift, c):
    # integers, so that a shift loses no digit: the spread moves with c and not with shift
    base = cal.robust_scales([{"s": float(x)} for x in v])["s"]
    moved = cal.robust_scales([{"s": c * x + shift} for x in v])["s"]
    if len(set(v)) == 1:
        assert math.isinf(base) and math.isinf(moved)
    else:
        assert 0.0 < base < math.inf
        assert math.isclose(moved, c * base, rel_tol=1e-6)


@given(st.floats(10.0, 130.0), st.floats(10.0, 130.0))
def test_a_wider_band_restricts_at_least_as_much(a, b):
    lo, hi = sorted((a, b))
    assert restricted_cells(MazeGeometry(band_mm=lo)) <= restricted_cells(MazeGeometry(band_mm=hi))


@given(
    st.lists(st.one_of(st.none(), st.floats(-1e3, 1e3)), min_size=0, max_size=30),
    st.floats(1e-3, 1e2),
)
def test_a_floor_raises_a_scale_to_it_and_no_further(v, floor):
    samples = [{"s": x} for x in v]
    bare = cal.robust_scales(samples).get("s")
    floored = cal.robust_scales(samples, {"s": floor}).get("s")
    if bare is None or math.isinf(bare):  # no sample names it, or it is constant: the floor
        assert floored == floor
    else:
        assert floored == max(bare, floor)
