"""The one ``main()`` every executable of the graph uses (rclpy Jazzy conventions).

A node constructor raises ``ValueError`` (or rclpy's parameter exceptions) for a user mistake:
a bad parameter or world file. That is reported as one line on stderr and exit status 2,
never as a traceback; the process exits 0 after a normal shutdown (SIGINT, SIGTERM).
"""
from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterException)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

EXIT_CONFIG_ERROR = 2
USER_ERRORS = (ValueError, ParameterException, InvalidParameterTypeException,
               InvalidParameterValueException)


def run_node(factory: Callable[[], Node], name: str, args: list[str] | None = None) -> int:
    """Initialise rclpy, build the node with ``factory`` and spin it until shutdown."""
    # rclpy's default signal handlers turn SIGINT and SIGTERM into a context shutdown, which
    # ends spin() with ExternalShutdownException (KeyboardInterrupt for SIGINT).
    rclpy.init(args=args)
    node = None
    try:
        try:
            node = factory()
        except USER_ERRORS as exc:
            print(f'{name}: error: {exc}', file=sys.stderr, flush=True)
            return EXIT_CONFIG_ERROR
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
