"""Plans in a child process that can be stopped at any moment (no rclpy in the child).

`SolveProcess` runs `python -m taxi_planner.ros.solve_worker` in its own session (so a
terminal's Ctrl-C reaches only the node, which then stops it). The child lowers its priority,
imports the core, then waits for one job: a line on stdin naming a pickle of (RouteInput,
Params, plan_route's keyword arguments: start, arrive_by, warm). It writes the Outcome (the
plan, or the plan_status state of the error and its message) to the job file + ".out" and
exits. A new
route, a parameter change or shutdown kills it (SIGKILL): nothing in the node waits on a
solve. A spare child is kept started, so the import time (about 1.5 s) is not latency.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..plan import Plan

PARENT_POLL = 0.2  # s: the child exits this soon after its parent died
NICENESS = 10  # the solve yields the CPU to the node (its timers, a prompt exit on SIGINT)
# plan_status states of the core's error kinds (docs/ros.md, the status)
STATUS_OF_KIND = {"input": "rejected", "infeasible": "infeasible", "verification": "failed"}


@dataclass(frozen=True)
class Outcome:
    """A solve's outcome: the plan, or none and the plan_status state of the error
    (STATUS_OF_KIND, or "internal") with its one-line message."""

    plan: Plan | None = None
    error: str = ""
    message: str = ""


@dataclass(frozen=True)
class Job:
    """The solve in flight: a plan of a route (replan None) or a replan of the served one.

    start_ns: ROS time (ns) the plan's t = 0 is at; since: time.monotonic() of the request
    (s), for the latency."""

    start_ns: int
    since: float
    replan: Replan | None = None


@dataclass(frozen=True)
class Replan:
    """Why and from what a replan runs: the reason, the served plan and its t = 0 (ROS ns),
    where the start speed came from (plan.replan.start_state), and whether a change asked
    for it (PlannerNode._replan_now)."""

    reason: str
    served: Plan
    served_ns: int
    source: str
    forced: bool = False


class SolveProcess:
    """One solve at a time in a child process; poll() from a timer, cancel() at any time."""

    def __init__(self) -> None:
        self._dir = tempfile.TemporaryDirectory(prefix="taxi_planner_")
        self._spare: subprocess.Popen | None = None
        self._busy: subprocess.Popen | None = None
        self._job: Path | None = None
        self._dying: list[subprocess.Popen] = []  # killed, not yet reaped
        self._count = 0
        self._spawn_spare()

    def _spawn_spare(self) -> subprocess.Popen:
        self._spare = subprocess.Popen(
            [sys.executable, "-m", "taxi_planner.ros.solve_worker"], stdin=subprocess.PIPE,
            start_new_session=True, text=True)
        return self._spare

    @property
    def busy(self) -> bool:
        return self._busy is not None

    def start(self, route, params, **options) -> None:
        """Start planning plan_route(route, params, **options); cancels a running solve."""
        self.cancel()
        self._count += 1
        job = Path(self._dir.name) / f"job{self._count}.pickle"
        with open(job, "wb") as fh:
            pickle.dump((route, params, options), fh)
        spare = self._spare
        if spare is None or spare.poll() is not None:
            spare = self._spawn_spare()
        self._busy, self._job, self._spare = spare, job, None
        assert spare.stdin is not None  # a spare is started with a pipe on stdin
        spare.stdin.write(f"{job}\n")
        spare.stdin.close()
        self._spawn_spare()

    def poll(self) -> Outcome | None:
        """None while solving; else the Outcome (and the child has exited)."""
        self._dying = [p for p in self._dying if p.poll() is None]
        if self._busy is None or self._busy.poll() is None:
            return None
        code, job = self._busy.returncode, self._job
        self._busy, self._job = None, None
        if job is None:  # never: a busy child has its job
            return Outcome(error="internal", message="internal error: a solve without a job")
        try:
            with open(f"{job}.out", "rb") as fh:
                return pickle.load(fh)
        except (OSError, pickle.UnpicklingError, EOFError):
            return Outcome(error="internal",
                           message=f"internal error: the solve process exited with {code}")
        finally:
            for path in (job, Path(f"{job}.out")):
                path.unlink(missing_ok=True)

    def cancel(self) -> None:
        if self._busy is not None:
            self._stop(self._busy)
            if self._job is not None:
                self._job.unlink(missing_ok=True)
            self._busy, self._job = None, None

    def close(self) -> None:
        self.cancel()
        if self._spare is not None:
            self._stop(self._spare)
            self._spare = None
        self._dir.cleanup()

    def _stop(self, proc: subprocess.Popen) -> None:
        """SIGKILL without waiting: a dying child needs CPU time to exit, and a niced one on a
        busy machine can take seconds. poll() reaps it later (init does, after we exit)."""
        proc.kill()
        if proc.stdin is not None and not proc.stdin.closed:
            proc.stdin.close()
        self._dying.append(proc)


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_POLL)
    os._exit(0)


def _run_job(job: str) -> Outcome:
    from ..errors import USER_ERRORS
    from ..plan import plan_route

    with open(job, "rb") as fh:
        route, params, options = pickle.load(fh)
    try:
        return Outcome(plan=plan_route(route, params, **options))
    except USER_ERRORS as exc:
        return Outcome(error=STATUS_OF_KIND[exc.kind], message=str(exc))
    except Exception as exc:  # noqa: BLE001 - the node reports it and carries on
        return Outcome(error="internal", message=f"internal error on this route: "
                                                 f"{type(exc).__name__}: {exc}")


def main() -> None:
    os.nice(NICENESS)
    threading.Thread(target=_watch_parent, args=(os.getppid(),), daemon=True).start()
    from .. import plan  # noqa: F401 - the core's imports, before a job arrives

    # run as __main__ (python -m): the Outcome pickled must be the importable module's class
    from . import solve_worker

    job = sys.stdin.readline().strip()
    if not job:
        return
    outcome = solve_worker._run_job(job)
    tmp = f"{job}.tmp"
    with open(tmp, "wb") as fh:
        pickle.dump(outcome, fh)
    os.replace(tmp, f"{job}.out")


if __name__ == "__main__":
    main()
