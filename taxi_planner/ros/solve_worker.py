"""Plans in a child process that can be stopped at any moment (no rclpy in the child).

`SolveProcess` runs `python -m taxi_planner.ros.solve_worker` in its own session (so a
terminal's Ctrl-C reaches only the node, which then stops it). The child lowers its priority,
imports the core, then waits for one job: a line on stdin naming a pickle of (RouteInput,
Params, plan_route's keyword arguments: start, arrive_by, warm). It writes the outcome,
("ok", Plan) or ("error", kind, message), to the job file + ".out" and exits. A new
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
from pathlib import Path

PARENT_POLL = 0.2  # s: the child exits this soon after its parent died
NICENESS = 10  # the solve yields the CPU to the node (its timers, a prompt exit on SIGINT)
# plan_status values of the core's error kinds (README, "The planner node")
STATUS_OF_KIND = {"input": "rejected", "infeasible": "infeasible", "verification": "failed"}


class SolveProcess:
    """One solve at a time in a child process; poll() from a timer, cancel() at any time."""

    def __init__(self):
        self._dir = tempfile.TemporaryDirectory(prefix="taxi_planner_")
        self._spare: subprocess.Popen | None = None
        self._busy: subprocess.Popen | None = None
        self._job: Path | None = None
        self._dying: list[subprocess.Popen] = []  # killed, not yet reaped
        self._count = 0
        self._spawn_spare()

    def _spawn_spare(self) -> None:
        self._spare = subprocess.Popen(
            [sys.executable, "-m", "taxi_planner.ros.solve_worker"], stdin=subprocess.PIPE,
            start_new_session=True, text=True)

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
        if self._spare is None or self._spare.poll() is not None:
            self._spawn_spare()
        self._busy, self._job, self._spare = self._spare, job, None
        self._busy.stdin.write(f"{job}\n")
        self._busy.stdin.close()
        self._spawn_spare()

    def poll(self):
        """None while solving; else the outcome tuple (and the child has exited)."""
        self._dying = [p for p in self._dying if p.poll() is None]
        if self._busy is None or self._busy.poll() is None:
            return None
        code, job = self._busy.returncode, self._job
        self._busy, self._job = None, None
        try:
            with open(f"{job}.out", "rb") as fh:
                return pickle.load(fh)
        except (OSError, pickle.UnpicklingError, EOFError):
            return ("error", "internal", f"internal error: the solve process exited with {code}")
        finally:
            for path in (job, Path(f"{job}.out")):
                path.unlink(missing_ok=True)

    def cancel(self) -> None:
        if self._busy is not None:
            self._stop(self._busy)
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


def _run_job(job: str) -> tuple:
    from ..errors import USER_ERRORS
    from ..plan import plan_route

    with open(job, "rb") as fh:
        route, params, options = pickle.load(fh)
    try:
        return ("ok", plan_route(route, params, **options))
    except USER_ERRORS as exc:
        return ("error", STATUS_OF_KIND[exc.kind], str(exc))
    except Exception as exc:  # noqa: BLE001 - the node reports it and carries on
        return ("error", "internal", f"internal error on this route: {type(exc).__name__}: "
                                     f"{exc}")


def main() -> None:
    os.nice(NICENESS)
    threading.Thread(target=_watch_parent, args=(os.getppid(),), daemon=True).start()
    from .. import plan  # noqa: F401 - the core's imports, before a job arrives
    job = sys.stdin.readline().strip()
    if not job:
        return
    outcome = _run_job(job)
    tmp = f"{job}.tmp"
    with open(tmp, "wb") as fh:
        pickle.dump(outcome, fh)
    os.replace(tmp, f"{job}.out")


if __name__ == "__main__":
    main()
