"""The ament_python layout: what `colcon build` installs where `ros2 run` looks."""

import configparser
import os
import runpy
from pathlib import Path

import setuptools

ROOT = Path(__file__).resolve().parents[1]


def setup_arguments(monkeypatch) -> dict:
    captured = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kw: captured.update(kw))
    monkeypatch.chdir(ROOT)
    runpy.run_path(os.fspath(ROOT / "setup.py"))
    return captured


def test_colcon_layout(monkeypatch):
    args = setup_arguments(monkeypatch)
    data = dict(args["data_files"])
    assert data["share/ament_index/resource_index/packages"] == ["resource/taxi_planner"]
    assert (ROOT / "resource" / "taxi_planner").exists()
    assert "package.xml" in data["share/taxi_planner"]
    assert "config/taxi_planner.yaml" in data["share/taxi_planner/config"]
    assert "launch/taxi_planner.launch.py" in data["share/taxi_planner/launch"]
    scripts = {e.split("=")[0].strip() for e in args["entry_points"]["console_scripts"]}
    assert {"planner", "mock_aircraft", "route_publisher", "taxi-plan", "taxi-demo"} <= scripts
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    assert cfg["install"]["install_scripts"] == "$base/lib/taxi_planner"
    assert cfg["develop"]["script_dir"] == "$base/lib/taxi_planner"


def test_package_xml_declares_ros_dependencies():
    text = (ROOT / "package.xml").read_text()
    for dep in ("rclpy", "nav_msgs", "geometry_msgs", "trajectory_msgs", "diagnostic_msgs",
                "sensor_msgs", "std_msgs", "python3-numpy", "python3-scipy", "python3-yaml"):
        assert f"<exec_depend>{dep}</exec_depend>" in text
    assert "<build_type>ament_python</build_type>" in text


def test_core_modules_do_not_import_rclpy():
    for path in (ROOT / "taxi_planner").glob("*.py"):
        assert "rclpy" not in path.read_text(), path.name
