"""Run one node as a process: executor first, clean exit on SIGINT, one-line input errors."""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from ..errors import InputError


def run_node(factory, args=None) -> None:
    """Create the node inside the guarded block, so Ctrl-C at any moment exits cleanly."""
    rclpy.init(args=args)
    executor = SingleThreadedExecutor()
    node, code = None, 0
    try:
        node = factory()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if code:
        sys.exit(code)
