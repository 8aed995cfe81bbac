"""
``bringup``: start the four nodes as separate processes, watch them, report, stop them.

    bringup [--world NAME|FILE] [--profile robot|ideal] [--namespace NS]
            [--until-goal] [--timeout S] [--real-time-factor F] [--plot OUT.png] [--json]
    bringup --no-sim [--use-sim-time] [--namespace NS] [--until-goal] [--timeout S] [--json]

Each node runs as its own process with the installed YAML file(s) and
``use_sim_time:=true`` (fish_sim publishes the clock).  bringup sends the world's goal on
``goal_pose``, prints progress, and at the end prints one JSON summary with the keys of
``simulate --json``.  With ``--profile robot`` (the default) the planner gets the
simulated sensor mounts (``sensor_transforms``) and half the world's goal tolerance (the
other half is the odometry's); the goal counts as reached when the planner says so and the
true position is within the world's tolerance.  Ctrl-C / SIGTERM are forwarded; every
child is stopped (SIGINT, then SIGTERM, then SIGKILL) and also dies with bringup if
bringup itself is killed; the exit status is non-zero if a child died.  DDS stays on this machine:
``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to LOCALHOST and, without ``ROS_DOMAIN_ID``, a
free-looking domain is picked and printed.

``--no-sim`` starts the three robot nodes only, for a companion computer whose own
sensor stack publishes odometry, obstacles or scans, pressure and goals: no simulator, no
goal sent, the wall clock (or /clock with ``--use-sim-time``); the same signal handling,
exit codes and JSON summary, with the fields only a simulator's truth can give left null.
"""

import ctypes
import json
import os
import signal
import subprocess
import sys
import time
from typing import Dict, List, Optional

from .common import (ArgumentParser, check_output_file, confine_ros_to_this_machine, fail,
                     load_world_arg, UsageError, write_plot)
from ..core.parameters import PARAMETER_FILES
from ..resources import config_path, world_path
from ..sim.profiles import PROFILES
from ..sim.sensors import ROBOT_SENSOR_TRANSFORMS

NODES = ('fish_sim', 'environment_detector', 'dynamics_server', 'planner')
ROBOT_NODES = NODES[1:]
#: Each node's shipped parameter files (the simulator's kinematic plant reads the limits).
PARAM_FILES = {'fish_sim': [PARAMETER_FILES['dynamics_server'][0]],
               **{node: [PARAMETER_FILES[node][0]] for node in ROBOT_NODES}}


def build_parser() -> ArgumentParser:
    """Build the command-line interface."""
    p = ArgumentParser(prog='bringup', description='Launch-free bring-up of the closed loop.')
    p.add_argument('--world', default=None, help='world (default: amphibious_demo)')
    p.add_argument('--profile', choices=PROFILES, default='robot',
                   help='simulation profile (default robot: MuJoCo, lidar and sonar, '
                        'drifting odometry; ideal: the kinematic model)')
    p.add_argument('--namespace', default='', help='namespace for the whole robot')
    p.add_argument('--no-sim', action='store_true',
                   help='start the three robot nodes only (environment_detector, '
                        'dynamics_server, planner), for a robot whose sensor stack publishes '
                        'odom, obstacles or scan, pressure and goal_pose; no world, no goal '
                        'sent; wall clock unless --use-sim-time')
    p.add_argument('--use-sim-time', action='store_true',
                   help='with --no-sim: the nodes run on /clock')
    p.add_argument('--until-goal', action='store_true',
                   help='stop once the planner reports goal_reached')
    p.add_argument('--timeout', type=float, default=None, metavar='S',
                   help='stop after this many wall-clock seconds')
    p.add_argument('--real-time-factor', type=float, default=1.0, metavar='F',
                   help='simulated seconds per wall second (default 1)')
    p.add_argument('--plot', metavar='OUT.png', default=None)
    p.add_argument('--record', metavar='FILE.mcap', default=None,
                   help='record every topic of the run to an MCAP file (Foxglove, ros2 bag '
                        'with MCAP storage); needs the mcap package')
    p.add_argument('--json', action='store_true', help='print only the JSON summary')
    p.add_argument('--node-arg', action='append', default=[], metavar='NODE:ARG',
                   help='extra ROS argument for one node, e.g. planner:-p dwa.horizon_s:=2.0 '
                        '(repeatable)')
    return p


