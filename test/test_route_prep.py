"""Route preparation on real-world input: sampling invariance, junction clusters, the exact
deviation bound, pushbacks at the ends, grids that resolve every curvature feature."""

import numpy as np
import pytest
from conftest import SHARED
from hypothesis import given, settings
from hypothesis import strategies as st

from taxi_planner.errors import InputError
from taxi_planner.params import Params, Planner
from taxi_planner.plan import plan_route
from taxi_planner.route.geometry import (
    MIN_BREAK_GAP,
    MIN_CLOTHOID_INTERVALS,
    ProfilePath,
    SmoothPath,
)
from taxi_planner.route.load import RouteInput, load_route
from taxi_planner.route.prepare import PUSHBACK_MAX, prepare_route, split_pushbacks
from taxi_planner.route.schedule import StartState
from taxi_planner.route.smoothing import smooth_polyline

SQUARE_S = np.array([[0.0, 0.0], [400.0, 0.0], [400.0, 300.0], [700.0, 300.0]])  # 1 km, 2 x 90


def sampled(vertices: np.ndarray, step: float | None, noise: float = 0.0):
    """The polyline through the vertices, every segment sampled every `step` m (its ends
    included), with Gaussian noise of `noise` m on the added samples (seeded)."""
    if step is None:
        return vertices[:, 0].copy(), vertices[:, 1].copy()
    out = [vertices[:1]]
    for a, b in zip(vertices[:-1], vertices[1:]):
        n = max(int(np.ceil(np.linalg.norm(b - a) / step)), 1)
        out.append(a + np.linspace(0, 1, n + 1)[1:, None] * (b - a))
    pts = np.concatenate(out)
    if noise:
        inner = ~np.any(np.all(np.isclose(pts[:, None, :], vertices[None]), axis=2), axis=1)
        pts[inner] += np.random.default_rng(7).normal(0, noise, (inner.sum(), 2))
    return pts[:, 0], pts[:, 1]


def brute_distance(px, py, vx, vy):
    """Distance from points to a polyline, by brute force (oracle for the smoother's own)."""
    ax, ay, dx, dy = vx[:-1], vy[:-1], np.diff(vx), np.diff(vy)
    out = np.empty(len(px))
    for i in range(0, len(px), 500):
        qx, qy = np.asarray(px[i:i + 500])[:, None], np.asarray(py[i:i + 500])[:, None]
        t = np.clip(((qx - ax) * dx + (qy - ay) * dy) / (dx * dx + dy * dy), 0, 1)
        out[i:i + 500] = np.hypot(ax + t * dx - qx, ay + t * dy - qy).min(axis=1)
    return out


def assert_grid_resolves_curvature(prepared, planner: Planner):
    """Every curvature break is a node (or within MIN_BREAK_GAP of one, where two breaks
    nearly coincide); between nodes the curvature is linear (so no step spans a change of
    curvature); curved clothoids get MIN_CLOTHOID_INTERVALS or more."""
    grid, sm = prepared.grid, prepared.smoothed
    gap = np.abs(grid.s[None, :] - sm.breaks[:, None]).min(axis=1)
    assert gap.max() < MIN_BREAK_GAP
    node = gap < 1e-9
    # the exact curvature at every sample against the grid's linear interpolation, away
    # from the few breaks merged with a neighbour
    linear = np.interp(sm.s, grid.s, grid.curvature)
    near_merged = np.zeros(sm.s.size, dtype=bool)
    for b in sm.breaks[~node]:
        near_merged |= np.abs(sm.s - b) < 2 * MIN_BREAK_GAP + planner.ds_straight
    err = np.abs(linear - sm.curvature)[~near_merged]
    assert err.max(initial=0.0) < 1e-9 + 1e-6 * np.abs(sm.curvature).max()
    for (a, b, _), (_, _, _, radius) in zip(sm.spans, sm.corners):
        inside = (grid.s > a) & (grid.s < b)
        assert np.abs(grid.curvature[inside]).max(initial=0.0) <= (1 + 1e-9) / radius
    curved = np.abs(grid.curvature) > 1 / planner.curve_radius
    kept, dropped = sm.breaks[node], sm.breaks[~node]
    at = np.searchsorted(grid.s, kept - 1e-9)
    for lo, hi, a, b in zip(at[:-1], at[1:], kept[:-1], kept[1:]):
        if ((dropped > a) & (dropped < b)).any():
            continue
        if np.ptp(grid.curvature[lo:hi + 1]) > 1e-12 and (curved[lo] or curved[hi]):
            assert hi - lo >= MIN_CLOTHOID_INTERVALS  # a curved clothoid


