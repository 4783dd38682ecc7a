"""Run one node as a process: Ctrl-C (SIGINT) or SIGTERM at any moment exits 0, quietly.

The console scripts enter here before anything heavy is imported. Until the node is built
(imports, rclpy.init, the node's constructor: nothing has been published or solved), a signal
exits at once; a solve process the planner started then exits by itself within 0.2 s. From
then on it only sets a flag: the spin loop, which wakes at least every SPIN_TIMEOUT, then
destroys the node (which stops its solve process) and shuts rclpy down, for at most
TEARDOWN_BUDGET. A second signal during
that exits at once. rclpy's own signal handlers are not installed, so no callback ever sees a
shut-down context. The process then ends with os._exit (exit code 0, or 2 for bad input).
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
import threading
import traceback

SPIN_TIMEOUT = 0.1  # s
TEARDOWN_BUDGET = 0.5  # s: after this the process exits even if DDS is still tearing down
SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _exit_now(signum, frame) -> None:
    os._exit(0)


def _on_signals(handler) -> None:
    for sig in SIGNALS:
        signal.signal(sig, handler)


def run_node(factory, args=None) -> None:
    """Create the node, spin until a signal, tear down; exit 2 with one line on bad input."""
    import rclpy
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from ..errors import InputError

    stop: list[int] = []
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor()
    node, code = None, 0
    try:
        node = factory()
        executor.add_node(node)
        _on_signals(lambda signum, frame: stop.append(signum))
        while not stop:
            executor.spin_once(timeout_sec=SPIN_TIMEOUT)
    except ExternalShutdownException:
        pass
    except (InputError, InvalidParameterTypeException, InvalidParameterValueException) as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    except Exception:  # noqa: BLE001 - a bug: show it, and still tear down
        traceback.print_exc()
        code = 1
    finally:
        _on_signals(_exit_now)
        done = threading.Event()
        threading.Thread(target=_teardown, args=(rclpy, executor, node, done),
                         daemon=True).start()
        done.wait(TEARDOWN_BUDGET)
    # skip the interpreter's finalisation (a collection over all of numpy, scipy and rclpy
    # that took seconds on a busy machine)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _teardown(rclpy, executor, node, done) -> None:
    """Destroy the node (the planner first kills its solve processes) and shut rclpy down."""
    executor.shutdown()
    if node is not None:
        node.destroy_node()
    rclpy.try_shutdown()
    done.set()


def _entry(module: str, name: str) -> None:
    _on_signals(_exit_now)
    run_node(getattr(importlib.import_module(module), name))


def planner() -> None:
    _entry("taxi_planner.ros.planner_node", "PlannerNode")


def mock_aircraft() -> None:
    _entry("taxi_planner.ros.mock_aircraft_node", "MockAircraftNode")


def route_publisher() -> None:
    _entry("taxi_planner.ros.route_publisher_node", "RoutePublisherNode")
