"""
Closed loop over DDS: the four installed executables as separate processes, sim time.

A recorder node in the test process (its own Context, same private domain) sends the goal
and records cmd_vel, medium, the dynamics server's active limits (parameter events), the
planner status and the simulator's ground truth.
"""

import json
import math
import subprocess
import time

from amphibious_planner.nodes import qos
from amphibious_planner.resources import config_path
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
import pytest
from rcl_interfaces.msg import ParameterEvent
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import qos_profile_parameter_events
from ros_harness import executable, fresh_domain, InProcess, Processes, ros_env
from std_msgs.msg import String

RTF = 4.0
LIMIT_KEYS = ('max_speed', 'min_speed', 'max_yaw_rate', 'max_heave_speed')


class Recorder:
    """Everything a test needs to judge a run, recorded with simulated time."""

    def __init__(self, ros: InProcess, ns: str, goal):
        self.node = ros.add(rclpy.create_node('recorder', namespace=ns, context=ros.context,
                                              parameter_overrides=[Parameter(
                                                  'use_sim_time', Parameter.Type.BOOL,
                                                  True)]))
        n = self.node
        self.ns = ns
        self.goal = goal
        self.cmds, self.media, self.statuses, self.limits = [], [], [], []
        self.truth = {}
        self.odom_t = []
        self.active = {}
        n.create_subscription(Twist, 'cmd_vel', self._on_cmd, qos.COMMAND)
        n.create_subscription(String, 'medium', lambda m: self.media.append(m.data),
                              qos.LATCHED)
        n.create_subscription(String, 'planner/status', self._on_status, 10)
        n.create_subscription(DiagnosticArray, 'diagnostics', self._on_diag, 50)
        n.create_subscription(Odometry, 'odom', lambda m: self.odom_t.append(self.now()),
                              qos.SENSOR)
        n.create_subscription(ParameterEvent, '/parameter_events', self._on_params,
                              qos_profile_parameter_events)
        self.goal_pub = n.create_publisher(PoseStamped, 'goal_pose', 10)

    def now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def send_goal(self):
        msg = PoseStamped()
        msg.header.frame_id = 'odom'
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = self.goal
        msg.pose.orientation.w = 1.0
        self.goal_pub.publish(msg)

    def _on_cmd(self, m: Twist):
        self.cmds.append((self.now(), m, dict(self.active), self.media[-1] if self.media
                          else 'unknown', self.statuses[-1] if self.statuses else ''))

    def _on_status(self, m: String):
        self.statuses.append(m.data)

    def _on_diag(self, m: DiagnosticArray):
        for st in m.status:
            if st.name.endswith('ground_truth'):
                self.truth = {kv.key: kv.value for kv in st.values}

    def _on_params(self, m: ParameterEvent):
        if not m.node.endswith('/dynamics_server') or not m.node.startswith(self.ns):
            return
        for p in list(m.changed_parameters) + list(m.new_parameters):
            if p.name.startswith('active.') and p.name[7:] in LIMIT_KEYS:
                self.active[p.name[7:]] = p.value.double_value
        self.limits.append((self.now(), dict(self.active)))


def start_loop(tmp_path, env, ns='', world='amphibious_demo', fish_args=(), rtf=RTF):
    procs = Processes(env)
    remap = ['-r', f'__ns:=/{ns}'] if ns else []
    files = {'fish_sim': ['dynamics.yaml'], 'environment_detector':
             ['environment_detector.yaml'], 'dynamics_server': ['dynamics.yaml'],
             'planner': ['planner.yaml']}
    for name, yamls in files.items():
        argv = [executable(name), '--ros-args'] + remap
        for y in yamls:
            argv += ['--params-file', config_path(y)]
        if name == 'fish_sim':
            argv += ['-p', f'world:={world}', '-p', f'real_time_factor:={rtf}',
                     *fish_args]
        else:
            argv += ['-p', 'use_sim_time:=true']
        procs.start(name, argv, str(tmp_path))
    return procs


def run_until(ros, rec, procs, predicate, wall_timeout):
    deadline = time.monotonic() + wall_timeout
    last_goal = 0.0
    while time.monotonic() < deadline:
        ros.executor.spin_once(timeout_sec=0.02)
        if time.monotonic() - last_goal > 1.0 and (not rec.statuses or
                                                   rec.statuses[-1] == 'no_goal'):
            rec.send_goal()
            last_goal = time.monotonic()
        dead = {n: c for n, c in procs.alive().items() if c is not None}
        assert not dead, f'children died: {dead}\n' + '\n'.join(
            procs.tail(n) for n in dead)
        if predicate():
            return True
    return False


@pytest.fixture
def loop(tmp_path):
    domain = fresh_domain()
    env = ros_env(domain)
    ros = InProcess(domain)
    started = []

    def start(ns='', fish_args=(), rtf=RTF):
        procs = start_loop(tmp_path, env, ns, fish_args=fish_args, rtf=rtf)
        started.append(procs)
        return procs
    yield ros, start
    for p in started:
        codes = p.kill_all()
        assert all(c in (0, -2) for c in codes.values()), codes
    ros.close()


