"""SIGINT at random moments: each console script exits 0 within 1 s, without a traceback
(within STARTUP_EXIT s while it has printed nothing yet: during its imports and the DDS
participant's creation Python's handler runs only when the C call in progress returns, and
one such call took 2.07 s on the loaded 2-core machine).

Each node is started TRIES times and interrupted at a random moment after its signal handler
is installed (SigCgt shows SIGTERM caught: the interpreter's own start-up, before any
taxi_planner code runs, is Python's): half uniformly over the imports, start-up and waiting,
half just after the node's busy phase began: for the planner mid-solve (this test publishes a
latched route), for the mock mid-drive (latched setpoints and speed_profile of a short plan),
for the route publisher after it published. Tries run PARALLEL at a time.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="ROS 2 wheels (the [ros] extra) not installed")

from conftest import ros_domain  # noqa: E402
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from taxi_planner.params import Params  # noqa: E402
from taxi_planner.plan import plan_route  # noqa: E402
from taxi_planner.ros.convert import (  # noqa: E402
    LATCHED,
    plan_to_setpoints,
    plan_to_speed_profile,
    route_to_path,
)
from taxi_planner.route.load import RouteInput, load_route  # noqa: E402

TRIES = 50
STARTUP_EXIT = 3.0  # s
PARALLEL = 3  # tries at a time: most of a try is start-up and waiting; exits took <= 0.17 s
BIN = Path(sys.executable).parent
SIGTERM_BIT = 1 << (signal.SIGTERM - 1)


def _handler_installed(pid: int) -> bool:
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    mask = next(line for line in text.splitlines() if line.startswith("SigCgt:"))
    return bool(int(mask.split()[1], 16) & SIGTERM_BIT)


def _try(argv: list[str], delay: float, env: dict, after: str | None):
    """Start, wait for the handler (and the line `after`), sleep `delay`, SIGINT.

    Returns (delay, exit code, seconds from SIGINT to exit, output)."""
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env,
                            text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    try:
        end = time.monotonic() + 60
        while not _handler_installed(proc.pid) or (after and not any(after in x for x in lines)):
            assert proc.poll() is None and time.monotonic() < end, f"no handler or {after!r}"
            time.sleep(0.002)
        time.sleep(delay)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=10)
        elapsed = time.monotonic() - t0
        reader.join(timeout=5)
        return delay, code, elapsed, "".join(lines)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _run_tries(argv, max_delay, env, seed, after=None, after_delay=1.0):
    """TRIES tries: uniform moments after the handler is installed, and (with `after`) half of
    them at uniform moments within after_delay s of the line `after` appearing."""
    rng = random.Random(seed)
    jobs = [(rng.uniform(0.0, max_delay), None) for _ in range(TRIES)]
    if after:
        jobs[::2] = [(rng.uniform(0.0, after_delay), after) for _ in jobs[::2]]
    with ThreadPoolExecutor(PARALLEL) as pool:
        results = list(pool.map(lambda job: _try(argv, job[0], env, job[1]), jobs))
    bad = [(round(d, 3), code, round(dt, 3), out[-400:]) for d, code, dt, out in results
           if code != 0 or dt >= (1.0 if out.strip() else STARTUP_EXIT) or "Traceback" in out
           or "error" in out.lower()]
    assert not bad, f"{len(bad)} of {TRIES} tries failed: {bad[:3]}"
    return [out for _, _, _, out in results]


@pytest.fixture()
def domain():
    """A private domain with latched topics published from this process while tries run."""
    domain_id = ros_domain(5)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = rclpy.create_node("signal_probe", context=ctx)
    yield env, node
    node.destroy_node()
    rclpy.shutdown(context=ctx)


def test_planner_sigint_at_random_moments(domain):
    env, node = domain
    pub = node.create_publisher(PathMsg, "route", LATCHED)
    pub.publish(route_to_path(load_route("reference"), "map", node.get_clock().now().to_msg()))
    outs = _run_tries([str(BIN / "planner")], 3.0, env, seed=8, after="planning the route")
    mid_solve = sum("planning the route" in o and "planned" not in o for o in outs)
    assert mid_solve >= TRIES // 2, f"only {mid_solve} tries were interrupted mid-solve"


def test_mock_aircraft_sigint_at_random_moments(domain):
    env, node = domain
    route = RouteInput(np.array([0.0, 300.0]), np.zeros(2), "line")
    plan = plan_route(route, Params().replace("planner", end_speed=0.0))
    now = node.get_clock().now().to_msg()
    header = Header(frame_id="map", stamp=now)
    for topic, kind, msg in (("route", PathMsg, route_to_path(route, "map", now)),
                             ("setpoints", JointTrajectory,
                              plan_to_setpoints(plan, 0.5, "map", now)),
                             ("speed_profile", PathMsg, plan_to_speed_profile(plan, header, now))):
        node.create_publisher(kind, topic, LATCHED).publish(msg)
    outs = _run_tries([str(BIN / "mock_aircraft"), "--ros-args", "-p", "time_scale:=2.0"], 3.0,
                      env, seed=9, after="driving")
    assert sum("driving" in o and "arrived" not in o for o in outs) >= TRIES // 2


def test_route_publisher_sigint_at_random_moments(domain):
    env, _ = domain
    outs = _run_tries([str(BIN / "route_publisher")], 2.5, env, seed=10, after="published",
                      after_delay=0.5)
    assert sum("published route" in o for o in outs) >= TRIES // 2
