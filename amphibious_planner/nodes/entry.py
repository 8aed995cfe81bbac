"""
The one ``main`` of every node: spin until SIGINT/SIGTERM, then stop with the context alive.

rclpy's own signal handlers shut the context down the instant a signal arrives, so a
node's last word (the planner's zero Twist) could no longer be published.  Here rclpy is
initialised without them; SIGINT and SIGTERM set a flag that the spin loop (which wakes
every :data:`SPIN_PERIOD_S`) checks, ``stop()`` runs while the context is still valid,
then the node is destroyed and rclpy shut down.  A node that cannot start raises
SystemExit with a one-line reason.

Once the node is built, the objects that exist are moved out of the garbage collector's
reach (``gc.freeze``), so a full collection no longer costs a cycle 10-15 ms.

A node whose loop must never wait on a subscriber (the planner) asks Fast DDS to publish
asynchronously (``RMW_FASTRTPS_PUBLICATION_MODE``, unless the environment sets it).  By
default Fast DDS sends in the publishing thread, and a send to a subscriber whose process
is frozen (SIGSTOP, a debugger, a frozen cgroup) at a moment its shared-memory port's lock
is held waits out that lock's 1 s timeout, and the whole executor with it, the
steady-clock watchdog included (a stop published up to 1 s late).  Asynchronous,
``publish`` hands the message to Fast DDS's sending thread and returns; other middlewares
ignore the variable.  The nodes that publish large clouds stay synchronous: for them the
hand-over cost latency.

Three debugging aids that cost nothing while the node runs: ``kill -USR1 <pid>`` prints the
stack of every thread, a stop that takes longer than :data:`SLOW_STOP_S` (a DDS participant
that will not go away) prints them too instead of hanging silently, and so does a crash
inside a compiled library (SIGSEGV, SIGABRT: Fast DDS's participant deletion can fault when
another process on the host was killed a moment before; docs/design.md, "Known limits").
"""

import faulthandler
import gc
import os
import signal
import sys
from typing import Callable

import rclpy
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

SPIN_PERIOD_S = 0.1
SLOW_STOP_S = 4.0
PUBLICATION_MODE_ENV = 'RMW_FASTRTPS_PUBLICATION_MODE'


class _StopRequest:
    """
    The signal that asked this process to stop; the spin loop polls it.

    (Raising from the handler instead would land inside rclpy's message conversion and
    surface as a RuntimeError.)
    """

    signal = None

    @classmethod
    def handler(cls, signum, _frame) -> None:
        cls.signal = signum


def run(make_node: Callable[[], Node], args=None, publish_async: bool = False) -> None:
    """
    Initialise rclpy, spin the node until SIGINT/SIGTERM or shutdown, clean up.

    ``publish_async``: ask Fast DDS for its asynchronous publication mode (see above).
    """
    faulthandler.enable(all_threads=True)
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    if publish_async:
        os.environ.setdefault(PUBLICATION_MODE_ENV, 'ASYNCHRONOUS')
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _StopRequest.handler)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    try:
        try:
            node = make_node()
        except (ParameterException, NameValidationException) as e:
            # a bad -p value or name on the command line: one line, not a traceback
            raise SystemExit(f'{os.path.basename(sys.argv[0])}: {e}') from None
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        # Everything built so far (rclpy, numpy, scipy, the node: ~59 000 objects) lives
        # as long as the process; a full collection walking it took 10-15 ms, in the
        # middle of some cycle.  Frozen, later collections only walk what is new.
        gc.collect()
        gc.freeze()
        while rclpy.ok() and _StopRequest.signal is None:
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    except ExternalShutdownException:
        pass
    finally:
        faulthandler.dump_traceback_later(SLOW_STOP_S, exit=False, file=sys.stderr)
        # a second signal while stopping must not cut the stop short
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        if node is not None:
            # The executor's pending wait keeps its entities' handles in use, and
            # destroy_node() waits for them forever (seen: a fish_sim stuck there at
            # SIGINT): shut the executor down before destroying the node.
            steps = [getattr(node, 'stop', None)]
            if executor is not None:
                steps.append(lambda: executor.shutdown(timeout_sec=1.0))
            steps.append(node.destroy_node)
            for step in filter(None, steps):
                try:
                    step()
                except Exception as e:  # noqa: B902 - report, and go on stopping
                    print(f'{node.get_name()}: on stop: {type(e).__name__}: {e}',
                          file=sys.stderr)
        rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
