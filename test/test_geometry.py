import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from taxi_planner.errors import InputError
from taxi_planner.params import Planner
from taxi_planner.route import geometry
from taxi_planner.route.geometry import (
    ProfilePath,
    SmoothPath,
    build_grid,
    check_boundary_speeds,
    clean_polyline,
    drop_close_nodes,
    grid_nodes,
    piece_nodes,
    segment_distance,
    simplify_polyline,
    with_nodes,
)
from taxi_planner.route.reference import ReferenceRoute


def circle(radius, angle, spacing=1.0, sign=1.0):
    n = max(int(radius * angle / spacing), 8)
    th = np.linspace(0, angle, n + 1)
    return radius * np.sin(th), sign * radius * (1 - np.cos(th))


@pytest.mark.parametrize("radius", [30.0, 250.0, 1000.0])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_circle_curvature(radius, sign):
    path = SmoothPath(*circle(radius, np.pi / 2, sign=sign))
    assert path.length == pytest.approx(radius * np.pi / 2, rel=1e-6)
    s = np.linspace(0.1 * path.length, 0.9 * path.length, 50)
    geo = path.sample(s)
    np.testing.assert_allclose(geo["curvature"], sign / radius, rtol=1e-4)
    np.testing.assert_allclose(geo["curvature_rate"], 0.0, atol=1e-6 / radius)
    np.testing.assert_allclose(geo["heading"], sign * s / radius, atol=1e-6)


def test_sparse_samples_of_a_circle():
    """Six points on a quarter circle of 200 m, 63 m apart: the quintic through them has the
    arc's length to 4e-6 (its own arc length: the table integrates |r'(u)| to 1e-9), and
    its curvature the circle's to 1 %. Its parameter (the chord) is 0.4 % off arc length
    here, so the curvature and its rate must be those of s, not of u: the derivatives in s
    of the heading and of the curvature (central differences, 0.08 m apart; errors 5e-9
    and 1e-12 of the formulas' values)."""
    th = np.linspace(0.0, np.pi / 2, 6)
    path = SmoothPath(200.0 * np.sin(th), 200.0 * (1 - np.cos(th)))
    assert path.length == pytest.approx(100.0 * np.pi, rel=2e-5)
    s = np.linspace(0.2, 0.8, 20) * path.length
    np.testing.assert_allclose(path.sample(s)["curvature"], 1 / 200.0, rtol=1e-2)
    # through the points, near the circle between them
    ends = path.sample(np.array([0.0, path.length]))
    np.testing.assert_allclose([ends["x"], ends["y"]], [[0.0, 200.0], [0.0, 200.0]], atol=1e-9)
    geo = path.sample(s)
    np.testing.assert_allclose(np.hypot(geo["x"], geo["y"] - 200.0), 200.0, atol=0.05)
    s = np.linspace(0.0, path.length, 4001)
    geo = path.sample(s)
    inner = slice(2, -2)
    np.testing.assert_allclose(geo["curvature"][inner], np.gradient(geo["heading"], s)[inner],
                               rtol=0, atol=1e-7)
    np.testing.assert_allclose(geo["curvature_rate"][inner],
                               np.gradient(geo["curvature"], s)[inner], rtol=0, atol=1e-9)


def test_the_table_is_the_path_sampled_at_its_arc_lengths():
    """SmoothPath.table reuses the first derivative its arc-length table was built from:
    the same geometry as sample at the table's s (a dense input: 4 table steps per point;
    the reference route's 1 m points, its first 200 m)."""
    x, y = ReferenceRoute().points()
    path = SmoothPath(x[:200], y[:200])
    table = path.table()
    assert table["s"].size - 1 == 4 * 200  # 4 per input point: more than 0.25 m apart
    again = path.sample(table["s"])
    for key, value in again.items():
        np.testing.assert_allclose(table[key], value, rtol=1e-12, atol=1e-12, err_msg=key)


def test_reference_clothoids_match_analytic_curvature():
    ref = ReferenceRoute()
    path = SmoothPath(*ref.points())
    assert path.length == pytest.approx(ref.length, rel=1e-6)
    s = np.linspace(0, ref.length, 4000)
    geo = path.sample(s)
    np.testing.assert_allclose(geo["curvature"], ref.curvature(s), atol=2e-5)
    # in the middle of the first clothoid, kappa' = (1/R) / L_c
    mid = ref.straights[0] + ref.clothoid / 2
    rate = path.sample(np.array([mid]))["curvature_rate"][0]
    assert rate == pytest.approx(1 / ref.radii[0] / ref.clothoid, rel=0.02)