@pytest.fixture(scope="module")
def vertices_plan():
    return plan_route(RouteInput(*sampled(SQUARE_S, None), "vertices"), Params())


@pytest.mark.parametrize("step,noise", [(10.0, 0.0), (1.0, 0.0), (0.05, 0.0), (0.05, 0.002)])
def test_same_geometry_same_path_whatever_the_sampling(vertices_plan, step, noise):
    """Vertices only, or samples every 10 m, 1 m, 5 cm (a Nav2 path; also with 2 mm noise):
    fillet radii within 1 %, travel time within 0.5 %."""
    params = Params()
    base = vertices_plan
    route = RouteInput(*sampled(SQUARE_S, step, noise), f"every {step} m")
    prep = prepare_route(route, params.planner)
    ref = prepare_route(RouteInput(*sampled(SQUARE_S, None), "vertices"), params.planner)
    radii = [c.radius for c in prep.smoothed.corners]
    assert len(radii) == 2
    assert radii == pytest.approx([c.radius for c in ref.smoothed.corners], rel=0.01)
    assert min(radii) > 10.0  # a 90 degree corner within 5 m: about 15.7 m
    assert prep.smoothed.max_deviation <= params.planner.max_deviation
    plan = plan_route(route, params)
    assert plan.summary["travel_time_s"] == pytest.approx(base.summary["travel_time_s"],
                                                          rel=0.005)


def test_junction_cluster_is_one_corner_with_a_realistic_radius():
    """A 90 degree turn drawn through three junction nodes 3 m apart (OSM style)."""
    heading = np.deg2rad([0.0, 30.0, 60.0, 90.0])
    legs = [300.0, 3.0, 3.0, 300.0]
    x = np.concatenate([[0.0], np.cumsum(legs * np.cos(heading))])
    y = np.concatenate([[0.0], np.cumsum(legs * np.sin(heading))])
    out = smooth_polyline(x, y, min_radius=4.0, max_deviation=5.0)
    (first, last, turn, radius), = out.corners
    assert (first, last) == (1, 3) and turn == pytest.approx(90.0)
    assert radius > 15.0
    assert brute_distance(out.x, out.y, x, y).max() <= 5.0


def test_deviation_is_measured_against_every_input_point():
    """A polyline whose corner neighbourhood has a small notch the simplification drops: the
    path still keeps within the bound of every input point, and reports it."""
    x = np.array([0.0, 300.0, 300.2, 300.0, 300.0])
    y = np.array([0.0, 0.0, 10.0, 20.0, 300.0])
    out = smooth_polyline(x, y, min_radius=4.0, max_deviation=5.0)
    dist = brute_distance(out.x, out.y, x, y)
    assert dist.max() <= 5.0
    assert out.max_deviation == pytest.approx(dist.max(), abs=1e-9)


def test_corner_that_does_not_fit_names_pose_and_s():
    with pytest.raises(InputError, match=r"corner at pose 2 turns 90 deg at s = 250\.0 m.*"
                                         r"planner.min_turn_radius = 30 m"):
        smooth_polyline([0, 50, 250, 250], [0, 0, 0, 200], min_radius=30.0, max_deviation=5.0)


def stand_route(out_m: float, back_deg: float, taxi: np.ndarray):
    """A stand link of out_m metres, a reversal of back_deg, then the taxi polyline."""
    t = np.deg2rad(back_deg)  # the stand link's direction: +x turned by back_deg
    stand = np.array([[-out_m * np.cos(t), -out_m * np.sin(t)]])
    return np.concatenate([stand, taxi])


def stands_at_both_ends() -> np.ndarray:
    """Out of a stand (80 m, then a 170 deg reversal), 500 m and 400 m of taxi, and 50 m
    into a stand at the end (a reversal of 170 deg)."""
    pts = stand_route(80.0, 170.0, np.array([[0.0, 0.0], [500.0, 0.0], [500.0, 400.0]]))
    return np.concatenate([pts, [[500.0 + 50 * np.sin(np.deg2rad(10)),
                                  400.0 - 50 * np.cos(np.deg2rad(10))]]])


