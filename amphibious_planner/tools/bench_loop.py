"""
``bench loop``: odometry -> cmd_vel latency of the real nodes over DDS on this machine.

The ``environment_detector``, ``dynamics_server`` and ``planner`` run as separate processes
(wall clock, the shipped YAML files, ``control_rate`` = the odometry rate).  This process
plays the robot: it publishes a pressure reading for the medium, a goal 50 m away, and at
the chosen rate a 10 000-point obstacle cloud and then an odometry message, and records
when each ``cmd_vel`` arrives.  The planner runs one cycle per odometry message
(``cycle_on_odometry``), so every odometry message must cause exactly one command before
the next one: the first ``cmd_vel`` after odometry i (and before i + 1) is its answer,
latency = arrival - publish, so DDS transport, deserialisation, the planner cycle and the
way back are all inside it.  Arrival is the time this process's DDS reader received the
command (the middleware's reception stamp, what a motor driver in C++ would see);
``callback_latency_*`` and ``callback_dropped_cycles`` use the moment this Python
process's callback ran instead, which adds its executor's 0.1-0.4 ms and any stall of this
process.  Both are on the wall clock (the reception stamp is), read as ns.  An odometry
message without an answer is a dropped cycle.  The publisher keeps its rate like a sensor
does: if this process is held up by more than half a period it starts the schedule again
from now instead of sending the missed messages in a burst (counted in
``late_publishes``), and its garbage collector is off while it measures.  CPU share =
CPU time of each process over the measured wall time (1.0 = one core), from
``/proc/<pid>/stat``; ``host_steal_ms`` is the time a hypervisor took the machine's CPUs
away during the measurement (``/proc/stat``), which shows up as stalls of tens of ms.
"""

import gc
import json
import os
import threading
import time
from typing import Dict, List, Optional, Tuple

import numpy as np

from .bench_step import make_scene
from .bringup import start_nodes, stop_nodes
from .common import confine_ros_to_this_machine, progress, write_csv

LOOP_NODES = ('environment_detector', 'dynamics_server', 'planner')
#: Pressure published for each medium: land = the surface pressure, water = 1 m deep.
PRESSURE_PA = {'land': 101325.0, 'water': 101325.0 + 1000.0 * 9.80665 * 1.0}


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process, s (Linux /proc)."""
    with open(f'/proc/{pid}/stat', 'r') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _steal_seconds() -> float:
    """CPU time the hypervisor took from this machine's CPUs (Linux /proc/stat), s."""
    try:
        with open('/proc/stat', 'r') as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return float('nan')