def test_grid_spacing_and_speed_limit():
    ref = ReferenceRoute()
    planner = Planner()
    grid = build_grid(SmoothPath(*ref.points()), planner)
    ds = grid.ds
    assert grid.s[0] == 0 and grid.s[-1] == pytest.approx(ref.length, rel=1e-6)
    assert ds.max() <= planner.ds_straight + 1e-9 and ds.min() > 0
    curved = np.abs(grid.curvature[:-1]) > 1.0 / planner.curve_radius
    assert ds[curved].max() <= planner.ds_curve + 1e-9
    # eq. (34) vector: straight limit, and sqrt(a_lat / kappa) in turns
    assert grid.speed_limit.max() == pytest.approx(planner.speed_limit_straight)
    r_min = min(ref.radii)
    assert grid.speed_limit.min() == pytest.approx(
        min(planner.speed_limit_straight, np.sqrt(planner.lateral_acceleration_max * r_min)),
        rel=1e-3)


def test_grid_from_a_start_and_with_extra_nodes():
    """build_grid(start=...) starts at the start (even inside the first interval) and keeps
    the route's later nodes; extra nodes get a node of their own unless one is within
    MIN_BREAK_GAP (0.5 m), which takes its place."""
    path = SmoothPath(np.linspace(0, 1000, 11), np.zeros(11))
    planner = Planner()
    full = build_grid(path, planner)
    for s0 in (2.0, 250.0):
        grid = build_grid(path, planner, start=s0)
        assert grid.s[0] == s0
        np.testing.assert_array_equal(grid.s[1:], full.s[full.s >= s0 + 0.5])
    np.testing.assert_array_equal(build_grid(path, planner, start=0.0).s, full.s)
    # within MIN_BREAK_GAP of the end: the start and the end
    np.testing.assert_array_equal(build_grid(path, planner, start=full.s[-1] - 0.3).s,
                                  [full.s[-1] - 0.3, full.s[-1]])
    # in the first and the last interval, in between, snapped, and beyond the end
    new = [2.0, 123.4, full.s[-1] - 2.0]
    grid = build_grid(path, planner, extra_nodes=np.array(new + [full.s[10] + 0.3, 2000.0]))
    np.testing.assert_array_equal(grid.s, np.sort(np.concatenate([full.s, new])))


def test_profile_path_curvature_rate_per_piece():
    """ProfilePath: the curvature is linear between samples; its rate is the slope of the
    sample interval holding s, at an interior sample the mean of the two meeting there, at
    the ends the end interval's."""
    s = np.array([0.0, 10.0, 20.0, 30.0])
    kappa = np.array([0.0, 0.01, 0.01, 0.0])
    path = ProfilePath(s, s, np.zeros(4), np.zeros(4), kappa)
    q = np.array([0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0])
    geo = path.sample(q)
    np.testing.assert_allclose(geo["curvature_rate"],
                               [1e-3, 1e-3, 5e-4, 0.0, -5e-4, -1e-3, -1e-3], rtol=1e-12)
    np.testing.assert_allclose(geo["curvature"], [0, 0.005, 0.01, 0.01, 0.01, 0.005, 0])
    np.testing.assert_allclose(geo["x"], q)
    # the table (sim.tracking reads it): the samples themselves, with their geometry
    table = path.table()
    assert set(table) == {"s", "x", "y", "heading", "curvature", "curvature_rate"}
    np.testing.assert_array_equal(table["s"], s)
    np.testing.assert_array_equal(table["curvature"], kappa)
    np.testing.assert_allclose(table["curvature_rate"], [1e-3, 5e-4, -5e-4, -1e-3])
    # without breaks, build_grid splits the table's runs (grid_nodes): the straight first
    # sample interval whole, the curved 10-30 m at ds_curve
    planner = Planner(start_speed=0.5, end_speed=0.5)
    assert path.breaks is None
    np.testing.assert_allclose(build_grid(path, planner).s,
                               np.concatenate([[0.0], np.arange(10.0, 30.0, 2.0), [30.0]]))
    # with its curvature breaks, build_grid puts a node at each (piece_nodes)
    broken = ProfilePath(s, s, np.zeros(4), np.zeros(4), kappa, breaks=[0, 10, 20, 30])
    np.testing.assert_array_equal(broken.breaks, s)
    grid = build_grid(broken, planner)
    np.testing.assert_array_equal(grid.s, piece_nodes(s, kappa, planner))
    assert np.isin(s, grid.s).all() and grid.s.size == 16