def test_pushback_at_the_start_and_end_is_left_out_and_reported():
    pts = stands_at_both_ends()
    route = RouteInput(pts[:, 0], pts[:, 1], "stand")
    prepared = prepare_route(route, Planner())
    assert prepared.pushback_left_out_m["start"] == pytest.approx(80.0)
    assert prepared.pushback_left_out_m["end"] == pytest.approx(50.0)
    assert prepared.grid.s[-1] == pytest.approx(900.0, abs=12.0)  # fillet shortcut only
    plan = plan_route(route, Params())
    assert plan.summary["pushback_left_out_m"] == prepared.pushback_left_out_m


@pytest.mark.parametrize("end", ["start", "end"])
def test_a_pushback_at_one_end_only_is_left_out(end):
    """A stand link of 80 m at the start (or, the route reversed, at the end): cut there and
    reported, the other end's 0 m; and a route without a pushback reports exactly 0 m."""
    taxi = np.array([[0.0, 0.0], [500.0, 0.0], [500.0, 400.0]])
    pts = stand_route(80.0, 170.0, taxi)
    if end == "end":
        pts = pts[::-1]
    prepared = prepare_route(RouteInput(pts[:, 0], pts[:, 1], "one end"), Planner())
    other = "end" if end == "start" else "start"
    assert prepared.pushback_left_out_m[end] == pytest.approx(80.0)
    assert prepared.pushback_left_out_m[other] == 0.0
    assert prepared.grid.s[-1] == pytest.approx(900.0, abs=12.0)
    plain = prepare_route(RouteInput(taxi[:, 0], taxi[:, 1], "no pushback"), Planner())
    assert plain.pushback_left_out_m == {"start": 0.0, "end": 0.0}


def test_stops_and_deadlines_on_the_taxi_survive_the_pushbacks_cut():
    """A stop and a deadline on the forward taxi (none on the pushback that is cut): kept at
    their vertices, now 80 m less along the route."""
    taxi = np.array([[0.0, 0.0], [500.0, 0.0], [500.0, 400.0], [900.0, 400.0]])
    pts = stand_route(80.0, 170.0, taxi)
    dwell = np.array([0.0, 0.0, 0.0, 30.0, 0.0])
    arrive = np.array([np.nan, np.nan, np.nan, np.nan, 400.0])
    route = RouteInput(pts[:, 0], pts[:, 1], "stand", dwell=dwell, arrive_by=arrive)
    grid = prepare_route(route, Planner()).grid
    stop = np.flatnonzero(grid.dwell)
    assert stop.size == 1 and grid.dwell[stop[0]] == 30.0
    assert grid.s[stop[0]] == pytest.approx(900.0, abs=15.0)  # the corner at (500, 400)
    assert np.flatnonzero(np.isfinite(grid.deadline)).tolist() == [grid.n_points - 1]
    assert grid.deadline[-1] == 400.0


def test_the_pushbacks_cut_keeps_every_per_vertex_array_of_the_taxi():
    """Pushbacks at both ends: the times, given limits, deadlines and stops of the taxi's
    vertices are kept, each at its vertex; the first pose counts from the route's own."""
    pts = stands_at_both_ends()
    n = len(pts)
    times, limit = np.arange(n) * 10.0 + 3.0, np.array([9.0, 6.0, 5.0, 4.0, 2.0])
    dwell, arrive = np.array([0.0, 0.0, 20.0, 0.0, 0.0]), np.array([np.nan, np.nan, 99.0,
                                                                     300.0, np.nan])
    route = RouteInput(pts[:, 0], pts[:, 1], "both", times=times, speed_limit=limit,
                       arrive_by=arrive, dwell=dwell, first_pose=4)
    cut, left_out = split_pushbacks(route, 0.5)
    assert left_out == {"start": pytest.approx(80.0), "end": pytest.approx(50.0)}
    assert cut.first_pose == 5
    np.testing.assert_array_equal(cut.x, pts[1:4, 0])
    np.testing.assert_array_equal(cut.y, pts[1:4, 1])
    for got, full in ((cut.times, times), (cut.speed_limit, limit), (cut.dwell, dwell),
                       (cut.arrive_by, arrive)):
        np.testing.assert_array_equal(got, full[1:4])