def die_with_parent() -> None:
    """Child preexec: get SIGTERM when bringup dies, whatever killed it (Linux)."""
    os.setsid()
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except OSError:
        pass


def profile_arguments(profile: str, world_tolerance: float) -> Dict[str, List[str]]:
    """Return the per-node ROS arguments a simulation profile needs."""
    if profile != 'robot':
        return {'fish_sim': ['-p', 'profile:=ideal']}
    mounts = '[' + ', '.join(f"'{m}'" for m in ROBOT_SENSOR_TRANSFORMS) + ']'
    return {'fish_sim': ['-p', 'profile:=robot'],
            'planner': ['-p', f'sensor_transforms:={mounts}',
                        '-p', f'goal_tolerance:={0.5 * world_tolerance:.6g}']}


def namespace_arguments(namespace: str, own_clock: bool = True) -> List[str]:
    """
    Return the ROS arguments that put a node in ``namespace`` (none for the root).

    ``/tf`` and ``/tf_static`` move into the namespace, as in multi-robot tf setups.  With
    ``own_clock`` (bringup runs the simulator) the clock moves into the namespace too:
    ``/clock`` is remapped to ``<namespace>/clock`` for every node, fish_sim's publisher and
    the others' time sources alike, so several simulated robots share a domain without
    seeing each other's clocks jump.
    """
    ns = namespace.strip('/')
    if not ns:
        return []
    # tf too (where tf2_msgs imports): each robot's tree under its namespace
    return ['-r', f'__ns:=/{ns}', '-r', '/tf:=tf', '-r', '/tf_static:=tf_static'] + \
        (['-r', '/clock:=clock'] if own_clock else [])


def start_nodes(world: str, namespace: str, rtf: float, extra: Dict[str, List[str]],
                nodes=NODES, sim_time: bool = True, log=None,
                own_clock: Optional[bool] = None) -> Dict[str, subprocess.Popen]:
    """
    Start ``nodes`` as child processes (output to ``log``, a file, if given).

    :param own_clock: the simulator's clock is in the namespace (default: when ``nodes``
        holds the simulator).
    """
    procs = {}
    for name in nodes:
        cmd = node_command(name, [sys.executable, '-m', f'amphibious_planner.nodes.{name}'],
                           world, namespace, rtf, extra.get(name, []), sim_time,
                           own_clock='fish_sim' in nodes if own_clock is None else own_clock)
        procs[name] = subprocess.Popen(cmd, preexec_fn=die_with_parent, stdout=log,
                                       stderr=subprocess.STDOUT if log else None)
    return procs


def node_command(name: str, program: List[str], world: str, namespace: str, rtf: float,
                 extra: List[str], sim_time: bool = True, own_clock: bool = True) -> List[str]:
    """
    Return the command line of node ``name`` in a bring-up.

    :param program: what runs it (``python -m <module>``, or its installed executable).
    :param extra: ROS arguments appended last (so they win).
    """
    cmd = list(program) + ['--ros-args'] + namespace_arguments(namespace, own_clock=own_clock)
    for f in PARAM_FILES[name]:
        cmd += ['--params-file', config_path(f)]
    if name == 'fish_sim':
        cmd += ['-p', f'world:={world}', '-p', f'real_time_factor:={rtf}']
    elif sim_time:
        cmd += ['-p', 'use_sim_time:=true']
    return cmd + list(extra)


