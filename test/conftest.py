"""Shared fixtures: reference-route plans are solved once per test session (per xdist
worker), and each test process gets its own block of DDS domain ids."""

from __future__ import annotations

import os
import sys
import zlib
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from taxi_planner.apps.table2 import HEAT_LIMIT_HT, ROLLING_COEFFICIENT, paper_setup  # noqa: E402
from taxi_planner.params import Params  # noqa: E402
from taxi_planner.plan import plan_route  # noqa: E402
from taxi_planner.plan import sequential as plan_sequential  # noqa: E402
from taxi_planner.route.load import load_route  # noqa: E402

# DDS domains: each test process (an xdist worker, or the one pytest process) owns a block of
# DOMAIN_SLOTS ids, disjoint from the other workers' of the same run; the run's window is
# placed by its id (random across runs). Ids stay below 150: taxi-demo takes 150 + pid % 80.
DOMAIN_SLOTS = 8
DOMAIN_TOP = 149
_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
_WORKERS = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
_RUN = os.environ.get("PYTEST_XDIST_TESTRUNUID", str(os.getpid()))
_WINDOW = _WORKERS * DOMAIN_SLOTS
_FIRST = 1 + zlib.crc32(_RUN.encode()) % max(DOMAIN_TOP - _WINDOW, 1)


def ros_domain(slot: int = 0) -> int:
    """This test process's DDS domain id number `slot` (0 <= slot < DOMAIN_SLOTS); one slot per
    test module that talks DDS, so that a module's lingering processes cannot reach the next."""
    if not 0 <= slot < DOMAIN_SLOTS:
        raise ValueError(f"domain slot {slot} is outside 0..{DOMAIN_SLOTS - 1}")
    return _FIRST + int(_WORKER.removeprefix("gw")) * DOMAIN_SLOTS + slot


os.environ["ROS_DOMAIN_ID"] = str(ros_domain(0))  # the default for anything not given one

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def shared_file(*parts: str) -> Path:
    """A file under ../shared/data, or skip the test saying why."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared data not available: {path} is absent")
    return path


def watch_solves(monkeypatch, alter=None) -> list:
    """Wraps the planner's convex solve (plan.sequential.solve) for one test: returns the list
    that collects (request, answer) of each solve (solve.problem.Request), in order;
    alter(k, answer), if given, replaces the k-th answer (k from 1) before the planner sees
    it, and that is what is collected."""
    seen, real = [], plan_sequential.solve

    def watched(request):
        answer = real(request)
        if alter is not None:
            answer = alter(len(seen) + 1, answer)
        seen.append((request, answer))
        return answer

    monkeypatch.setattr(plan_sequential, "solve", watched)
    return seen


@pytest.fixture(scope="session")
def reference_route():
    return load_route("reference")


# the paper's problem (33), without the issue-7 limits, and its aircraft's fitted rolling
# coefficient (Table II)
PAPER = paper_setup(Params()).replace("aircraft", rolling_coefficient=ROLLING_COEFFICIENT)


def _plan(route, eps, heat):
    """Reference-route plans with the paper's cornering model (toppra, Table II, analytic)."""
    return plan_route(route, PAPER.replace("planner", epsilon=eps, heat_limit=heat))


@pytest.fixture(scope="session")
def plan_T(reference_route):
    return _plan(reference_route, 1.0, None)


@pytest.fixture(scope="session")
def plan_C(reference_route):
    return _plan(reference_route, 0.0, None)


@pytest.fixture(scope="session")
def plan_HT(reference_route):
    return _plan(reference_route, 1.0, HEAT_LIMIT_HT)


@pytest.fixture(scope="session")
def plan_HC(reference_route):
    return _plan(reference_route, 0.0, HEAT_LIMIT_HT)


# `make test` runs the files on pytest-xdist workers in collection order (--dist loadfile
# --no-loadscope-reorder); the longest files (measured with --durations) go first, so that
# none of them starts last while the other worker idles
LONGEST_FIRST = ("test_online_loop.py", "test_real_routes.py", "test_batch.py",
                 "test_ros_signals.py", "test_cli.py", "test_closed_loop.py",
                 "test_flyability.py", "test_oracles.py", "test_demo.py")


def pytest_collection_modifyitems(items):
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: file order kept
