"""Corner smoothing: analytic fillets, properties of smoothed polylines, speed limits."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import fresnel

from taxi_planner.errors import InputError
from taxi_planner.params import Params
from taxi_planner.route.deviation import distance_to_polyline
from taxi_planner.route.load import RouteInput
from taxi_planner.route.prepare import corner_speed_limit, prepare_route
from taxi_planner.route.smoothing import (
    CLOTHOID_SHARE,
    DEVIATION_MARGIN,
    UnitFillet,
    _largest_within,
    smooth_polyline,
)


def fresnel_fillet(turn):
    """Tangent length and deviation per metre of R of a symmetric clothoid-arc-clothoid
    fillet, from Fresnel integrals (independent of the numerical construction)."""
    tau = CLOTHOID_SHARE * turn / 2  # each clothoid's turn
    lc = 2 * tau  # its length at R = 1
    a = np.sqrt(np.pi * lc)
    s, c = fresnel(lc / a)
    xc, yc = a * c, a * s
    shift = yc - (1 - np.cos(tau))
    tangent = xc - np.sin(tau) + (1 + shift) * np.tan(turn / 2)
    deviation = (1 - np.cos(turn / 2)) + shift  # apex to the legs
    return tangent, deviation


@pytest.mark.parametrize("deg", [30.0, 60.0, 90.0, 120.0])
def test_unit_fillet_matches_fresnel(deg):
    turn = np.deg2rad(deg)
    unit = UnitFillet.of(turn)
    tangent, _ = fresnel_fillet(turn)
    assert unit.tangent == pytest.approx(tangent, rel=1e-4)
    assert unit.psi[-1] == pytest.approx(turn, abs=1e-5)
    assert np.abs(unit.kappa).max() == pytest.approx(1.0)


def test_single_90_degree_corner():
    """Long legs: the deviation bound sets the radius, R = d_max / deviation-per-metre."""
    out = smooth_polyline([0, 200, 200], [0, 0, 200], min_radius=4.0, max_deviation=5.0)
    (_, _, turn, radius), = out.corners
    _, dev = fresnel_fillet(np.pi / 2)
    assert turn == pytest.approx(90.0)
    assert radius == pytest.approx(DEVIATION_MARGIN * 5.0 / dev, rel=5e-3)
    assert out.max_deviation == pytest.approx(5.0 * DEVIATION_MARGIN, rel=5e-3)
    assert np.abs(out.curvature).max() == pytest.approx(1 / radius, rel=1e-3)


def test_short_legs_set_the_radius():
    out = smooth_polyline([0, 30, 30, 60], [0, 0, 30, 30], min_radius=1.0, max_deviation=50)
    tangent, _ = fresnel_fillet(np.pi / 2)
    radii = [c.radius for c in out.corners]
    assert radii == pytest.approx([30 / (2 * tangent)] * 2, rel=1e-3)  # the middle leg shared


def test_too_sharp_for_the_minimum_radius_is_an_error():
    with pytest.raises(InputError, match=r"pose 1 turns 90 deg.*planner.min_turn_radius"):
        smooth_polyline([0, 200, 200], [0, 0, 200], min_radius=30.0, max_deviation=5.0)


def _counted(fn):
    probes = []

    def dev(r):
        probes.append((r, fn(r)))
        return fn(r)
    return dev, probes


KINK_EDGE = 60.0 + (-0.02 + np.sqrt(0.02**2 + 2 * (4.975 - 1.2))) / 1.0  # 0.5 x^2 + 0.02 x


@pytest.mark.parametrize("name, fn, edge, few", [
    ("linear (a corner against its legs)", lambda r: 0.0418 * r, 4.975 / 0.0418, 4),
    ("power law", lambda r: 1e-3 * r**1.7, (4.975 / 1e-3) ** (1 / 1.7), 6),
    ("a kink where the window ends", lambda r: 0.02 * r + 0.5 * max(r - 60.0, 0.0) ** 2,
     KINK_EDGE, 12),
    ("a step", lambda r: 0.01 * r + (4.0 if r > 150.0 else 0.0), 150.0, 24),
])
def test_largest_within_brackets_the_edge(name, fn, edge, few):
    """The contract of the radius search: the R returned is within the budget, a probed R
    within 1e-3 above it is not, so it is within 1e-3 below the true edge; and a corner
    against its straight legs takes a handful of evaluations (the bisection it replaces
    took about 35)."""
    budget, hi = 4.975, 1e5
    dev, probes = _counted(fn)
    r = _largest_within(dev, budget, hi, fn(hi))
    assert fn(r) <= budget
    assert edge * (1 - 1e-3) <= r <= edge, name
    above = [q for q, d in probes if d > budget and r < q <= r * (1 + 1e-3)]
    assert above, name
    assert len(probes) <= few, (name, len(probes))


def test_largest_within_returns_zero_when_nothing_fits():
    """A merged corner whose virtual vertex lies off the route: no R down to 1 mm fits."""
    dev, probes = _counted(lambda r: 10.0 + r)
    assert _largest_within(dev, 4.975, 1e5, 10.0 + 1e5) == 0.0
    assert min(q for q, _ in probes) == pytest.approx(1e-3)
    assert len(probes) <= 6


def test_largest_within_takes_the_first_edge_found_from_above_the_probes():
    """Not monotone (a merged corner: too far at small R, hugging the route in between):
    the search keeps to the bracket of its first probe within, so the answer is an edge
    of the feasible range, its upper one here."""
    fn = lambda r: 0.0 if 5.0 <= r <= 80.0 else 50.0  # noqa: E731
    r = _largest_within(fn, 4.975, 1e5, fn(1e5))
    assert r == pytest.approx(80.0, rel=1e-3) and r <= 80.0


polylines = st.lists(st.tuples(st.floats(20, 200), st.floats(-2.0, 2.0)), min_size=1,
                     max_size=8)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(legs=polylines)
def test_property_smoothed_path(legs):
    """Random polylines: heading and curvature continuous, deviation within the bound."""
    heading = np.cumsum([0.0] + [t for _, t in legs])
    length = np.array([200.0] + [s for s, _ in legs])
    x = np.concatenate([[0.0], np.cumsum(length * np.cos(heading))])
    y = np.concatenate([[0.0], np.cumsum(length * np.sin(heading))])
    try:
        out = smooth_polyline(x, y, min_radius=4.0, max_deviation=5.0)
    except InputError:
        return  # a reversal or a corner too sharp for the bounds: refused with a reason
    step = np.hypot(np.diff(out.x), np.diff(out.y))
    # heading changes by kappa ds (no jumps) wherever a fillet spans 4 samples or more; a
    # shorter one (a small turn squeezed by its neighbour) falls between samples
    dpsi = np.diff(out.heading)
    kmid = 0.5 * (out.curvature[1:] + out.curvature[:-1])
    mid = 0.5 * (out.s[1:] + out.s[:-1])
    short = np.zeros(mid.size, bool)
    for a, b, _ in out.spans:
        if b - a < 4 * step.max():
            short |= (mid > a - step.max()) & (mid < b + step.max())
    err = np.abs(dpsi - kmid * step) - 0.02 * np.abs(kmid * step)
    assert np.max(err[~short], initial=0.0) < 3e-3  # a kink of 0.2 deg would show
    assert np.max(np.abs(dpsi[short]), initial=0.0) <= np.deg2rad(45)
    # curvature continuous: it ramps no faster than the steepest clothoid, 1/(share |A| R^2)
    ramp = max((1 / (CLOTHOID_SHARE * np.deg2rad(abs(t)) * r * r) for _, _, t, r in out.corners),
               default=0.0)
    assert np.max(np.abs(np.diff(out.curvature)), initial=0.0) <= ramp * step.max() * 1.05 + 1e-9
    dist = distance_to_polyline(out.x, out.y, x, y)
    assert dist.max() <= 5.0 * 1.001 + 1e-3
    assert np.hypot(out.x[0] - x[0], out.y[0] - y[0]) < 0.5
    assert np.hypot(out.x[-1] - x[-1], out.y[-1] - y[-1]) < 0.5


def test_corner_speed_limits_and_given_limits():
    p = Params().planner
    assert corner_speed_limit(np.pi / 2, p) == pytest.approx(p.speed_limit_turn_90)
    assert corner_speed_limit(np.pi, p) == pytest.approx(p.speed_limit_turn_90)
    assert corner_speed_limit(0.0, p) == pytest.approx(p.speed_limit_straight)
    # below 90 deg, linear in the angle: a 30 deg turn a third of the way, 45 deg half-way
    for turn, share in ((np.pi / 6, 1 / 3), (-np.pi / 4, 0.5)):
        assert corner_speed_limit(turn, p) == pytest.approx(
            p.speed_limit_straight + share * (p.speed_limit_turn_90 - p.speed_limit_straight))
    route = RouteInput(np.array([0, 300, 300, 600.0]), np.array([0, 0, 300, 300.0]), "r",
                       speed_limit=np.array([np.nan, 4.0, np.nan, np.nan]))
    grid = prepare_route(route, p).grid
    on_second_leg = (grid.s > 320) & (grid.s < 420)  # a straight, given 4 m/s
    assert np.allclose(grid.speed_limit[on_second_leg], 4.0)
    assert grid.speed_limit.max() == pytest.approx(p.speed_limit_straight)
    assert grid.speed_limit[np.abs(grid.curvature) > 0.01].max() <= p.speed_limit_turn_90 + 1e-9


def test_largest_within_stops_at_its_evaluation_limit():
    """Out of evaluations before anything fits, the answer is 0 (nothing found within),
    not an error."""
    assert _largest_within(lambda r: 10.0 + r, 4.975, 1e5, 1e5 + 10.0, max_evaluations=1) == 0.0