def measure(medium: str, rate_hz: float, cycles: int, points: int,
            scene, progress=None, warmup_timeout: float = 60.0, log=None) -> Dict:
    """Run one configuration; return its JSON-ready row (node output goes to ``log``)."""
    confine_ros_to_this_machine()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from geometry_msgs.msg import PoseStamped, Twist
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import FluidPressure, PointCloud2
    from std_msgs.msg import Header, String
    from ..nodes import qos
    from ..nodes.conversions import points_to_cloud, state_to_odom

    z = 0.0 if medium == 'land' else -1.0
    cloud_pts = scene(points, medium, 3) + np.array([0.0, 0.0, z])
    extra = {'planner': ['-p', f'control_rate:={rate_hz}']}
    procs = start_nodes('', '', 1.0, extra, nodes=LOOP_NODES, sim_time=False, log=log)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('bench_loop', context=context)
    arrivals: List[Tuple[int, int]] = []    # (DDS reception, callback), wall-clock ns
    status = {'value': ''}
    lock = threading.Lock()

    def on_cmd(_msg, info):
        t = time.time_ns()
        with lock:
            arrivals.append((info['received_timestamp'], t))

    seen = set()

    def on_status(msg):
        status['value'] = msg.data
        seen.add(msg.data)
    node.create_subscription(Twist, 'cmd_vel', on_cmd, qos.COMMAND)
    node.create_subscription(String, 'planner/status', on_status, 10)
    odom_pub = node.create_publisher(Odometry, 'odom', qos.SENSOR)
    cloud_pub = node.create_publisher(PointCloud2, 'obstacles', qos.SENSOR)
    pressure_pub = node.create_publisher(FluidPressure, 'pressure', qos.SENSOR)
    goal_pub = node.create_publisher(PoseStamped, 'goal_pose', 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()

    def stamp():
        return node.get_clock().now().to_msg()

    def send_inputs():
        cloud_pub.publish(points_to_cloud(cloud_pts, stamp(), 'odom'))
        odom_pub.publish(state_to_odom(np.array([0.0, 0.0, z]), 0.0, 0.0, 0.0, 0.0, stamp(),
                                       'odom', 'base_link'))

    def send_pressure():
        pressure_pub.publish(FluidPressure(fluid_pressure=PRESSURE_PA[medium],
                                           header=Header(stamp=stamp(), frame_id='base_link')))

    def send_context():
        send_pressure()
        goal = PoseStamped()
        goal.header.frame_id = 'odom'
        goal.header.stamp = stamp()
        goal.pose.position.x, goal.pose.position.z = 50.0, z
        goal.pose.orientation.w = 1.0
        goal_pub.publish(goal)

    period = 1.0 / rate_hz
    row: Dict = {'medium': medium, 'rate_hz': rate_hz, 'points': points}
    try:
        t_end = time.monotonic() + warmup_timeout
        while status['value'] not in ('tracking', 'escaping_local_minimum'):
            if time.monotonic() > t_end or any(p.poll() is not None for p in procs.values()):
                raise RuntimeError(f'planner never started tracking (status '
                                   f'{status["value"]!r}; exit codes '
                                   f'{ {n: p.poll() for n, p in procs.items()} })')
            send_context()
            send_inputs()
            time.sleep(period)
        for _ in range(int(rate_hz)):           # one second of steady state first
            send_inputs()
            time.sleep(period)
        # no pause here: 0.2 s without odometry plus one period reached odom_timeout
        # (0.25 s) at 20 Hz, and a loaded machine saw odometry_stale in the measurement
        cpu0 = {n: _cpu_seconds(p.pid) for n, p in procs.items()}
        cpu0['bench (publisher)'] = time.process_time()
        steal0 = _steal_seconds()
        with lock:
            arrivals.clear()
        seen.clear()
        sent = []
        late = 0
        gc.collect()
        gc.disable()        # this process's own collections must not delay a publish
        w0 = time.perf_counter()
        next_t = w0
        for i in range(cycles):
            now = time.perf_counter()
            if next_t > now:
                time.sleep(next_t - now)
            elif now - next_t > 0.5 * period:
                # this process was held up: keep the rate instead of sending a burst that
                # a 20 Hz sensor never would (and that the planner rightly thins)
                late += 1
                next_t = now
            if i % int(rate_hz) == 0:
                send_pressure()
            cloud_pub.publish(points_to_cloud(cloud_pts, stamp(), 'odom'))
            odom = state_to_odom(np.array([0.0, 0.0, z]), 0.0, 0.0, 0.0, 0.0, stamp(), 'odom',
                                 'base_link')
            sent.append(time.time_ns())     # the message is built: latency from publish()
            odom_pub.publish(odom)
            next_t += period
            if progress and i % 50 == 0:
                progress(i, cycles, f'loop {medium} {rate_hz:g} Hz')
        row['final_status'] = status['value']       # before the inputs stop
        row['late_publishes'] = late
        row['statuses'] = sorted(seen | {status['value']})
        time.sleep(max(0.3, 2 * period))
        wall = time.perf_counter() - w0
        cpu = {n: round((_cpu_seconds(p.pid) - cpu0[n]) / wall, 3) for n, p in procs.items()}
        cpu['bench (publisher)'] = round((time.process_time() - cpu0['bench (publisher)'])
                                         / wall, 3)
        with lock:
            got = np.array(arrivals, dtype=np.int64).reshape(-1, 2)
        sent_ns = np.array(sent, dtype=np.int64)
        row.update(_pair(sent_ns, np.sort(got[:, 0])))
        behind = _pair(sent_ns, np.sort(got[:, 1]))
        row.update({f'callback_{k}': behind[k] for k in (
            'dropped_cycles', 'latency_p50_ms', 'latency_p99_ms', 'latency_max_ms')})
        row['cpu_share'] = cpu
        # a virtual machine's CPUs can be taken away for tens of ms: that shows here
        row['host_steal_ms'] = round(1e3 * (_steal_seconds() - steal0), 1)
    finally:
        gc.enable()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        codes = stop_nodes(procs)
    row['exit_codes'] = codes
    return row


def _pair(sent: np.ndarray, got: np.ndarray) -> Dict:
    """
    Match each odometry publish with the first command before the next publish.

    :param sent: publish times, ns, increasing.
    :param got: command arrival times, ns, sorted (same clock).
    """
    bounds = np.append(sent[1:], np.inf)
    idx = np.searchsorted(got, sent)            # first arrival at or after each publish
    lat = []
    dropped = 0
    for i, k in enumerate(idx):
        if k < len(got) and got[k] < bounds[i]:
            lat.append(1e-6 * float(got[k] - sent[i]))
        else:
            dropped += 1
    a = np.array(lat) if lat else np.array([np.nan])
    return {'cycles': int(len(sent)), 'answered': len(lat), 'dropped_cycles': dropped,
            'commands_received': int(len(got)),
            'latency_p50_ms': round(float(np.nanpercentile(a, 50)), 3),
            'latency_p99_ms': round(float(np.nanpercentile(a, 99)), 3),
            'latency_max_ms': round(float(np.nanmax(a)), 3),
            'latency_mean_ms': round(float(np.nanmean(a)), 3)}


def run_loop(quick: bool, scene, out: str, progress=None, cycles: Optional[int] = None,
             media=('land', 'water')) -> Dict:
    """Run every configuration (10 and 20 Hz, land and water); return the suite result."""
    n = cycles or (150 if quick else 1000)
    configs = [(m, r) for m in (('land',) if quick else media) for r in (10.0, 20.0)]
    os.makedirs(out, exist_ok=True)
    log_path = os.path.join(out, 'loop_nodes.log')
    with open(log_path, 'w') as log:
        rows = [measure(m, r, n, 10_000, scene, progress, log=log) for m, r in configs]
    worst20 = [r for r in rows if r['rate_hz'] == 20.0]
    figures = {
        'latency_p99_ms_max': max(r['latency_p99_ms'] for r in rows),
        'callback_latency_p99_ms_max': max(r['callback_latency_p99_ms'] for r in rows),
        'dropped_cycles_20hz': sum(r['dropped_cycles'] for r in worst20),
        'planner_cpu_share_20hz_max': max(r['cpu_share']['planner'] for r in worst20),
    }
    return {'loop': rows, 'figures': figures, 'cycles_per_config': n, 'node_log': log_path}


__all__ = ['run_loop', 'measure']


def loop_suite(args) -> Dict:
    """Run the loop suite for ``bench``'s arguments; write its CSV and plot."""
    result = run_loop(args.quick, make_scene, args.out, progress, args.cycles)
    os.makedirs(args.out, exist_ok=True)
    rows = result['loop']
    csv_path = write_csv([{k: (v if not isinstance(v, dict) else json.dumps(v))
                           for k, v in r.items()} for r in rows],
                         os.path.join(args.out, 'loop.csv'))
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    labels = [f'{r["medium"]} {r["rate_hz"]:g} Hz' for r in rows]
    x = np.arange(len(rows))
    bars = (('latency_p50_ms', 'p50'), ('latency_p99_ms', 'p99'), ('latency_max_ms', 'max'),
            ('callback_latency_p99_ms', 'p99 at the Python callback'))
    for j, (key, name) in enumerate(bars):
        ax.bar(x + 0.2 * (j - 1.5), [r[key] for r in rows], 0.2, label=name,
               hatch='//' if key.startswith('callback') else None)
    ax.axhline(10.0, color='k', ls='--', lw=1, label='target p99 10 ms')
    ax.set_xticks(x)
    ax.set_xticklabels(labels)
    ax.set_ylabel('odometry -> cmd_vel latency [ms]')
    ax.set_title(f'bench loop: real nodes over DDS, 10 000-point clouds, '
                 f'{result["cycles_per_config"]} cycles each')
    ax.legend(fontsize=8)
    fig.tight_layout()
    png = os.path.join(args.out, 'loop_latency.png')
    fig.savefig(png, dpi=110)
    plt.close(fig)
    result['files'] = [csv_path, png, result['node_log']]
    return result
