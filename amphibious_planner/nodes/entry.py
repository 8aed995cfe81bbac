"""
The one ``main`` of every node: the Jazzy spin and shutdown idiom (ros2/demos talker).

A node may define ``stop()`` (publish a last zero command, say) which runs before it is
destroyed; a node that cannot start raises SystemExit with a one-line reason.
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
