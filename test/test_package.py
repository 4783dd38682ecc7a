"""The ament_python layout: what `colcon build` installs where `ros2 run` looks, and the
package.xml dependencies, derived from what the code imports."""

import ast
import configparser
import importlib.metadata
import os
import re
import runpy
import sys
import xml.etree.ElementTree as ET
from functools import cache
from pathlib import Path

import pytest
import setuptools

ROOT = Path(__file__).resolve().parents[1]
# A top-level module is a ROS package when a ROS wheel (a distribution named ros-*: ros-rclpy,
# ros-std-msgs, ...) installed it, or, where it is not installed here (launch and launch_ros
# have no wheels), when its name follows the ROS conventions: rosidl interface packages
# (*_msgs, *_srvs, *_actions, *_interfaces), the client libraries (rcl*), ament_*, rosidl_*
# and the launch system (launch, launch_*). Where a module is installed, the naming rule must
# agree with its distribution (test_ros_naming_rule_agrees_with_the_installed_wheels).
ROS_NAME = re.compile(r"rcl\w*|ament_\w+|rosidl_\w+|launch(_\w+)?"
                      r"|\w+_(msgs|srvs|actions|interfaces)")
ROS_DISTRIBUTION = "ros-"
LOCAL = {"taxi_planner"} | {p.stem for p in (ROOT / "test").glob("*.py")}  # conftest, helpers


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


def file_imports(path: Path) -> set[str]:
    """The top-level modules a .py file imports, anywhere in it (also inside functions);
    relative imports (the package's own modules) are left out."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), os.fspath(path))):
        if isinstance(node, ast.Import):
            found |= {alias.name.partition(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            found.add(node.module.partition(".")[0])
    return found


def imported_modules(*folders: str) -> dict[str, set[str]]:
    """Top-level module -> the files (relative to ROOT) importing it, over every .py file
    under `folders`, recursively; the standard library and the project's modules left out."""
    found: dict[str, set[str]] = {}
    for folder in folders:
        for path in sorted((ROOT / folder).rglob("*.py")):
            for name in file_imports(path) - LOCAL - sys.stdlib_module_names:
                found.setdefault(name, set()).add(os.fspath(path.relative_to(ROOT)))
    return found


@cache
def distributions() -> dict[str, list[str]]:
    """Top-level module -> the installed distributions providing it."""
    return importlib.metadata.packages_distributions()


def from_ros_wheel(module: str) -> bool | None:
    """True if a ROS wheel (a ros-* distribution) installed the module, False if another
    distribution did, None if it is not installed here."""
    dists = distributions().get(module)
    if not dists:
        return None
    return any(d.lower().startswith(ROS_DISTRIBUTION) for d in dists)


def is_ros_package(module: str) -> bool:
    wheel = from_ros_wheel(module)
    return bool(ROS_NAME.fullmatch(module)) if wheel is None else wheel


def ros_imports(*folders: str) -> dict[str, list[str]]:
    """The ROS packages imported under `folders`, each with the files importing it."""
    return {name: sorted(files) for name, files in imported_modules(*folders).items()
            if is_ros_package(name)}


def declared(*tags: str) -> set[str]:
    """The package names package.xml lists under `tags` (<depend> counts as every kind)."""
    root = ET.parse(ROOT / "package.xml").getroot()
    return {e.text.strip() for tag in (*tags, "depend") for e in root.iter(tag) if e.text}


def test_package_xml_declares_every_imported_ros_package():
    runtime = ros_imports("taxi_planner", "launch")
    assert {"rclpy", "std_msgs", "launch", "launch_ros"} <= set(runtime)  # the scan sees them
    missing = {name: files for name, files in runtime.items()
               if name not in declared("exec_depend")}
    assert not missing, f"package.xml lacks an <exec_depend> for {missing}"


def test_package_xml_declares_the_tests_ros_packages():
    tests = ros_imports("test")
    assert {"rclpy", "lifecycle_msgs"} <= set(tests)
    missing = {name: files for name, files in tests.items()
               if name not in declared("exec_depend", "test_depend")}
    assert not missing, f"package.xml lacks a <test_depend> (or <exec_depend>) for {missing}"


def test_package_xml_declares_python_dependencies():
    runtime = declared("exec_depend")
    for key in ("python3-numpy", "python3-scipy", "python3-yaml", "python3-matplotlib",
                "python3-clarabel-pip"):
        assert key in runtime, key
    assert "python3-cvxpy-pip" in declared("test_depend")  # the reference model's oracle
    assert "<build_type>ament_python</build_type>" in (ROOT / "package.xml").read_text()


def test_ros_naming_rule_agrees_with_the_installed_wheels():
    """Each imported module that is installed here: the naming rule (which decides for those
    that are not) classifies it as its distribution does."""
    installed = {name: from_ros_wheel(name)
                 for name in imported_modules("taxi_planner", "launch", "test")}
    installed = {name: wheel for name, wheel in installed.items() if wheel is not None}
    if not any(installed.values()):
        pytest.skip("no ROS wheels installed: nothing to check the naming rule against")
    wrong = sorted(name for name, wheel in installed.items()
                   if bool(ROS_NAME.fullmatch(name)) != wheel)
    assert not wrong, f"the ROS naming rule misclassifies {wrong}"


def test_core_modules_import_no_ros_package():
    """Every module under taxi_planner/ outside taxi_planner/ros/, recursively."""
    package = ROOT / "taxi_planner"
    for path in package.rglob("*.py"):
        if path.relative_to(package).parts[0] == "ros":
            continue
        ros = sorted(name for name in file_imports(path) - sys.stdlib_module_names
                     if is_ros_package(name))
        assert not ros, f"{path.relative_to(ROOT)} imports {ros}"
