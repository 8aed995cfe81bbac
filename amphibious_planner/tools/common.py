"""
Shared command-line plumbing of the offline tools: config loading and error exits.

Exit status 2 with one line on stderr for anything the user gave wrong (world file,
parameter file, argument), as the README documents for ``simulate``.
"""

import argparse
import csv
import os
import random
import sys
from typing import Any, Callable, Dict, List, NoReturn, Optional

from ..core.config import load_section, planner_config, planner_problems
from ..core.parameters import PARAMETER_FILES
from ..resources import config_path, world_path
from ..sim.world import load_world, World, WorldError


class UsageError(Exception):
    """A user mistake: reported on one line, exit status 2."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse that reports errors on one line with exit status 2."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f'{self.prog}: error: {message}\n')
        sys.exit(2)


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """--params / --dynamics / --detector: the YAML files the nodes load too."""
    parser.add_argument('--params', metavar='FILE', default=None,
                        help='planner parameter YAML (default: the installed '
                             'config/planner.yaml)')
    parser.add_argument('--dynamics', metavar='FILE', default=None,
                        help='dynamics parameter YAML (default: config/dynamics.yaml)')
    parser.add_argument('--detector', metavar='FILE', default=None,
                        help='detector parameter YAML (default: '
                             'config/environment_detector.yaml)')


def shipped_section(node: str, path: Optional[str] = None) -> Dict[str, Any]:
    """Return ``node``'s parameter section from ``path``, or from its shipped file."""
    return load_section(path or config_path(PARAMETER_FILES[node][0]), node)


def load_configs(args: argparse.Namespace) -> Dict[str, Dict[str, Any]]:
    """Resolve the three parameter sections, raising UsageError on a bad file."""
    try:
        out = {'planner': shipped_section('planner', args.params),
               'dynamics': shipped_section('dynamics_server', args.dynamics),
               'detector': shipped_section('environment_detector', args.detector)}
    except ValueError as e:
        raise UsageError(str(e)) from None
    problem = planner_problems(planner_config(out['planner']))
    if problem:
        raise UsageError(f'planner parameters: {problem}')
    return out


def load_world_arg(name: Optional[str]) -> World:
    """Load ``--world`` (a path or a shipped world's name), raising UsageError."""
    try:
        return load_world(world_path(name))
    except WorldError as e:
        raise UsageError(str(e)) from None


PLOT_FORMATS = ('.png', '.svg', '.pdf')


def check_output_file(option: str, path: Optional[str], suffixes=PLOT_FORMATS) -> None:
    """
    Refuse an output file before the run, not after it.

    :raises UsageError: unless ``path``'s folder exists and its name ends in one of
        ``suffixes``.
    """
    if not path:
        return
    if not path.lower().endswith(tuple(suffixes)):
        raise UsageError(f'{option} {path}: the file name must end in '
                         f'{", ".join(suffixes)}')
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise UsageError(f'{option} {path}: folder {folder} does not exist')
    if tuple(suffixes) == PLOT_FORMATS:
        require_matplotlib(option)


def require_matplotlib(what: str) -> None:
    """
    Refuse a plot before the run when matplotlib is missing (a robot install).

    :raises UsageError: naming how to install it.
    """
    try:
        import matplotlib  # noqa: F401 - only whether it imports
    except ImportError:
        raise UsageError(f'{what}: plots need matplotlib: pip install '
                         "'amphibious_planner[tools]' or apt install python3-matplotlib") \
            from None


def write_plot(summary: Dict[str, Any], path: Optional[str], write: Callable[[], None]) -> bool:
    """
    Write the run's plot after the run without losing the run if that fails.

    :param write: writes ``path``; any error it raises is kept in ``summary['plot_error']``
        (the summary is still printed, the program exits non-zero) instead of escaping.
    :return: False when writing failed.
    """
    if not path:
        return True
    try:
        write()
    except Exception as e:  # noqa: B902 - a full disk or a plotting fault: the run is kept
        summary['plot_error'] = f'{path}: {type(e).__name__}: {e}'
        return False
    summary['plot'] = path
    return True


def fail(prog: str, error: Exception) -> NoReturn:
    """Print ``prog: error: ...`` on one line and exit 2."""
    message = ' '.join(str(error).split())
    sys.stderr.write(f'{prog}: error: {message}\n')
    sys.exit(2)


def confine_ros_to_this_machine() -> None:
    """
    Keep DDS on this machine before rclpy starts: what the environment does not set.

    ``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to LOCALHOST and ``ROS_DOMAIN_ID`` to a
    random domain in 20..200 (two runs side by side then rarely meet).
    """
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if 'ROS_DOMAIN_ID' not in os.environ:
        os.environ['ROS_DOMAIN_ID'] = str(random.randint(20, 200))


def progress(i: int, n: int, label: str, quiet: bool = False) -> None:
    """Show ``i`` of ``n`` done on stderr: a redrawn bar, or a line per 10 % in a log."""
    if quiet:
        return
    if not sys.stderr.isatty():
        # a log, not a terminal: one line per 10 % instead of a redrawn bar
        if n and (i == n or i * 10 // n != (i - 1) * 10 // n):
            sys.stderr.write(f'bench: {i}/{n} {label}\n')
        return
    width = 30
    done = int(width * i / max(n, 1))
    sys.stderr.write(f'\r[{"#" * done}{"." * (width - done)}] {i}/{n} {label:40s}')
    sys.stderr.flush()
    if i == n:
        sys.stderr.write('\n')


def write_csv(rows: List[Dict], path: str) -> str:
    """Write rows of one table (the keys of the first are the columns); return the path."""
    with open(path, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    return path