@pytest.mark.parametrize("key", ["dwell_s", "arrive_by"])
@pytest.mark.parametrize("pose", [0, 4])
def test_a_stop_or_deadline_on_a_pushback_that_is_cut_is_an_error(key, pose):
    """A stop or deadline on the stand link (either end) would be dropped with it: refused,
    naming the input pose and the key."""
    pts = stands_at_both_ends()
    values = np.zeros(5) if key == "dwell_s" else np.full(5, np.nan)
    values[2] = 20.0 if key == "dwell_s" else 300.0  # a given one on the taxi: kept
    values[pose] = 30.0
    field = "dwell" if key == "dwell_s" else "arrive_by"
    route = RouteInput(pts[:, 0], pts[:, 1], "cut", first_pose=2, **{field: values})
    with pytest.raises(InputError, match=rf"^cut: pose {pose + 2}: {key} on a pushback that "
                                         r"is left out of the plan$"):
        split_pushbacks(route, 0.5)


def test_a_start_state_with_a_schedule_and_given_limits():
    """Planned from s0 = 350 m with a stop behind it (at 300 m: passed, so it does not apply),
    a stop ahead, a deadline at the end and a given limit on the third leg: the grid starts
    at s0, has the one stop ahead, the deadline and the given limit."""
    x, y = np.array([0.0, 300.0, 300.0, 700.0, 700.0]), np.array([0.0, 0.0, 400, 400, 800])
    route = RouteInput(x, y, "scheduled", dwell=np.array([0.0, 20.0, 30.0, 0.0, 0.0]),
                       arrive_by=np.array([np.nan, np.nan, np.nan, np.nan, 500.0]),
                       speed_limit=np.array([np.nan, np.nan, 4.0, np.nan, np.nan]))
    grid = prepare_route(route, Planner(), start=StartState(s=350.0)).grid
    assert grid.s[0] == 350.0
    stop = np.flatnonzero(grid.dwell)
    assert stop.size == 1 and grid.dwell[stop[0]] == 30.0
    assert np.isfinite(grid.deadline).sum() == 1 and grid.deadline[-1] == 500.0
    third = (grid.s > 720.0) & (grid.s < 1050.0)  # the straight of the third leg
    assert third.any() and np.allclose(grid.speed_limit[third], 4.0)
    assert grid.speed_limit.max() == pytest.approx(Planner().speed_limit_straight)


def arc_samples(radius: float = 400.0, step: float = 5.0, turn_deg: float = 120.0):
    """Points every `step` m on a circular arc: each vertex turns step / radius rad (0.7 deg
    here), so they already sample a smooth path (prepare.already_smooth)."""
    phi = np.arange(0.0, np.deg2rad(turn_deg), step / radius)
    return radius * np.sin(phi), radius * (1.0 - np.cos(phi))


def test_the_spline_branch_keeps_the_schedule_the_limits_and_the_start():
    """Points that already sample a smooth path are splined (no fillets): the grid has the
    given limit, the stop ahead and the deadline, from the start state's s on."""
    x, y = arc_samples()
    n = x.size
    limit, dwell, arrive = np.full(n, np.nan), np.zeros(n), np.full(n, np.nan)
    limit[40:60] = 3.0  # 200-300 m along the arc
    dwell[100] = 25.0  # at 500 m
    arrive[-1] = 600.0
    route = RouteInput(x, y, "arc", speed_limit=limit, dwell=dwell, arrive_by=arrive)
    prepared = prepare_route(route, Planner(), start=StartState(s=120.0))
    assert isinstance(prepared.path, SmoothPath) and prepared.smoothed is None
    assert prepared.pushback_left_out_m == {"start": 0.0, "end": 0.0}
    grid = prepared.grid
    assert grid.s[0] == 120.0 and grid.s[-1] == pytest.approx(prepared.path.length)
    inside = (grid.s > 205.0) & (grid.s < 295.0)
    assert inside.any() and np.allclose(grid.speed_limit[inside], 3.0)
    assert grid.speed_limit[grid.s < 190.0].min() > 3.0
    stop = np.flatnonzero(grid.dwell)
    assert stop.size == 1 and grid.dwell[stop[0]] == 25.0
    assert grid.s[stop[0]] == pytest.approx(500.0, abs=1.0)  # the vertex, to a grid step
    assert np.flatnonzero(np.isfinite(grid.deadline)).tolist() == [grid.n_points - 1]
    assert grid.deadline[-1] == 600.0
    end_only = prepare_route(RouteInput(x, y, "arc"), Planner(), arrive_by=400.0).grid
    assert np.flatnonzero(np.isfinite(end_only.deadline)).tolist() == [end_only.n_points - 1]
    assert end_only.deadline[-1] == 400.0


