"""taxi-plan batch: a 20-movement slice of the STR day on a local Ray (started once for the
module), jobs-independence, resume, the time-fuel trade-off, bad input and the missing extra."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import shutil
import sys

import pytest
import yaml
from conftest import shared_file

from taxi_planner.apps.cli import main
from taxi_planner.apps.engine_taxi import A320_ENGINE

SLICE = 20  # the first 20 movements of the day, plus two broken ones and a repeated route
VOLATILE = {"plan_latency_s", "plan_cpu_s"}  # timings: the columns that differ between runs
KINDS = {"input", "infeasible", "verification", "internal"}


@pytest.fixture(scope="module")
def ray_local():
    ray = pytest.importorskip("ray", reason="the batch extra (ray) is not installed")
    pytest.importorskip("pyarrow", reason="the batch extra (pyarrow) is not installed")
    os.environ.setdefault("RAY_worker_niceness", "0")  # as taxi-plan batch starts Ray
    ray.init(num_cpus=2, include_dashboard=False, logging_level="ERROR", log_to_driver=False,
             object_store_memory=128 * 1024**2)
    yield ray
    ray.shutdown()


def _write(path, features):
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return path


@pytest.fixture(scope="module")
def day_features():
    return json.loads(shared_file("days", "STR_day.geojson").read_text())["features"]


@pytest.fixture(scope="module")
def slice_file(tmp_path_factory, day_features):
    features = list(day_features[:SLICE])
    features.append({"type": "Feature", "properties": {"id": "no-geometry"}, "geometry": None})
    features.append({"type": "Feature", "properties": {"id": "one-point", "type": "arrival"},
                     "geometry": {"type": "LineString", "coordinates": [[9.19, 48.69]]}})
    repeat = dict(day_features[3])
    repeat["properties"] = {**repeat["properties"], "id": "repeat-of-4"}
    features.append(repeat)
    return _write(tmp_path_factory.mktemp("slice") / "slice.geojson", features)


def _batch(capsys, *args):
    rc = main(["batch", *map(str, args)])
    out, err = capsys.readouterr()
    return rc, out, err


def _rows(out_dir):
    with open(out_dir / "movements.csv") as fh:
        return list(csv.DictReader(fh))


def _parquet_rows(out_dir):
    import pyarrow.parquet as pq

    return pq.read_table(out_dir / "movements.parquet").to_pylist()


@pytest.fixture(scope="module")
def slice_run(ray_local, slice_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("slice_out")
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):  # module scope
        rc = main(["batch", str(slice_file), "--jobs", "2", "--out", str(out)])
    return rc, stdout.getvalue(), stderr.getvalue(), out


def test_slice_every_movement_has_a_row(slice_run):
    rc, stdout, stderr, out = slice_run
    assert rc == 0, stderr
    rows = _parquet_rows(out)
    assert len(rows) == SLICE + 3
    assert [r["index"] for r in rows] == list(range(SLICE + 3))
    for r in rows:
        assert r["status"] in ("planned", "failed")
        if r["status"] == "failed":
            assert r["error_kind"] in KINDS and r["error"] and "\n" not in r["error"]
            assert r["travel_time_s"] is None
        else:
            assert r["error"] == "" and r["travel_time_s"] > 0 and r["fuel_kg"] > 0
            assert math.isclose(r["fuel_kg"], r["fuel_idle_kg"] + r["fuel_drive_kg"])
            assert r["max_motor_temperature_c"] > 15 and r["plan_latency_s"] > 0
    by_id = {r["id"]: r for r in rows}
    assert by_id["no-geometry"]["error_kind"] == "input"
    assert "features[21] (id one-point)" in by_id["one-point"]["error"]
    planned = [r for r in rows if r["status"] == "planned"]
    assert planned and any(r["status"] == "failed" for r in rows[:SLICE])
    # the repeated route is planned once and shared: identical results under another id
    same = {k for k in rows[0] if k not in ("index", "id")}
    assert {k: by_id["repeat-of-4"][k] for k in same} == {k: by_id["4"][k] for k in same}
    summary = json.loads((out / "summary.json").read_text())
    readable = {r["route_key"] for r in rows if r["route_key"]}
    assert summary["compute"]["tasks"] == len(readable) == summary["distinct_routes"]
    # the CSV holds the same table
    csv_rows = _rows(out)
    assert [c["id"] for c in csv_rows] == [r["id"] for r in rows]
    assert [float(c["fuel_kg"] or "nan") for c in csv_rows] == pytest.approx(
        [r["fuel_kg"] if r["fuel_kg"] is not None else math.nan for r in rows], nan_ok=True)
    for name in ("fuel_vs_length.png", "cumulative_fuel.png"):
        assert (out / name).stat().st_size > 10_000
    assert "saving:" in stdout and "movements/s" in stderr and "left" in stderr


def test_slice_totals_and_engine_taxi_saving(slice_run):
    out = slice_run[3]
    rows = _parquet_rows(out)
    s = json.loads((out / "summary.json").read_text())["per_setting"][0]
    planned = [r for r in rows if r["status"] == "planned"]
    assert s["planned"] == len(planned) and s["planned"] + s["failed"] == len(rows)
    assert sum(s["failed_by_kind"].values()) == s["failed"] == sum(s["failure_reasons"].values())
    tot = s["totals_planned"]
    assert tot["fuel_kg"] == pytest.approx(sum(r["fuel_kg"] for r in planned))
    assert tot["travel_time_s"] == pytest.approx(sum(r["travel_time_s"] for r in planned))
    # engine taxi: idle fuel flow times the planned time, per engine
    two = 2 * A320_ENGINE.idle_fuel_flow * tot["travel_time_s"]
    assert s["engine_taxi_kg"]["two_engines"] == pytest.approx(two)
    assert s["engine_taxi_kg"]["one_engine"] == pytest.approx(two / 2)
    assert s["saving"]["vs_two_engines_kg"] == pytest.approx(two - tot["fuel_kg"])
    assert s["saving"]["vs_one_engine_pct"] == pytest.approx(
        100 * (1 - tot["fuel_kg"] / (two / 2)))
    # e-taxi burns APU fuel only: idle 0.02 kg/s plus drive, well below one engine's 0.102
    assert 0 < s["saving"]["vs_one_engine_pct"] < s["saving"]["vs_two_engines_pct"] < 100
    departures = [r for r in planned if r["type"] == "departure"]
    assert all(r["start_s"] == pytest.approx(r["end_s"] - r["travel_time_s"]) for r in departures)


def test_results_do_not_depend_on_jobs(ray_local, slice_run, slice_file, tmp_path, capsys):
    """The first 6 movements again on one worker: the same rows as on two."""
    features = json.loads(slice_file.read_text())["features"][:6]
    part = _write(tmp_path / "part.geojson", features)
    rc, _, err = _batch(capsys, part, "--jobs", 1, "--out", tmp_path / "one")
    assert rc == 0, err
    one = _parquet_rows(tmp_path / "one")
    two = _parquet_rows(slice_run[3])[:6]
    for a, b in zip(one, two):
        b = {**b, "error": b["error"].replace(str(slice_file), str(part))}
        assert {k: v for k, v in a.items() if k not in VOLATILE} == {
            k: v for k, v in b.items() if k not in VOLATILE}


def test_resume_skips_movements_already_done(ray_local, slice_run, slice_file, tmp_path,
                                             capsys):
    out = tmp_path / "resumed"
    shutil.copytree(slice_run[3], out)
    journal = (out / "journal.jsonl").read_text().splitlines()
    cut = journal[:-3]  # the last rows written: the shortest routes
    (out / "journal.jsonl").write_text("\n".join(cut) + "\n" + journal[-3][:20])  # cut mid-line
    rc, _, err = _batch(capsys, slice_file, "--jobs", 2, "--out", out, "--resume")
    assert rc == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["compute"]["rows_resumed"] == len(cut)
    left = {json.loads(line)["route_key"] for line in journal[-3:]}
    assert summary["compute"]["tasks"] == len(left)
    strip = [{k: v for k, v in r.items() if k not in VOLATILE} for r in _parquet_rows(out)]
    assert strip == [{k: v for k, v in r.items() if k not in VOLATILE}
                     for r in _parquet_rows(slice_run[3])]
    # nothing left to do: no Ray, the same outputs
    rc, _, err = _batch(capsys, slice_file, "--out", out, "--resume")
    assert rc == 0 and json.loads((out / "summary.json").read_text())["compute"]["tasks"] == 0


def test_resume_refuses_other_parameters(slice_run, slice_file, tmp_path, capsys):
    out = tmp_path / "other"
    shutil.copytree(slice_run[3], out)
    doc = yaml.safe_load(open("config/taxi_planner.yaml"))
    doc["taxi_planner"]["ros__parameters"]["aircraft"]["mass"] = 70000.0
    config = tmp_path / "heavier.yaml"
    config.write_text(yaml.safe_dump(doc))
    rc, _, err = _batch(capsys, slice_file, "--out", out, "--resume", "--config", config)
    assert rc == 2 and "--resume" in err and "other parameters" in err
    assert len(err.strip().splitlines()) == 1


def test_pareto_time_fuel_trade_off(ray_local, day_features, tmp_path, capsys):
    """Movements 4 and 5 at C (epsilon 0), T (1) and a mix: T is fastest, C burns least.

    Fuel to 1e-3: zero effort reversals is not a convex condition; the sequential loop's
    reversal rows depend on its path, so a plan is optimal for its rows, not globally (here
    the mix burnt 0.04 % more than T, README "Real airport routes")."""
    part = _write(tmp_path / "two.geojson", day_features[3:5])
    rc, _, err = _batch(capsys, part, "--epsilon", 0.5, "--pareto", "--out", tmp_path / "p")
    assert rc == 0, err
    summary = json.loads((tmp_path / "p" / "summary.json").read_text())
    assert summary["settings"] == [0.5, 0.0, 1.0]
    front = {p["epsilon"]: p for p in summary["front"]}
    assert front[0.0]["movements"] == 2
    assert front[1.0]["travel_time_s"] <= front[0.5]["travel_time_s"] <= front[0.0][
        "travel_time_s"]
    assert front[0.0]["fuel_kg"] <= front[0.5]["fuel_kg"] * (1 + 1e-3), front
    assert front[0.5]["fuel_kg"] <= front[1.0]["fuel_kg"] * (1 + 1e-3), front
    assert (tmp_path / "p" / "pareto.png").stat().st_size > 10_000


@pytest.mark.parametrize("args, message", [
    (["--jobs", "0"], "--jobs 0"),
    (["--epsilon", "2"], "epsilon"),
    (["--address", "127.0.0.1:9"], "no Ray cluster answers"),
])
def test_bad_options_are_one_line_errors(slice_file, tmp_path, capsys, args, message):
    pytest.importorskip("ray", reason="the batch extra (ray) is not installed")
    rc, _, err = _batch(capsys, slice_file, "--out", tmp_path / "x", *args)
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1


def test_not_a_feature_collection(tmp_path, capsys):
    pytest.importorskip("ray", reason="the batch extra (ray) is not installed")
    bad = tmp_path / "line.geojson"
    bad.write_text(json.dumps({"type": "LineString", "coordinates": [[9, 48], [9.1, 48]]}))
    rc, _, err = _batch(capsys, bad, "--out", tmp_path / "x")
    assert rc == 2 and "FeatureCollection" in err


@pytest.mark.parametrize("module", ["ray", "pyarrow"])
def test_missing_batch_extra_names_it(monkeypatch, tmp_path, capsys, module):
    """Without Ray (or pyarrow) installed: one line naming the extra, exit code 2."""
    monkeypatch.setitem(sys.modules, module, None)  # makes `import module` fail
    rc, out, err = _batch(capsys, tmp_path / "day.geojson", "--out", tmp_path / "x")
    assert rc == 2 and out == ""
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1
    assert ".[batch]" in err and module in err