def test_piece_nodes_split_each_piece_by_its_curvature():
    """piece_nodes: every break a node (one 0.3 m after another dropped), each piece split
    evenly at ds_curve (2 m) where it curves more than 1/curve_radius (2e-4 1/m) at either
    end, else at ds_straight (20 m); a curved clothoid at least MIN_CLOTHOID_INTERVALS (3)."""
    planner = Planner()
    k1, k2 = 1.5 / planner.curve_radius, 0.5 / planner.curve_radius
    # straight, clothoid up, arc, a 3 m arc, clothoid down, straight, gentle clothoid, gentle
    # arc: intervals 5, 15, 50, 2, 15, 7, 1, 5
    breaks = np.array([0.0, 100.0, 100.3, 130.0, 230.0, 233.0, 263.0, 400.0, 404.0, 500.0])
    kappa = np.array([0.0, 0.0, 0.01 * k1, k1, k1, k1, 0.0, 0.0, k2, k2])
    pieces = [(0, 100, 5), (100, 130, 15), (130, 230, 50), (230, 233, 2), (233, 263, 15),
              (263, 400, 7), (400, 404, 1), (404, 500, 5)]
    expected = np.concatenate([np.linspace(a, b, n + 1)[:-1] for a, b, n in pieces] + [[500.0]])
    np.testing.assert_allclose(piece_nodes(breaks, kappa, planner), expected, rtol=0, atol=1e-9)
    # a curved clothoid shorter than 3 ds_curve: three intervals
    short = piece_nodes(np.array([0.0, 2.0]), np.array([0.0, k1]), planner)
    np.testing.assert_allclose(short, [0.0, 2 / 3, 4 / 3, 2.0])
    # an arc of exactly 1/curve_radius does not curve "more than" it: ds_straight
    edge = piece_nodes(np.array([0.0, 100.0]), np.full(2, 1.0 / planner.curve_radius), planner)
    np.testing.assert_allclose(edge, [0.0, 20.0, 40.0, 60.0, 80.0, 100.0])


def test_grid_nodes_split_each_run_of_the_table():
    """grid_nodes: a run of curved (straight) table points, from its first point to the next
    run's first, is split evenly at ds_curve (ds_straight), one interval at least; the last
    run ends at the table's last point."""
    s = np.arange(401) * 0.25  # 0..100 m
    curved = ((s >= 40.0) & (s < 50.0)) | ((s >= 60.0) & (s < 70.0))
    expected = np.concatenate([[0.0, 20.0], np.arange(40.0, 50.0, 2.0), [50.0],
                               np.arange(60.0, 70.0, 2.0), [70.0, 85.0, 100.0]])
    np.testing.assert_allclose(grid_nodes(s, curved, 20.0, 2.0), expected, rtol=0, atol=1e-12)
    # a straight of exactly five ds_straight: five intervals of ds_straight
    np.testing.assert_allclose(grid_nodes(s, np.zeros(s.size, bool), 20.0, 2.0),
                               [0.0, 20.0, 40.0, 60.0, 80.0, 100.0], rtol=0, atol=1e-12)


def test_with_nodes_at_the_start_and_at_exactly_min_break_gap():
    """with_nodes: a start at the first node leaves the nodes as they are (a clothoid's
    close nodes too); after a later start a node exactly MIN_BREAK_GAP (0.5 m) on is kept;
    an extra node exactly 0.5 m from the nearest one gets its own node, one at an end node
    is that node."""
    close = np.array([0.0, 1 / 3, 2 / 3, 1.0, 5.0])
    np.testing.assert_array_equal(with_nodes(close, np.zeros(0), 0.0), close)
    s = np.array([0.0, 10.0, 20.0])
    np.testing.assert_array_equal(with_nodes(s, np.zeros(0), 9.5), [9.5, 10.0, 20.0])
    np.testing.assert_array_equal(with_nodes(s, np.array([20.0, 10.5, 0.0]), 0.0),
                                  [0.0, 10.0, 10.5, 20.0])