def test_which_points_are_splined():
    """`spline` splines a polyline with corners too; points marked smooth (a recorded track)
    are splined even where they are too sparse for `auto` to see them as smooth; `auto`
    fillets the corners of a polyline."""
    corner = RouteInput(np.array([0.0, 300.0, 300.0]), np.array([0.0, 0.0, 300.0]), "corner")
    assert isinstance(prepare_route(corner, Planner(smoothing="spline")).path, SmoothPath)
    assert isinstance(prepare_route(corner, Planner()).path, ProfilePath)
    x, y = arc_samples(step=40.0)  # 40 m apart: more than prepare.SMOOTH_SEGMENT
    sparse = RouteInput(x, y, "sparse", smooth=True)
    assert isinstance(prepare_route(sparse, Planner()).path, SmoothPath)
    assert isinstance(prepare_route(RouteInput(x, y, "sparse"), Planner()).path, ProfilePath)


def test_jitter_at_the_start_is_not_a_pushback():
    """A 10 cm step back, 2.5 cm to the side, 10 m after the start: below the pushback
    search's simplification tolerance (smoothing.SIMPLIFY_SHARE of planner.max_deviation),
    so no pushback is cut and the whole route is planned."""
    route = RouteInput(np.array([0.0, 10.0, 9.9, 300.0, 300.0]),
                       np.array([0.0, 0.0, 0.025, 0.0, 300.0]), "jitter")
    prepared = prepare_route(route, Planner())
    assert prepared.pushback_left_out_m == {"start": 0.0, "end": 0.0}
    assert prepared.grid.s[-1] == pytest.approx(600.0, abs=12.0)


def test_schedule_and_spline_errors_name_the_route():
    """The schedule's and the spline's input errors name the route."""
    x, y = arc_samples()
    bad = np.zeros(x.size)
    bad[3] = -1.0
    with pytest.raises(InputError, match=r"^named: pose 3: dwell_s = -1\.0 s"):
        prepare_route(RouteInput(x, y, "named", dwell=bad), Planner())
    back = np.r_[x[:60], x[58::-1]], np.r_[y[:60], y[58::-1]]  # out 295 m and back
    hairpin = RouteInput(back[0], back[1], "hairpin", smooth=True)
    with pytest.raises(InputError, match=r"^hairpin: "):
        prepare_route(hairpin, Planner())


def test_a_pushback_before_points_that_are_splined_is_left_out_and_reported():
    """A stand link of 80 m, sampled as densely as the arc after it: left out and reported,
    and the rest splined."""
    x, y = arc_samples()
    link = np.linspace(80.0, 0.0, 17)[:-1]  # every 5 m, out of the stand along +x
    route = RouteInput(np.r_[link, x], np.r_[0.0 * link, y], "dense stand")
    prepared = prepare_route(route, Planner())
    assert isinstance(prepared.path, SmoothPath)
    assert prepared.pushback_left_out_m == {"start": pytest.approx(80.0), "end": 0.0}
    assert prepared.path.length == pytest.approx(835.0, abs=0.1)


def test_errors_of_filleted_routes_name_the_route_and_the_input_pose():
    """After a pushback is cut, a corner that does not fit is named by its input pose; and a
    start speed above the first leg's given limit names the route."""
    taxi = np.array([[0.0, 0.0], [50.0, 0.0], [250.0, 0.0], [250.0, 200.0]])
    pts = stand_route(80.0, 170.0, taxi)
    tight = Planner(min_turn_radius=30.0, max_deviation=5.0)
    with pytest.raises(InputError, match=r"^stand: corner at pose 3 turns 90 deg at s = "
                                         r"250\.0 m"):
        prepare_route(RouteInput(pts[:, 0], pts[:, 1], "stand"), tight)
    route = RouteInput(taxi[:, 0], taxi[:, 1], "slow", speed_limit=np.array([2.0, 2, 2, 2]))
    with pytest.raises(InputError, match=r"^slow: planner\.start_speed = 3\.0 m/s exceeds"):
        prepare_route(route, Planner(start_speed=3.0))


def test_a_stop_just_after_the_start_is_refused_not_dropped():
    """A stop 0.5 m after the route's first vertex falls on the plan's first node: an error
    that names it, not a stop silently treated as behind the aircraft."""
    route = RouteInput(np.array([0.0, 0.5, 300.0, 300.0]), np.array([0.0, 0.0, 0.0, 300.0]),
                       "near", dwell=np.array([0.0, 10.0, 0.0, 0.0]))
    with pytest.raises(InputError, match=r"near: the stop at s = 0\.0 m is at the start"):
        prepare_route(route, Planner())


