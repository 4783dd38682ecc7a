"""The sideslip design (model/sideslip.py): eq. (5) solved for the body turn rate, and the
steady slip in the middle of a long arc."""

import numpy as np
from scipy.optimize import brentq

from taxi_planner.model.sideslip import (
    _body_turn_rate,
    _mean_slip,
    _nose_and_main,
    initial_speeds,
    sideslip_from_speeds,
)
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