def within(cmd: Twist, lim: dict, medium: str) -> bool:
    eps = 1e-6
    return (lim['min_speed'] - eps <= cmd.linear.x <= lim['max_speed'] + eps
            and abs(cmd.angular.z) <= lim['max_yaw_rate'] + eps
            and abs(cmd.linear.z) <= lim['max_heave_speed'] + eps
            and (medium != 'land' or cmd.linear.z == 0.0))


def test_demo_world_closed_loop(loop):
    ros, start = loop
    procs = start()
    rec = Recorder(ros, '', (12.0, 4.0, -1.5))
    reached = run_until(ros, rec, procs, lambda: 'goal_reached' in rec.statuses, 150)
    assert reached, (rec.statuses[-5:], rec.truth, procs.tail('planner'))
    ros.spin_for(1.5)                                   # collect what follows the goal

    media = [m for m in rec.media if m != 'unknown']
    assert media == ['land', 'water'], rec.media
    assert rec.truth['collisions'] == '0' and float(rec.truth['min_clearance_m']) > 0.0
    assert len(rec.cmds) > 500
    blend_cmds = 0
    for i, (t, cmd, lim, medium, status) in enumerate(rec.cmds):
        values = [cmd.linear.x, cmd.linear.y, cmd.linear.z, cmd.angular.x, cmd.angular.y,
                  cmd.angular.z]
        assert all(math.isfinite(v) for v in values)
        assert cmd.linear.y == cmd.angular.x == cmd.angular.y == 0.0
        if len(lim) < len(LIMIT_KEYS):
            continue
        # The planner may act on the set just before the one the recorder saw last.
        prev = [lm for (tl, lm) in rec.limits if tl <= t and len(lm) == len(LIMIT_KEYS)]
        candidates = [lim] + prev[-3:]
        assert any(within(cmd, c, medium) for c in candidates), (t, cmd, lim, medium)
        blend_cmds += 0.13 < lim['max_speed'] < 0.23
    assert blend_cmds > 0                                # some commands during the blend
    after = [c for (t, c, _, _, s) in rec.cmds if s == 'goal_reached']
    assert after and all(c.linear.x == 0.0 and c.angular.z == 0.0 and c.linear.z == 0.0
                         for c in after)


def test_odometry_loss_stops_within_one_period_and_resumes(loop):
    ros, start = loop
    # 2x real time: the latency is judged in simulated time, and on a loaded 2-core machine
    # a planner cycle can lag the simulator by tens of milliseconds at 4x
    procs = start(rtf=2.0)
    rec = Recorder(ros, '', (12.0, 4.0, -1.5))
    assert run_until(ros, rec, procs, lambda: rec.statuses[-3:] == ['tracking'] * 3 and
                     rec.now() > 15.0, 90)
    client = AsyncParameterClient(rec.node, 'fish_sim')
    assert client.wait_for_services(timeout_sec=10.0)
    fut = client.set_parameters([Parameter('publish_odom', Parameter.Type.BOOL, False)])
    assert ros.spin_until(fut.done, timeout=5.0)
    n_odom = len(rec.odom_t)
    assert ros.spin_until(lambda: len(rec.odom_t) == n_odom, timeout=2.0)
    ros.spin_for(0.5)
    t_last = rec.odom_t[-1]
    assert ros.spin_until(lambda: rec.now() > t_last + 2.0, timeout=10.0)
    # planner: odom_timeout 0.5 s at 10 Hz -> zero within 0.5 s + one 0.1 s period
    stopped = [t for (t, c, _, _, s) in rec.cmds
               if t > t_last and s == 'odometry_stale' and c.linear.x == 0.0]
    assert stopped and stopped[0] - t_last <= 0.5 + 0.1 + 0.15, (stopped[:3], t_last)
    moving_after = [c for (t, c, _, _, _) in rec.cmds if t > t_last + 0.65]
    assert moving_after and all(c.linear.x == 0.0 and c.angular.z == 0.0
                                for c in moving_after)
    fut = client.set_parameters([Parameter('publish_odom', Parameter.Type.BOOL, True)])
    assert ros.spin_until(fut.done, timeout=5.0)
    t_back = rec.now()
    assert ros.spin_until(lambda: any(t > t_back and c.linear.x > 0.0
                                      for (t, c, _, _, _) in rec.cmds), timeout=20.0)


def test_namespaced_bringup_reaches_goal(tmp_path):
    env = ros_env(fresh_domain())
    out = subprocess.run([executable('bringup'), '--namespace', 'fish1', '--until-goal',
                          '--real-time-factor', str(RTF), '--timeout', '150', '--json'],
                         capture_output=True, text=True, env=env, timeout=240)
    assert out.returncode == 0, out.stderr[-3000:]
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary['reached'] and not summary['collided']
    assert summary['medium_switches'] == 1 and summary['min_clearance_m'] > 0.0
    assert set(summary['exit_codes'].values()) == {0}
    # the nodes really were under /fish1 (rclpy names their loggers ns.node)
    for node in ('planner', 'fish_sim', 'environment_detector'):
        assert f'[fish1.{node}]' in out.stderr, node