def test_given_limits_of_the_first_and_last_vertex():
    """A vertex's limit applies from it to the next: the first vertex's on the first leg
    (not the second's), the last vertex's at the end point itself."""
    x, y = np.array([0.0, 400.0, 400.0]), np.array([0.0, 0.0, 400.0])
    p = Planner()
    route = RouteInput(x, y, "limits", speed_limit=np.array([6.0, 4.0, 3.0]))
    grid = prepare_route(route, p).grid
    first = (grid.s > 20.0) & (grid.s < 300.0)
    assert np.allclose(grid.speed_limit[first], 6.0)
    assert np.allclose(grid.speed_limit[(grid.s > 480.0) & (grid.s < grid.s[-1] - 20.0)], 4.0)
    assert grid.speed_limit[-1] == 3.0


def test_reversal_in_the_middle_stays_an_error():
    far = PUSHBACK_MAX + 100.0
    pts = np.array([[0.0, 0.0], [far, 0.0], [far - 300 * np.cos(0.1), 300 * np.sin(0.1)]])
    with pytest.raises(InputError, match=r"reversal at pose 1 \(s = 300\.0 m\)"):
        prepare_route(RouteInput(pts[:, 0], pts[:, 1], "mid"), Planner())


def test_short_fillet_between_opposite_corners_is_resolved():
    """The issue's spurious infeasibility: a short, wide fillet between two opposite corners
    must have grid nodes at its ends and its clothoid junctions."""
    x = np.array([0.0, 400.0, 420.0, 900.0])
    y = np.array([0.0, 0.0, 0.3, 0.3])
    planner = Planner()
    prepared = prepare_route(RouteInput(x, y, "jog"), planner)
    assert_grid_resolves_curvature(prepared, planner)


@st.composite
def taxiway_polylines(draw):
    """Corners of 0-120 deg, drawn through clusters of 1-3 nodes 2-6 m apart; segments of
    2-500 m between corners."""
    n = draw(st.integers(1, 6))
    heading, pts = 0.0, [np.zeros(2)]
    pts.append(pts[-1] + draw(st.floats(2, 500)) * np.array([1.0, 0.0]))
    for _ in range(n):
        turn = np.deg2rad(draw(st.floats(0, 120))) * draw(st.sampled_from([-1, 1]))
        nodes = draw(st.integers(1, 3))
        for k in range(nodes):
            heading += turn / nodes
            leg = draw(st.floats(2, 6)) if k < nodes - 1 else draw(st.floats(2, 500))
            pts.append(pts[-1] + leg * np.array([np.cos(heading), np.sin(heading)]))
    return np.array(pts)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(pts=taxiway_polylines())
def test_property_taxiway_polylines_prepare_within_the_bound(pts):
    planner = Planner(smoothing="fillet")
    x, y = pts[:, 0], pts[:, 1]
    try:
        prepared = prepare_route(RouteInput(x, y, "random"), planner)
    except InputError as exc:
        # only two close opposite corners too sharp for min_turn_radius may be refused,
        # never the deviation bound
        assert "min_turn_radius" in str(exc), str(exc)
        return
    sm = prepared.smoothed
    assert brute_distance(sm.x, sm.y, x, y).max() <= planner.max_deviation
    smallest = min((c.radius for c in sm.corners), default=np.inf)
    assert smallest >= planner.min_turn_radius * (1 - 1e-9)
    assert_grid_resolves_curvature(prepared, planner)


SHARED_ROUTES = sorted(p.relative_to(SHARED).as_posix() for d in ("routes", "routes_osm")
                       for p in (SHARED / d).glob("*.geojson"))


@pytest.mark.skipif(not SHARED_ROUTES, reason=f"shared data not available under {SHARED}")
@pytest.mark.parametrize("name", SHARED_ROUTES)
def test_every_real_route_prepares_within_the_bound(name):
    """All 96 real routes (FlightGear and OSM): no bound failure, no corner below the
    minimum radius, the deviation rechecked by brute force, the grid resolves curvature."""
    route = load_route(str(SHARED / name))
    planner = Planner()
    prepared = prepare_route(route, planner)
    sm = prepared.smoothed
    dist = brute_distance(sm.x, sm.y, route.x, route.y)
    assert dist.max() <= planner.max_deviation
    assert min(c.radius for c in sm.corners) >= planner.min_turn_radius
    assert_grid_resolves_curvature(prepared, planner)
