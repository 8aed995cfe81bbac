"""
The one ``main`` of every node: the Jazzy spin and shutdown idiom (ros2/demos talker).

A node may define ``stop()`` (publish a last zero command, say) which runs before it is
destroyed; a node that cannot start raises SystemExit with a one-line reason.  An error
that surfaces from rclpy after a signal has shut the context down is a clean stop.
"""

from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def run(make_node: Callable[[], Node], args=None) -> None:
    """Initialise rclpy, spin the node until Ctrl-C or shutdown, clean up."""
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: B902 - decided below
        # A signal shuts the context down under the executor; a message being taken at
        # that instant raises from inside rclpy instead of ExternalShutdownException.
        # After shutdown that is a clean stop; while running it is a real failure.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            stop = getattr(node, 'stop', None)
            if stop is not None:
                try:
                    stop()
                except Exception:  # noqa: B902 - the context may already be shut down
                    pass
            node.destroy_node()
        rclpy.try_shutdown()
