"""
Test harness for ROS tests: isolated DDS domains, in-process contexts, child processes.

Every test process runs with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a domain of
its own (chosen from the pid, so parallel runs do not cross-talk); closed-loop tests get a
fresh domain each.  Child processes are started in their own session with a parent-death
signal and are always killed by the fixture that started them.
"""

import contextlib
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from typing import Callable, Dict, List, Optional

from amphibious_planner.tools.bringup import die_with_parent
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

_RNG = random.Random(os.getpid() ^ int(time.time()))
_USED = set()


def fresh_domain() -> int:
    """Return a ROS domain id not used before by this test process."""
    while True:
        d = _RNG.randint(1, 200)
        if d not in _USED:
            _USED.add(d)
            return d


def proc_status(pid: int, key: str) -> Optional[str]:
    """Return field ``key`` of ``/proc/<pid>/status`` (its first word), or None."""
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith(key + ':'):
                return line.split()[1]
    return None


def ros_env(domain: int) -> Dict[str, str]:
    """Return the environment of a child process confined to this machine and domain."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain)
    env.pop('ROS_STATIC_PEERS', None)
    return env


def _ament_executable(name: str) -> Optional[str]:
    """Find ``lib/amphibious_planner/<name>`` through the ament index (an install space)."""
    from ament_index_python.packages import get_package_prefix, PackageNotFoundError
    try:
        prefix = get_package_prefix('amphibious_planner')
    except (PackageNotFoundError, ValueError):
        return None
    path = os.path.join(prefix, 'lib', 'amphibious_planner', name)
    return path if os.access(path, os.X_OK) else None


def executable(name: str) -> str:
    """
    Return the console script ``name``.

    Beside this interpreter (a venv), in the ament index's ``lib/amphibious_planner``
    (``colcon test`` from an install space), or on PATH, in that order.
    """
    path = os.path.join(os.path.dirname(sys.executable), name)
    if os.path.exists(path):
        return path
    found = _ament_executable(name) or shutil.which(name)
    assert found, f'executable {name} is not installed'
    return found


class Processes:
    """Children started by one fixture; :meth:`kill_all` ends every one of them."""

    def __init__(self, env: Dict[str, str]):
        self.env = env
        self.procs: Dict[str, subprocess.Popen] = {}
        self.logs: Dict[str, str] = {}

    def start(self, name: str, argv: List[str], log_dir: str) -> subprocess.Popen:
        log = os.path.join(log_dir, f'{name}.log')
        restart = name in self.procs
        self.logs[name] = log
        self.argv = getattr(self, 'argv', {})
        self.argv[name] = (argv, log_dir)
        fh = open(log, 'ab' if restart else 'wb')
        p = subprocess.Popen(argv, env=self.env, stdout=fh, stderr=subprocess.STDOUT,
                             preexec_fn=die_with_parent)
        fh.close()
        self.procs[name] = p
        return p

    def kill(self, name: str, sig: int = signal.SIGKILL, timeout: float = 5.0) -> int:
        """Send ``sig`` to one child (its whole session) and wait for it to end."""
        p = self.procs[name]
        with contextlib.suppress(ProcessLookupError):
            os.killpg(p.pid, sig)
        return p.wait(timeout=timeout)

    def restart(self, name: str) -> subprocess.Popen:
        """Start ``name`` again with the same command line (log appended)."""
        argv, log_dir = self.argv[name]
        return self.start(name, argv, log_dir)

    def alive(self) -> Dict[str, Optional[int]]:
        return {n: p.poll() for n, p in self.procs.items()}

    def kill_all(self, grace: float = 10.0) -> Dict[str, int]:
        # SIGUSR1 makes a node that did not stop print its threads' stacks to its log
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGUSR1, 1.0),
                          (signal.SIGKILL, 3.0)):
            alive = [p for p in self.procs.values() if p.poll() is None]
            for p in alive:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, sig)
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(p.poll() is None for p in alive):
                time.sleep(0.05)
        return {n: p.wait() for n, p in self.procs.items()}

    def tail(self, name: str, n: int = 30) -> str:
        with open(self.logs[name], 'rb') as f:
            return b''.join(f.readlines()[-n:]).decode(errors='replace')


class InProcess:
    """One rclpy Context with its own executor, for in-process node tests."""

    def __init__(self, domain: int, use_sim_time: bool = True):
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 5.0,
                   step: Optional[Callable[[], None]] = None) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if step is not None:
                step()
            self.executor.spin_once(timeout_sec=0.01)
            if predicate():
                return True
        return predicate()

    def spin_for(self, seconds: float, step: Optional[Callable[[], None]] = None) -> None:
        self.spin_until(lambda: False, timeout=seconds, step=step)

    def close(self):
        self.executor.shutdown()        # first: its pending wait keeps handles in use
        for n in self.nodes:
            n.destroy_node()
        rclpy.shutdown(context=self.context)