def test_drop_close_nodes_measures_from_the_last_kept_node_and_the_end():
    """An interior node is kept if it is at least MIN_BREAK_GAP (0.5 m) after the last kept
    one and before the end (exactly 0.5 m is enough); the ends are always kept."""
    s = np.array([0.0, 0.25, 0.625, 1.125, 2.0, 2.25, 4.75, 5.0, 5.25])
    np.testing.assert_array_equal(drop_close_nodes(s), [0.0, 0.625, 1.125, 2.0, 4.75, 5.25])
    np.testing.assert_array_equal(drop_close_nodes(np.array([0.0, 1.0, 1.75, 2.0])),
                                  [0.0, 1.0, 2.0])


@pytest.mark.parametrize("x,y,needle", [
    ([0.0], [0.0], "at least 2"),
    ([0, 1, np.nan], [0, 0, 0], "pose 2 is not finite"),
    ([0, np.inf], [0, 0], "pose 1"),
    ([5, 5, 5], [1, 1, 1], "identical"),
    ([0, 100, 0], [0, 1, 2], "reversal at pose 1"),
])
def test_bad_geometry_names_the_place(x, y, needle):
    with pytest.raises(InputError, match=needle):
        clean_polyline(x, y)


def test_errors_name_the_route():
    """The route's name (`where`, "route" by default) heads the input errors of the points
    and the boundary-speed errors of the grid, for both kinds of path."""
    bad = ([0.0, np.nan], [0.0, 0.0])
    back = ([0.0, 100.0, 0.0], [0.0, 1.0, 2.0])
    for make in (clean_polyline, SmoothPath):
        with pytest.raises(InputError, match=r"^route: needs at least 2"):
            make([0.0], [0.0])
        with pytest.raises(InputError, match=r"^taxi A: pose 1 is not finite"):
            make(*bad, "taxi A")
        with pytest.raises(InputError, match=r"^taxi A: reversal at pose 1"):
            make(*back, "taxi A")
    fast = Planner(start_speed=20.0)  # above the straight limit, 15.43 m/s
    line = (np.linspace(0.0, 100.0, 11), np.zeros(11))
    s = np.array([0.0, 50.0, 100.0])
    paths = {"route": ProfilePath(s, s, np.zeros(3), np.zeros(3), np.zeros(3)),
             "taxi A": SmoothPath(*line, "taxi A"),
             "taxi B": ProfilePath(s, s, np.zeros(3), np.zeros(3), np.zeros(3), "taxi B")}
    for name, path in paths.items():
        assert path.where == name
        with pytest.raises(InputError, match=f"^{name}: planner.start_speed = 20.0 m/s"):
            build_grid(path, fast)


def test_reversal_reports_s():
    with pytest.raises(InputError, match=r"s = 50\.0 m"):
        clean_polyline([0, 25, 50, 40], [0, 0, 0, 1])


@settings(max_examples=40, deadline=None, derandomize=True)
@given(radius=st.floats(20, 3000), angle=st.floats(0.3, 3.0), spacing=st.floats(0.5, 5))
def test_property_circle_curvature(radius, angle, spacing):
    path = SmoothPath(*circle(radius, angle, spacing))
    s = np.linspace(0.2, 0.8, 20) * path.length
    k = path.sample(s)["curvature"]
    np.testing.assert_allclose(k, 1 / radius, rtol=5e-3)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(pts=st.lists(st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)), min_size=2,
                    max_size=30))
def test_property_polyline_either_error_or_monotone_grid(pts):
    x, y = np.array(pts).T
    try:
        path = SmoothPath(x, y)
    except InputError:
        return
    assert np.isfinite(path.length) and path.length > 0
    grid = build_grid(path, Planner(start_speed=0.01, end_speed=0.01,
                                    lateral_acceleration_max=20.0))
    assert np.all(np.diff(grid.s) > 0)
    assert np.all(np.isfinite(grid.curvature)) and np.all(grid.speed_limit > 0)
    assert np.all(np.abs(np.diff(grid.heading)) < np.pi)


@pytest.mark.parametrize("deg,reversal", [(149.0, False), (151.0, True), (170.0, True)])
def test_reversal_threshold_is_150_degrees(deg, reversal):
    """A vertex turning back by more than 150 degrees is a hairpin (README, route input)."""
    th = np.deg2rad(180.0 - deg)
    x, y = [0.0, 100.0, 100.0 - 50 * np.cos(th)], [0.0, 0.0, 50 * np.sin(th)]
    if reversal:
        with pytest.raises(InputError, match=f"turns back by {deg:.0f} deg"):
            clean_polyline(x, y)
    else:
        assert len(clean_polyline(x, y)[0]) == 3


