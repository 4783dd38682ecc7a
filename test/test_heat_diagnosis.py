"""A binding heat budget is named as the reason, not a local limit (issue 8, item 6)."""

from taxi_planner.apps.cli import main

ROUTE = "x,y\n0,0\n400,0\n400,300\n700,300\n"


def test_binding_heat_budget_is_the_diagnosis(tmp_path, capsys):
    route = tmp_path / "km.csv"
    route.write_text(ROUTE)
    assert main(["plan", str(route), "--epsilon", "1", "--heat-limit", "1e9"]) == 3
    err = capsys.readouterr().err
    assert "planner.heat_limit = 1e+09" in err and "nose-gear" not in err
    assert main(["plan", str(route), "--epsilon", "1", "--heat-limit", "4e9"]) == 0


def test_tight_heat_budget_still_plans(tmp_path):
    """A budget of 3e9 binds but plans. With the trapezoidal scheme it ended in 'no
    self-consistent sideslip' (a nose-gear need of 38 kN at 3.6 m/s on R = 110 m, not a
    real need); the staggered scheme plans it (issue 7)."""
    route = tmp_path / "km.csv"
    route.write_text(ROUTE)
    assert main(["plan", str(route), "--epsilon", "1", "--heat-limit", "3e9"]) == 0