def stop_nodes(procs: Dict[str, subprocess.Popen], grace: float = 5.0) -> Dict[str, int]:
    """Stop every child: SIGINT, then SIGTERM, then SIGKILL; return their exit codes."""
    for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
        alive = [p for p in procs.values() if p.poll() is None]
        if not alive:
            break
        for p in alive:
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline and any(p.poll() is None for p in alive):
            time.sleep(0.05)
    return {n: p.wait() for n, p in procs.items()}


#: Restarts of one node before bringup ends the run, and the first back-off (doubling), s.
MAX_RESTARTS = 3
RESTART_BACKOFF_S = 1.0


class _Stop(Exception):
    pass


class Supervisor:
    """
    Restart the children that die, with back-off; give up on the simulator at once.

    A node that dies is started again after ``RESTART_BACKOFF_S`` (doubling with each of its
    restarts), at most ``MAX_RESTARTS`` times; the planner rides out a dynamics server or a
    detector that is away meanwhile (it keeps the last limits and the latched medium), and
    stops the robot while the planner itself is away (no command: the simulator's command
    timeout).  The simulator is the run: when it dies the run ends.
    """

    def __init__(self, procs: Dict[str, subprocess.Popen], start, say):
        self.procs = procs
        self._start = start
        self._say = say
        self.log: List[Dict] = []           # one entry per restart, for the summary
        self._count: Dict[str, int] = {}
        self._due: Dict[str, tuple] = {}    # name -> (restart time, exit code)

    def check(self, wall: float) -> Optional[str]:
        """Restart what is due; return why the run must end, or None."""
        for name, p in self.procs.items():
            if p.poll() is None or name in self._due:
                continue
            n = self._count.get(name, 0)
            if name == 'fish_sim' or n >= MAX_RESTARTS:
                return f'{name} exited with {p.returncode}' + (
                    f' after {n} restarts' if n else '')
            wait = RESTART_BACKOFF_S * 2 ** n
            self._due[name] = (wall + wait, p.returncode)
            self._say(f'bringup: {name} exited with {p.returncode}; restarting it in '
                      f'{wait:g} s ({n + 1} of {MAX_RESTARTS})')
        for name, (when, code) in list(self._due.items()):
            if wall >= when:
                del self._due[name]
                self.procs[name] = self._start(name)
                self._count[name] = self._count.get(name, 0) + 1
                self.log.append({'node': name, 'exit_code': code, 'at_wall_s': round(wall, 3)})
        return None


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of the ``bringup`` executable."""
    args = build_parser().parse_args(argv)
    try:
        if args.no_sim:
            for flag, given in (('--world', args.world is not None), ('--plot', args.plot),
                                ('--real-time-factor', args.real_time_factor != 1.0)):
                if given:
                    raise UsageError(f'{flag} needs the simulator: not with --no-sim')
        elif args.use_sim_time:
            raise UsageError('--use-sim-time goes with --no-sim (the simulator always '
                             'runs the nodes on its clock)')
        world = None if args.no_sim else load_world_arg(args.world)
        check_output_file('--plot', args.plot)
        record_topics = definitions = None
        if args.record:
            check_output_file('--record', args.record, ('.mcap',))
            try:
                import mcap  # noqa: F401
            except ImportError:
                raise UsageError("--record needs the 'mcap' package: pip install mcap") \
                    from None
            from .recording import RecordingError, run_topics, topic_definitions
            try:
                record_topics = run_topics(world is not None)
                definitions = topic_definitions(record_topics)
            except RecordingError as e:
                raise UsageError(f'--record: {e}') from None
        if args.timeout is not None and not args.timeout > 0:
            raise UsageError('--timeout must be > 0')
        if not 0.01 <= args.real_time_factor <= 100.0:
            raise UsageError('--real-time-factor must be in [0.01, 100]')
        extra: Dict[str, List[str]] = {}
        for item in args.node_arg:
            node, _, arg = item.partition(':')
            nodes = ROBOT_NODES if args.no_sim else NODES
            if node not in nodes or not arg:
                raise UsageError(f'--node-arg {item!r}: expected NODE:ARG with NODE in '
                                 f'{", ".join(nodes)}')
            extra.setdefault(node, []).extend(arg.split())
        if world is not None:
            for node, arg in profile_arguments(args.profile, world.goal_tolerance).items():
                extra[node] = arg + extra.get(node, [])  # --node-arg comes last and wins
    except UsageError as e:
        fail('bringup', e)
    confine_ros_to_this_machine()
    say = (lambda *a: None) if args.json else (lambda *a: print(*a, flush=True))
    what = 'the robot nodes only (no simulator), ' + \
        ('sim time' if args.use_sim_time else 'wall clock') if world is None else \
        f'world {world.name}, profile {args.profile}'
    say(f'bringup: {what}, ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}, '
        f'discovery {os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]}, '
        f'namespace {args.namespace or "/"}')

    # rclpy only after the environment is settled.
    import rclpy
    from .monitor import Monitor

    stop_reason = {'why': None}

    def on_signal(signum, _frame):
        stop_reason['why'] = signal.Signals(signum).name
        raise _Stop()
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}

    procs: Dict[str, subprocess.Popen] = {}
    sim_time = world is not None or args.use_sim_time
    rclpy.init(args=['--ros-args', '-p', f'use_sim_time:={str(sim_time).lower()}'] +
               namespace_arguments(args.namespace, own_clock=world is not None))
    monitor = Monitor(world, None if world is None else args.profile)
    recorder = None
    supervisor = None
    t_start = time.monotonic()
    died = None
    try:
        if args.record:
            from .recording import Recorder
            recorder = Recorder(monitor, args.record, record_topics, definitions)

        def start(names):
            return start_nodes(world_path(args.world), args.namespace, args.real_time_factor,
                               extra, nodes=names, sim_time=sim_time,
                               own_clock=world is not None)
        procs = start(ROBOT_NODES if world is None else NODES)
        supervisor = Supervisor(procs, lambda name: start((name,))[name], say)
        last_report = 0.0
        while True:
            rclpy.spin_once(monitor, timeout_sec=0.05)
            monitor.send_goal_if_due()
            wall = time.monotonic() - t_start
            died = supervisor.check(wall)
            if died:
                raise _Stop()
            if wall - last_report >= 5.0:
                last_report = wall
                say(monitor.progress_line(wall))
            if args.until_goal and monitor.goal_judged():
                stop_reason['why'] = 'goal reached'
                break
            if args.timeout is not None and wall > args.timeout:
                stop_reason['why'] = 'timeout'
                break
    except _Stop:
        pass
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        codes = stop_nodes(procs) if procs else {}
        wall = time.monotonic() - t_start
        summary = monitor.summary(wall, died or stop_reason['why'] or 'stopped')
        summary['restarts'] = supervisor.log if supervisor is not None else []
        if recorder is not None:
            summary['recording'] = {'file': args.record, 'messages': recorder.close()}
        rclpy.get_global_executor().shutdown(timeout_sec=1.0)   # releases its handles
        monitor.destroy_node()
        rclpy.try_shutdown()

    def plot():
        from .plotting import plot_run
        plot_run(world, monitor.as_result(summary), args.plot)
    plotted = write_plot(summary, args.plot, plot)
    summary['exit_codes'] = codes
    say(f'bringup: {summary["status"]}; children exited with {codes}')
    print(json.dumps(summary), flush=True)
    clean = all(c in (0, -signal.SIGINT, -signal.SIGTERM) for c in codes.values())
    if not plotted:
        sys.stderr.write(f'bringup: error: could not write the plot {summary["plot_error"]}\n')
    return 1 if died or not clean or not plotted else 0


if __name__ == '__main__':
    sys.exit(main())