def test_segment_distance_against_a_dense_sampling():
    """Distance from points to segments of 0.3 m to 30 m (and one of zero length), points
    beside, before and beyond each: the exact distance, against the nearest of 4,001 samples
    of the segment (within their spacing)."""
    rng = np.random.default_rng(3)
    for length in (0.0, 0.3, 3.0, 30.0):
        ax, ay = rng.uniform(-5, 5, 2)
        phi = rng.uniform(0, 2 * np.pi)
        bx, by = ax + length * np.cos(phi), ay + length * np.sin(phi)
        px, py = rng.uniform(-40, 40, (2, 200))
        u = np.linspace(0.0, 1.0, 4001)
        brute = np.hypot(ax + u[:, None] * (bx - ax) - px, ay + u[:, None] * (by - ay) - py)
        got = segment_distance(px, py, ax, ay, bx, by)
        assert np.all(got <= brute.min(axis=0) + 1e-12)
        np.testing.assert_allclose(got, brute.min(axis=0), atol=length / 4000 + 1e-12)


def test_boundary_speeds_are_checked_at_the_first_and_last_node():
    """The start speed against the first node's limit, the end speed against the last's
    (a limit lower only there), each named: the start state's speed where one is given,
    planner.end_speed at the end either way."""
    s = np.linspace(0.0, 100.0, 11)
    limit = np.full(11, 10.0)
    limit[-1] = 2.0
    check_boundary_speeds(s, limit, Planner(start_speed=5.0, end_speed=2.0), "ok")
    for start_name in (None, "the start state's speed"):
        with pytest.raises(InputError, match=r"^end: planner\.end_speed = 3\.0 m/s exceeds "
                                             r"the speed limit 2\.00 m/s at s = 100\.0 m$"):
            check_boundary_speeds(s, limit, Planner(end_speed=3.0), "end", start_name)
    limit[0] = 1.0
    with pytest.raises(InputError, match=r"^start: the start state's speed = 5\.0 m/s exceeds "
                                         r"the speed limit 1\.00 m/s at s = 0\.0 m$"):
        check_boundary_speeds(s, limit, Planner(start_speed=5.0), "start",
                              "the start state's speed")


def test_a_reversal_is_named_with_its_turn():
    """The reversal's message quotes its own vertex's turn (170 deg), not the straight
    vertex's before it."""
    t = np.deg2rad(170.0)
    x = np.array([0.0, 100.0, 200.0, 200.0 + 100 * np.cos(t)])
    y = np.array([0.0, 0.0, 0.0, 100 * np.sin(t)])
    with pytest.raises(InputError, match=r"^back: reversal at pose 2 \(s = 200\.0 m\): the "
                                         r"route turns back by 170 deg$"):
        clean_polyline(x, y, "back")


def _douglas_peucker_reference(x, y, tol):
    """Douglas-Peucker written with numpy's segment distances, recursively: the oracle."""
    keep = {0, x.size - 1}

    def split(i, j):
        if j - i < 2:
            return
        d = segment_distance(x[i + 1:j], y[i + 1:j], x[i], y[i], x[j], y[j])
        k = i + 1 + int(np.argmax(d))
        if d[k - i - 1] > tol:
            keep.add(k)
            split(i, k)
            split(k, j)

    split(0, x.size - 1)
    return np.array(sorted(keep))


@pytest.mark.parametrize("tol", [0.01, 0.5, 2.0, 10.0])
def test_simplify_polyline_is_douglas_peucker(tol):
    """The compiled kernel (and its Python, where numba compiles it) keeps exactly the
    vertices of Douglas-Peucker on random walks, dense reference samples and a polyline
    whose vertices are at exact tolerance."""
    rng = np.random.default_rng(7)
    cases = [np.cumsum(rng.normal(size=(2, 400)), axis=1) for _ in range(10)]
    cases.append(np.array(ReferenceRoute().points()))
    cases.append(np.array([[0.0, 1.0, 2.0, 3.0, 4.0], [0.0, tol, 0.0, -tol, 0.0]]))
    for x, y in cases:
        want = _douglas_peucker_reference(x, y, tol)
        np.testing.assert_array_equal(simplify_polyline(x, y, tol), want)
        kernel = getattr(geometry._douglas_peucker, "py_func", geometry._douglas_peucker)
        keep = np.zeros(x.size, dtype=bool)
        kernel(x, y, tol, keep)
        np.testing.assert_array_equal(np.flatnonzero(keep), want)
