"""
Closed-loop harness: the installed executables as separate processes over DDS, sim time.

A recorder node in the test process (its own Context, same private domain) sends the goal
and records cmd_vel, medium, the dynamics server's active limits (parameter events), the
planner status, diagnostics and the simulator's ground truth.
"""

import os
import time

from amphibious_planner.nodes import diagnostics, qos
from amphibious_planner.resources import world_path
from amphibious_planner.sim.world import load_world
from amphibious_planner.tools.bringup import (namespace_arguments, node_command, NODES,
                                              profile_arguments)
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterEvent
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_parameter_events
from ros_harness import executable, fresh_domain, InProcess, Processes, ros_env
from std_msgs.msg import String

RTF = 4.0
#: a one-minute land-to-water world for tests about the graph, not the planning
SHORT_CROSSING = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'worlds',
                              'short_crossing.yaml')
LIMIT_KEYS = ('max_speed', 'min_speed', 'max_yaw_rate', 'max_heave_speed')


class Recorder:
    """Everything a test needs to judge a run, recorded with simulated time."""

    def __init__(self, ros: InProcess, ns: str, goal):
        # the namespaced simulator's clock is <ns>/clock (bringup.namespace_arguments)
        self.node = ros.add(rclpy.create_node(
            'recorder', namespace=ns, context=ros.context,
            cli_args=['--ros-args', *namespace_arguments(ns)] if ns else None,
            parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, True)]))
        n = self.node
        self.ns = ns
        self.goal = goal
        self.cmds, self.media, self.statuses, self.limits = [], [], [], []
        self.cmd_wall = []          # (steady receive time, Twist, status then)
        self.status_wall = []       # (steady receive time, status)
        self.truth = {}
        self.diag = {}
        self.odom_t = []
        self.active = {}
        n.create_subscription(Twist, 'cmd_vel', self._on_cmd, qos.COMMAND)
        n.create_subscription(String, 'medium', lambda m: self.media.append(m.data),
                              qos.LATCHED)
        n.create_subscription(String, 'planner/status', self._on_status, 10)
        n.create_subscription(DiagnosticArray, diagnostics.TOPIC, self._on_diag, 50)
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
        self.cmd_wall.append((time.monotonic(), m, self.statuses[-1] if self.statuses else ''))
        self.cmds.append((self.now(), m, dict(self.active), self.media[-1] if self.media
                          else 'unknown', self.statuses[-1] if self.statuses else ''))

    def _on_status(self, m: String):
        self.statuses.append(m.data)
        self.status_wall.append((time.monotonic(), m.data))

    def _on_diag(self, m: DiagnosticArray):
        for st in m.status:
            if not diagnostics.in_namespace(st.name, self.ns):
                continue
            if st.name.endswith('ground_truth'):
                self.truth = {kv.key: kv.value for kv in st.values}
            key = st.name.rsplit(': ', 1)[-1]
            self.diag[key] = (self.now(), st.level, st.message,
                              {kv.key: kv.value for kv in st.values})

    def _on_params(self, m: ParameterEvent):
        if not m.node.endswith('/dynamics_server') or not m.node.startswith(self.ns):
            return
        for p in list(m.changed_parameters) + list(m.new_parameters):
            if p.name.startswith('active.') and p.name[7:] in LIMIT_KEYS:
                self.active[p.name[7:]] = p.value.double_value
        self.limits.append((self.now(), dict(self.active)))


def start_loop(tmp_path, env, ns='', world='amphibious_demo', fish_args=(), rtf=RTF,
               profile='robot'):
    procs = Processes(env)
    extra = profile_arguments(profile, load_world(world_path(world)).goal_tolerance)
    extra['fish_sim'] = list(fish_args) + extra.get('fish_sim', [])
    for name in NODES:
        procs.start(name, node_command(name, [executable(name)], world, ns, rtf,
                                       extra.get(name, [])), str(tmp_path))
    return procs


def run_until(ros, rec, procs, predicate, wall_timeout, may_be_down=()):
    deadline = time.monotonic() + wall_timeout
    last_goal = 0.0
    while time.monotonic() < deadline:
        ros.executor.spin_once(timeout_sec=0.02)
        if time.monotonic() - last_goal > 1.0 and (not rec.statuses or
                                                   rec.statuses[-1] == 'no_goal'):
            rec.send_goal()
            last_goal = time.monotonic()
        dead = {n: c for n, c in procs.alive().items() if c is not None and n not in may_be_down}
        assert not dead, f'children died: {dead}\n' + '\n'.join(
            procs.tail(n) for n in dead)
        if predicate():
            return True
    return False


def loop_context(tmp_path, profile='robot'):
    """Yield (ros, start); every started process is killed afterwards."""
    domain = fresh_domain()
    env = ros_env(domain)
    ros = InProcess(domain)
    started = []
    default_profile = profile

    def start(ns='', fish_args=(), rtf=RTF, profile=default_profile, world='amphibious_demo'):
        procs = start_loop(tmp_path, env, ns, world=world, fish_args=fish_args, rtf=rtf,
                           profile=profile)
        started.append(procs)
        return procs
    yield ros, start
    for p in started:
        codes = p.kill_all()
        bad = [n for n, c in codes.items() if c not in (0, -2)]
        assert not bad, f'{codes}\n' + '\n'.join(f'--- {n}:\n{p.tail(n, 60)}' for n in bad)
    ros.close()


def within(cmd: Twist, lim: dict, medium: str) -> bool:
    eps = 1e-6
    return (lim['min_speed'] - eps <= cmd.linear.x <= lim['max_speed'] + eps
            and abs(cmd.angular.z) <= lim['max_yaw_rate'] + eps
            and abs(cmd.linear.z) <= lim['max_heave_speed'] + eps
            and (medium != 'land' or cmd.linear.z == 0.0))
