"""The sideslip design (model/sideslip.py): eq. (5) solved for the body turn rate, the
steady slip in the middle of a long arc, and the compiled recurrences."""

import numpy as np
import pytest
from scipy.optimize import brentq

from taxi_planner.compiled import HAVE_NUMBA
from taxi_planner.model.sideslip import (
    _body_turn_rate,
    _integrate_sideslip,
    _mean_slip,
    _nose_and_main,
    initial_speeds,
    sideslip_from_speeds,
)
from taxi_planner.model.vehicle import _linear_recurrence
from taxi_planner.params import Params
from taxi_planner.route.load import RouteInput
from taxi_planner.route.prepare import prepare_route

AC = Params().aircraft


def test_body_turn_rate_is_the_root_of_eq_5():
    """The closed form against a bracketing root finder on eq. (5) itself, over the sideslip
    and slips of taxiing (the design clips alpha to the main gear's force bound, 0.047 rad)."""
    for beta in np.linspace(-0.5, 0.5, 21):
        for alpha in np.linspace(-0.06, 0.06, 21):
            edge = np.cos(beta) / AC.half_track * (1 - 1e-9)  # both wheels' d > 0 (eq. 5)
            root = brentq(lambda r, b=beta, a=alpha: _mean_slip(b, r, AC) - a, -edge, edge,
                          xtol=1e-15)
            assert abs(_body_turn_rate(beta, alpha, AC.main_gear_x, AC.half_track) - root) < 1e-12


def test_design_carries_the_steady_turn_in_a_long_arc():
    """Mid-arc the turn is steady: beta' = 0, and the main gear's mean slip (eq. 5) is the
    one its share of the centripetal force needs from the linear tyre (eq. 6)."""
    radius = 60.0
    phi = np.linspace(0.0, np.pi, 400)
    x = np.concatenate([np.linspace(-300.0, 0.0, 50)[:-1], radius * np.sin(phi),
                        np.linspace(0.0, -300.0, 50)[1:]])
    y = np.concatenate([np.zeros(49), radius * (1 - np.cos(phi)), np.full(49, 2 * radius)])
    params = Params()
    grid = prepare_route(RouteInput(x, y, "arc"), params.planner).grid
    b = initial_speeds(grid, params)
    nodes, _ = sideslip_from_speeds(grid, b, params)
    mid = (np.abs(np.abs(grid.curvature) - 1 / radius) < 1e-4 / radius) & (
        np.abs(grid.x - radius) < 5.0)
    assert mid.sum() >= 2
    _, main = _nose_and_main(AC.mass * grid.curvature * b, params)
    need = main / (2 * AC.main_cornering_stiffness)
    slip = _mean_slip(nodes.beta, grid.curvature - nodes.dbeta, AC)
    assert np.abs(nodes.dbeta[mid]).max() < 1e-6
    np.testing.assert_allclose(slip[mid], need[mid], rtol=1e-5)


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed: only the Python path exists")
def test_compiled_recurrences_equal_their_python():
    """numba's machine code and the plain Python it compiles give the same numbers."""
    rng = np.random.default_rng(3)
    s = np.cumsum(rng.uniform(0.1, 0.3, 500))
    kappa, alpha = rng.uniform(-0.05, 0.05, 500), rng.uniform(-0.03, 0.03, 500)
    args = (s, kappa, alpha, 0.01, AC.main_gear_x, AC.half_track)
    for got, want in zip(_integrate_sideslip(*args), _integrate_sideslip.py_func(*args)):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
    decay, rise = rng.uniform(0.9, 1.0, 300), rng.uniform(0.0, 2.0, 300)
    np.testing.assert_allclose(_linear_recurrence(decay, rise, 5.0),
                               _linear_recurrence.py_func(decay, rise, 5.0), rtol=1e-13)
