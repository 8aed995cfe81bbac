"""In-process node tests: each test has its own Context, executor and DDS domain."""

import math
import os
import signal
import subprocess
import time

from amphibious_planner.core.medium_detector import DetectorParams
from amphibious_planner.core.medium_detector import GRAVITY
from amphibious_planner.nodes import qos
from amphibious_planner.nodes.conversions import (points_to_cloud, sec_to_stamp,
                                                  state_to_odom)
from amphibious_planner.nodes.cycle_pacing import RESTORE_AFTER
from amphibious_planner.nodes.dynamics_server import DynamicsServer
from amphibious_planner.nodes.environment_detector import EnvironmentDetector
from amphibious_planner.nodes.planner import Planner
from amphibious_planner.nodes.planner_inputs import BuiltSet
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Twist
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from ros_harness import (executable, fresh_domain, InProcess, proc_status, Processes,
                         ros_env)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, LaserScan, PointCloud2
from std_msgs.msg import String


@pytest.fixture
def ros():
    h = InProcess(fresh_domain())
    yield h
    h.close()


def sim(value=True):
    return [Parameter('use_sim_time', Parameter.Type.BOOL, value)]


class SimClock:
    """Drives /clock from the test and waits until a node has seen it."""

    def __init__(self, ros, driver):
        self.ros = ros
        self.pub = driver.create_publisher(Clock, '/clock', 10)
        self.t = 0.0

    def tick(self, dt, node):
        self.t += dt
        self.pub.publish(Clock(clock=sec_to_stamp(self.t)))
        target = int(round(self.t * 1e9))
        assert self.ros.spin_until(lambda: node.get_clock().now().nanoseconds >= target - 1000,
                                   timeout=5.0)


def pressure_at(depth):
    p = DetectorParams()
    return p.atmospheric_pressure + p.water_density * GRAVITY * depth


def test_detector_hysteresis_and_debounce_on_scripted_trace(ros):
    det = ros.add(EnvironmentDetector(context=ros.context, parameter_overrides=sim()))
    drv = ros.add(ros_node(ros, 'driver'))
    clock = SimClock(ros, drv)
    pub = drv.create_publisher(FluidPressure, 'pressure', qos.SENSOR)
    media = []
    drv.create_subscription(String, 'medium', lambda m: media.append(m.data), qos.LATCHED)
    # the latched 'unknown' must have arrived before the trace starts (a late joiner only
    # gets the newest latched sample)
    assert ros.spin_until(lambda: media == ['unknown'], timeout=10.0)
    rng = np.random.default_rng(5)
    # land, noise just under the enter threshold, deep, noise just over the exit
    # threshold, land again: 5 s each at 20 Hz, sigma 300 Pa
    profile = [0.0] * 100 + [0.17] * 100 + [0.6] * 100 + [0.08] * 100 + [0.0] * 100
    for depth in profile:
        clock.tick(0.05, det)
        before = det._last_rx
        pub.publish(FluidPressure(fluid_pressure=pressure_at(depth) + rng.normal(0, 300)))
        ros.spin_until(lambda: det._last_rx != before, timeout=2.0)
    ros.spin_for(0.2)
    assert media == ['unknown', 'land', 'water', 'land']
    # rejected readings are counted, not fatal: not finite, or no pressure on Earth
    for bad in (float('nan'), 1e12, -5.0, 0.0):
        pub.publish(FluidPressure(fluid_pressure=bad))
    assert ros.spin_until(lambda: det.rejected == 4)
    assert det._detector.medium == 'land'
    # the staleness warning runs on the steady clock: /clock stopped above, the
    # diagnostics still come and say the sensor is stale
    diag = []
    drv.create_subscription(DiagnosticArray, '/diagnostics',
                            lambda m: diag.extend(s.message for s in m.status), 10)
    assert ros.spin_until(lambda: any('stale' in m for m in diag), timeout=4.0)


def ros_node(ros, name):
    import rclpy
    return rclpy.create_node(name, context=ros.context,
                             parameter_overrides=sim())


def test_dynamics_blend_over_n_steps_seen_through_parameter_services(ros):
    srv = ros.add(DynamicsServer(context=ros.context, parameter_overrides=sim() + [
        Parameter('transition_steps', Parameter.Type.INTEGER, 5)]))
    drv = ros.add(ros_node(ros, 'driver'))
    clock = SimClock(ros, drv)
    medium = drv.create_publisher(String, 'medium', qos.LATCHED)
    client = AsyncParameterClient(drv, 'dynamics_server')
    assert client.wait_for_services(timeout_sec=5.0)

    def read(names=('active.max_speed', 'active.max_heave_speed', 'active.medium')):
        fut = client.get_parameters(list(names))
        assert ros.spin_until(fut.done, timeout=5.0)
        vals = fut.result().values
        return vals[0].double_value, vals[1].double_value, vals[2].string_value

    clock.tick(0.1, srv)
    medium.publish(String(data='land'))
    assert ros.spin_until(lambda: srv._medium == 'land')
    assert read() == (0.13, 0.0, 'land')
    medium.publish(String(data='water'))
    assert ros.spin_until(lambda: srv._medium == 'water')
    seen = [read()[0]]
    for k in range(5):
        clock.tick(0.1, srv)
        # the step is the server's timer on the simulated clock: wait for it, however
        # loaded the host, rather than for a fixed wall time
        assert ros.spin_until(lambda: srv.get_parameter('active.blend_progress').value >=
                              (k + 1) / 5 - 1e-9, timeout=5.0)
        seen.append(read()[0])
    assert seen[-1] == pytest.approx(0.23, abs=1e-12) and read()[2] == 'water'
    assert all(b > a for a, b in zip(seen, seen[1:])), seen
    assert len(set(np.round(seen, 9))) == 6                    # five distinct steps
    clock.tick(0.1, srv)
    assert read()[0] == pytest.approx(0.23, abs=1e-12)         # and it stays there


def test_dynamics_rejects_invalid_sets_and_external_active_writes(ros):
    srv = ros.add(DynamicsServer(context=ros.context))
    bad = srv.set_parameters([Parameter('water.min_speed', Parameter.Type.DOUBLE, 0.5)])[0]
    assert not bad.successful and 'exceeds max_speed' in bad.reason
    assert srv.get_parameter('water.min_speed').value == 0.0
    r = srv.set_parameters([Parameter('active.max_speed', Parameter.Type.DOUBLE, 1.0)])[0]
    assert not r.successful and 'set by the server' in r.reason
    r = srv.set_parameters([Parameter('land.max_accel', Parameter.Type.DOUBLE, -1.0)])[0]
    assert not r.successful                                      # rclpy's range check
    r = srv.set_parameters([Parameter('land.max_accel', Parameter.Type.DOUBLE, 0.0)])[0]
    assert not r.successful and 'max_accel' in r.reason          # cross-field check
    ok = srv.set_parameters([Parameter('water.max_speed', Parameter.Type.DOUBLE, 0.3)])[0]
    assert ok.successful
    d = srv.describe_parameter('land.max_speed')
    assert 'Maximum surge speed' in d.description and d.floating_point_range[0].to_value == 10


def test_planner_parameter_validation(ros):
    node = ros.add(Planner(context=ros.context))
    r = node.set_parameters([Parameter('apf.k_att', Parameter.Type.DOUBLE, -1.0)])[0]
    assert not r.successful
    zero = [Parameter(f'dwa.{k}_weight', Parameter.Type.DOUBLE, 0.0)
            for k in ('heading', 'distance', 'velocity')]
    r = node.set_parameters_atomically(zero)
    assert not r.successful and 'all zero' in r.reason
    assert node._config.dwa.heading_weight == 0.2
    r = node.set_parameters([Parameter('dwa.horizon_s', Parameter.Type.DOUBLE, 2.0)])[0]
    assert r.successful and node._config.dwa.horizon_s == 2.0    # next cycle uses it
    r = node.set_parameters([Parameter('control_rate', Parameter.Type.DOUBLE, 20.0)])[0]
    assert not r.successful                                      # read only
    d = node.describe_parameter('apf.d0')
    assert 'Goal influence range' in d.description
    # sensor mounts: six finite numbers after the frame, or the set is refused with why
    mount = Parameter('sensor_transforms', Parameter.Type.STRING_ARRAY, ['sonar 0 0 0 0 0'])
    r = node.set_parameters([mount])[0]
    assert not r.successful and '7 fields' in r.reason
    mount = Parameter('sensor_transforms', Parameter.Type.STRING_ARRAY,
                      ['sonar 0.3 0 0 0 nan 0'])
    assert 'finite' in node.set_parameters([mount])[0].reason
    assert not node._frames.known('sonar')
    mount = Parameter('sensor_transforms', Parameter.Type.STRING_ARRAY,
                      ['sonar 0.3 0 0 0 0.1 0'])
    assert node.set_parameters([mount])[0].successful and node._frames.known('sonar')


def test_an_integer_is_taken_for_a_double_parameter_at_start_and_over_the_service(ros):
    import rclpy
    from rclpy.parameter_client import AsyncParameterClient
    # as `k_att: 20` in a YAML file and `ros2 param set /planner apf.k_att 30`
    node = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter('apf.k_att', Parameter.Type.INTEGER, 20)]))
    k = node.get_parameter('apf.k_att')
    assert k.type_ == Parameter.Type.DOUBLE and k.value == 20.0
    assert node._config.apf.k_att == 20.0
    probe = ros.add(rclpy.create_node('param_probe', context=ros.context))
    client = AsyncParameterClient(probe, node.get_fully_qualified_name())
    assert client.wait_for_services(timeout_sec=10.0)
    for value, ok in ((30, True), (10 ** 6, False)):
        future = client.set_parameters([Parameter('apf.k_att', Parameter.Type.INTEGER, value)])
        assert ros.spin_until(future.done, timeout=10.0)
        result = future.result().results[0]
        assert result.successful is ok, result.reason
    assert 'out of range' in result.reason
    k = node.get_parameter('apf.k_att')
    assert k.type_ == Parameter.Type.DOUBLE and k.value == 30.0 == node._config.apf.k_att
    # an integer parameter still wants an integer
    r = node.set_parameters([Parameter('dwa.v_samples', Parameter.Type.DOUBLE, 9.0)])[0]
    assert not r.successful


def test_detector_rejects_inverted_band(ros):
    det = ros.add(EnvironmentDetector(context=ros.context))
    r = det.set_parameters([Parameter('exit_water_depth', Parameter.Type.DOUBLE, 0.5)])[0]
    assert not r.successful and 'exit_water_depth' in r.reason


def _stand_in_stack(ros):
    """Stand in for the robot stack around one planner: (cmds, statuses, odom, ...)."""
    drv = ros.add(ros_node_wall(ros, 'driver'))
    cmds, statuses = [], []
    drv.create_subscription(Twist, 'cmd_vel', lambda m: cmds.append(m), qos.COMMAND)
    drv.create_subscription(String, 'planner/status', lambda m: statuses.append(m.data), 10)
    odom = drv.create_publisher(type(state_to_odom(np.zeros(3), 0, 0, 0, 0, sec_to_stamp(0),
                                                   'odom', 'base_link')), 'odom', qos.SENSOR)
    cloud = drv.create_publisher(PointCloud2, 'obstacles', qos.SENSOR)
    goal = drv.create_publisher(PoseStamped, 'goal_pose', 10)
    medium = drv.create_publisher(String, 'medium', qos.LATCHED)
    return cmds, statuses, odom, cloud, goal, medium


def test_planner_callbacks_stop_reasons_and_commands(ros):
    ros.add(DynamicsServer(context=ros.context))
    plan = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter('odom_timeout', Parameter.Type.DOUBLE, 0.3)]))
    cmds, statuses, odom, cloud, goal, medium = _stand_in_stack(ros)
    wall = np.stack([np.full(40, 2.0), np.linspace(-1, 1, 40), np.zeros(40)], axis=1)

    def feed():
        odom.publish(state_to_odom(np.zeros(3), 0.0, 0.0, 0.0, 0.0, sec_to_stamp(0), 'odom',
                                   'base_link'))
        cloud.publish(points_to_cloud(wall, sec_to_stamp(0), 'odom'))

    assert ros.spin_until(lambda: 'no_odometry' in statuses, timeout=5.0)
    assert all(c.linear.x == 0.0 and c.angular.z == 0.0 for c in cmds)
    medium.publish(String(data='land'))
    assert ros.spin_until(lambda: statuses and statuses[-1] == 'no_goal', timeout=8.0,
                          step=feed)
    g = PoseStamped()
    g.header.frame_id = 'odom'
    g.pose.position.x, g.pose.position.y = 5.0, 0.5
    g.pose.orientation.w = 1.0
    goal.publish(g)
    n0 = len(cmds)
    assert ros.spin_until(lambda: len(cmds) > n0 + 5 and cmds[-1].linear.x > 0.0,
                          timeout=8.0, step=feed)
    for c in cmds[n0:]:
        assert math.isfinite(c.linear.x) and 0.0 <= c.linear.x <= 0.13 + 1e-9
        assert abs(c.angular.z) <= 0.12 + 1e-9 and c.linear.z == 0.0
    assert plan._status == 'tracking'
    # the cycles' obstacle set is built when the cloud arrives, not in the odometry cycle
    # (a wall reaching past the crop radius: a set built in the cycle has fewer points)
    long_wall = np.stack([np.full(80, 1.0), np.linspace(-2, 2, 80), np.zeros(80)], axis=1)
    ros.spin_for(0.3, step=lambda: odom.publish(state_to_odom(  # clouds queued go first
        np.zeros(3), 0.0, 0.0, 0.0, 0.0, sec_to_stamp(0), 'odom', 'base_link')))
    plan._on_cloud(points_to_cloud(long_wall, sec_to_stamp(0), 'odom'))
    assert plan._inputs.due        # built by the guard condition's callback, not here
    assert ros.spin_until(lambda: not plan._inputs.due, timeout=2.0)
    prepared = plan._planner.views.prepared
    assert prepared is not None and prepared.cloud is plan._obstacle_points(plan._now())
    plan._cycle()
    assert plan._result.obstacle_points == len(prepared.obstacles) > 0

    # malformed input: rejected and counted, the node keeps running
    bad_cloud = points_to_cloud(wall, sec_to_stamp(0), 'odom')
    bad_cloud.data = bytes(bad_cloud.data)[:10]
    plan._on_cloud(bad_cloud)
    plan._on_cloud(points_to_cloud(wall, sec_to_stamp(0), 'map'))
    bad_scan = LaserScan()
    bad_scan.header.frame_id = 'base_link'
    plan._on_scan(bad_scan)
    nan_goal = PoseStamped()
    nan_goal.header.frame_id = 'odom'
    nan_goal.pose.position.x = float('nan')
    plan._on_goal(nan_goal)
    bad_odom = state_to_odom(np.zeros(3), 0.0, 0, 0, 0, sec_to_stamp(0), 'odom', 'base_link')
    bad_odom.pose.pose.orientation.w = 0.0
    plan._on_odom(bad_odom)
    assert plan.rejected == {'odom': 1, 'obstacles': 2, 'scan': 1, 'goal': 1, 'medium': 0,
                             'limits': 0}
    assert np.allclose(plan._planner.goal, [5.0, 0.5, 0.0])

    # odometry stops: zero command within the timeout plus one control period; the bound
    # allows 0.6 s more for a loaded host (the closed-loop test judges it in sim time)
    statuses.clear()
    last_odom = plan._odom.stamp
    assert ros.spin_until(lambda: 'odometry_stale' in statuses, timeout=3.0)
    assert plan._now() - last_odom <= 0.3 + 0.1 + 0.6
    assert cmds[-1].linear.x == 0.0 and cmds[-1].angular.z == 0.0
    # and resumes when it returns
    assert ros.spin_until(lambda: statuses[-1] == 'tracking', timeout=5.0, step=feed)


def test_rejected_goals_and_unplaceable_obstacles_say_why_on_the_status(ros):
    ros.add(DynamicsServer(context=ros.context))
    plan = ros.add(Planner(context=ros.context))
    _, statuses, odom, cloud, goal, medium = _stand_in_stack(ros)
    medium.publish(String(data='land'))
    wall = np.stack([np.full(40, 2.0), np.linspace(-1, 1, 40), np.zeros(40)], axis=1)

    def feed():
        odom.publish(state_to_odom(np.zeros(3), 0.0, 0.0, 0.0, 0.0, sec_to_stamp(0), 'odom',
                                   'base_link'))
        # every cloud in a frame the planner has no transform for
        cloud.publish(points_to_cloud(wall, sec_to_stamp(0), 'camera_link'))

    want = "obstacles_rejected: frame 'camera_link' has no transform"
    assert ros.spin_until(lambda: want in statuses, timeout=8.0, step=feed), statuses[-3:]
    assert 'obstacles_stale' not in statuses[statuses.index(want):]
    # a goal in RViz's default fixed frame: one full sentence on the status
    g = PoseStamped()
    g.header.frame_id = 'map'
    g.pose.position.x, g.pose.orientation.w = 5.0, 1.0
    goal.publish(g)
    assert ros.spin_until(lambda: any(s.startswith('goal_rejected: ') for s in statuses),
                          timeout=5.0, step=feed)
    said = next(s for s in statuses if s.startswith('goal_rejected: '))
    assert "frame 'map'" in said and "'odom'" in said and said.endswith('.'), said
    assert plan.rejected['goal'] == 1 and plan._planner.goal is None


def test_cycle_plans_with_the_last_built_set_while_the_newest_is_pending(ros, params):
    from amphibious_planner.core.config import medium_limits
    plan = ros.add(Planner(context=ros.context, parameter_overrides=[
        Parameter('obstacle_timeout', Parameter.Type.DOUBLE, 0.5)]))
    plan._limits_follower.limits = medium_limits(params['dynamics'])['land']
    plan._on_medium(String(data='land'))
    plan._on_odom(state_to_odom(np.zeros(3), 0.0, 0.0, 0.0, 0.0, sec_to_stamp(0), 'odom',
                                'base_link'))

    def cloud(x):
        pts = np.stack([np.full(20, x), np.linspace(-0.5, 0.5, 20), np.zeros(20)], axis=1)
        plan._on_cloud(points_to_cloud(pts, sec_to_stamp(0), 'odom'))
        return plan._cloud.value
    a = cloud(1.0)
    assert plan._inputs.due and plan._cycle_points(plan._now()) is a   # nothing built yet
    plan._prepare_obstacles()                       # the guard condition's callback
    assert plan._planner.views.prepared.cloud is a and plan._cycle_points(plan._now()) is a
    b = cloud(1.2)
    # b's set is not built yet: the cycle takes a's (a cycle never builds one itself)
    assert plan._cycle_points(plan._now()) is a
    plan._prepare_obstacles()
    assert plan._planner.views.prepared.cloud is b and plan._cycle_points(plan._now()) is b
    plan._inputs.prepared = BuiltSet(b, plan._now() - 0.6)     # b older than obstacle_timeout
    c = cloud(1.4)
    assert plan._cycle_points(plan._now()) is c     # then the newest, built in the cycle
    plan._prepare_obstacles()
    assert not plan._inputs.due and plan._planner.views.prepared.cloud is c
    plan._cloud.stamp -= 1.0        # the cloud goes stale: no points, a set to build again
    plan._inputs.prepared = BuiltSet(c, plan._inputs.prepared.since - 1.0)
    assert len(plan._cycle_points(plan._now())) == 0 and plan._inputs.due


def ros_node_wall(ros, name):
    import rclpy
    return rclpy.create_node(name, context=ros.context)


@pytest.mark.parametrize('name,value,words', [
    ('planner', 'dwa.horizon_s:=-3.0', 'out of range'),
    ('planner', 'dwa.horizon_s:=-3', 'out of range'),
    ('planner', 'dwa.horizon_s:=abc', 'expecting type'),
    ('planner', "sensor_transforms:=['lidar_link 0 0 inf 0 0 0']", 'must be finite'),
    ('fish_sim', 'profile:=realistic', "profile 'realistic' is not one of"),
    ('dynamics_server', 'land.max_speed:=-1.0', 'out of range'),
])
def test_bad_command_line_parameter_is_one_line_not_a_traceback(name, value, words):
    env = ros_env(fresh_domain())
    out = subprocess.run([executable(name), '--ros-args', '-p', value], env=env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode != 0
    assert 'Traceback' not in out.stderr, out.stderr
    assert words in out.stderr and out.stderr.startswith(f'{name}: '), out.stderr


@pytest.mark.parametrize('mount_yaw, blocked', [(math.pi, True), (0.0, False)])
def test_scan_in_a_mounted_sensor_frame_is_placed_by_its_transform(ros, mount_yaw, blocked):
    # a lidar mounted backwards (yaw pi) sees, in its own frame, behind it what lies ahead
    # of the robot: the planner must hold; mounted forwards the same scan is behind it
    ros.add(DynamicsServer(context=ros.context))
    plan = ros.add(Planner(context=ros.context, parameter_overrides=[Parameter(
        'sensor_transforms', Parameter.Type.STRING_ARRAY,
        [f'lidar_link 0.1 0 0.1 0 0 {mount_yaw}'])]))
    drv = ros.add(ros_node_wall(ros, 'driver'))
    cmds = []
    drv.create_subscription(Twist, 'cmd_vel', lambda m: cmds.append(m), qos.COMMAND)
    odom = drv.create_publisher(type(state_to_odom(np.zeros(3), 0, 0, 0, 0, sec_to_stamp(0),
                                                   'odom', 'base_link')), 'odom', qos.SENSOR)
    scan_pub = drv.create_publisher(LaserScan, 'scan', qos.SENSOR)
    drv.create_publisher(String, 'medium', qos.LATCHED).publish(String(data='land'))
    goal = drv.create_publisher(PoseStamped, 'goal_pose', 10)
    scan = LaserScan()
    scan.header.frame_id = 'lidar_link'
    scan.angle_min, scan.angle_increment = math.pi - 0.6, 1.2 / 39
    scan.angle_max = math.pi + 0.6
    scan.range_min, scan.range_max = 0.1, 10.0
    scan.ranges = [0.6] * 40

    def feed():
        odom.publish(state_to_odom(np.zeros(3), 0.0, 0.0, 0.0, 0.0, sec_to_stamp(0), 'odom',
                                   'base_link'))
        scan_pub.publish(scan)
        g = PoseStamped()
        g.header.frame_id = 'odom'
        g.pose.position.x = 5.0
        g.pose.orientation.w = 1.0
        goal.publish(g)
    assert ros.spin_until(lambda: plan._status == 'tracking' and len(cmds) > 20,
                          timeout=10.0, step=feed)
    # the scan's points in odom: 0.7 m ahead of the robot, or 0.5 m behind it
    ahead = float(plan._scan.value[:, 0].mean())
    assert ahead == pytest.approx(0.7 if blocked else -0.5, abs=0.05)
    # odometry says the robot does not move: toward the wall 0.4 m clear the window may
    # creep (it reaches from the last command) but never drives on; away from it, it
    # ramps to cruise speed
    surge = max(c.linear.x for c in cmds[-10:])
    assert (surge < 0.05) if blocked else (surge > 0.1), surge
    assert plan.rejected['scan'] == 0
    # a frame with no transform: rejected and counted, not used
    scan.header.frame_id = 'camera_link'
    plan._on_scan(scan)
    assert plan.rejected['scan'] == 1


def test_diagnostics_are_absolute_and_a_status_tells_its_robot():
    from amphibious_planner.nodes import diagnostics
    assert diagnostics.TOPIC == '/diagnostics'
    assert diagnostics.namespace_of('/fish1/planner: planner') == '/fish1'
    assert diagnostics.namespace_of('/planner: planner') == ''
    assert diagnostics.namespace_of('/a/b/fish_sim: ground_truth') == '/a/b'
    assert diagnostics.in_namespace('/fish1/planner: planner', 'fish1')
    assert diagnostics.in_namespace('/fish1/planner: planner', '/fish1/')
    assert not diagnostics.in_namespace('/fish1/planner: planner', '')
    assert not diagnostics.in_namespace('/fish10/planner: planner', '/fish1')
    assert diagnostics.in_namespace('/planner: planner', '/')


def test_the_simulators_tf_transforms_carry_the_pose_and_the_mounts():
    # /tf and /tf_static need tf2_msgs (an apt-installed ROS); the transforms themselves are
    # geometry_msgs and checked here
    from amphibious_planner.core.frames import quaternion_matrix, rpy_matrix
    from amphibious_planner.nodes.conversions import pose_to_transform
    from amphibious_planner.sim.sensors import LIDAR_MOUNT
    rot = rpy_matrix(0.1, -0.2, 2.5)
    t = pose_to_transform(np.array([1.0, -2.0, 0.5]), rot, sec_to_stamp(3.5), 'odom',
                          'base_link')
    assert (t.header.frame_id, t.child_frame_id) == ('odom', 'base_link')
    assert t.header.stamp.sec == 3 and t.header.stamp.nanosec == 500_000_000
    q = t.transform.rotation
    assert np.allclose(quaternion_matrix(q.x, q.y, q.z, q.w), rot)
    assert (t.transform.translation.x, t.transform.translation.y) == (1.0, -2.0)
    m = LIDAR_MOUNT.transform
    t = pose_to_transform(m.translation, m.rotation, sec_to_stamp(0.0), 'base_link',
                          'lidar_link')
    assert np.allclose([t.transform.translation.x, t.transform.translation.y,
                        t.transform.translation.z], m.translation)


def test_a_stalled_sim_clock_stops_the_robot_on_the_steady_clock(ros):
    # /clock stops while odometry and clouds keep coming (a stalled simulator, or a robot
    # whose time source died): the ROS-clock cycles cannot judge any age
    import time
    ros.add(DynamicsServer(context=ros.context, parameter_overrides=sim()))
    plan = ros.add(Planner(context=ros.context, parameter_overrides=sim()))
    drv = ros.add(ros_node_wall(ros, 'clock_driver'))
    clock = SimClock(ros, drv)
    cmds, statuses, odom, cloud, goal, medium = _stand_in_stack(ros)
    wall = np.stack([np.full(40, 2.0), np.linspace(-1, 1, 40), np.zeros(40)], axis=1)
    received = []
    drv.create_subscription(Twist, 'cmd_vel', lambda m: received.append((time.monotonic(), m)),
                            qos.COMMAND)

    def feed(tick=True):
        if tick:
            clock.tick(0.02, plan)
        odom.publish(state_to_odom(np.zeros(3), 0.0, 0.0, 0.0, 0.0, sec_to_stamp(clock.t),
                                   'odom', 'base_link'))
        cloud.publish(points_to_cloud(wall, sec_to_stamp(clock.t), 'odom'))

    medium.publish(String(data='land'))
    g = PoseStamped()
    g.header.frame_id = 'odom'
    g.pose.position.x, g.pose.position.y = 5.0, 0.5
    g.pose.orientation.w = 1.0
    assert ros.spin_until(lambda: plan._planner.goal is not None, timeout=10.0,
                          step=lambda: (goal.publish(g), feed()))
    assert ros.spin_until(lambda: received and received[-1][1].linear.x > 0.0, timeout=10.0,
                          step=feed)
    stalled = time.monotonic()
    statuses.clear()

    def zeros():
        return [t for t, m in received if t > stalled and m.linear.x == 0.0]
    assert ros.spin_until(lambda: 'clock_stalled' in statuses and zeros(), timeout=3.0,
                          step=lambda: feed(tick=False))
    first_zero = zeros()[0]
    bound = plan.get_parameter('odom_timeout').value + plan._period
    assert first_zero - stalled <= bound + 0.3           # + delivery on a loaded host
    assert all(m.linear.x == 0.0 for t, m in received if t > first_zero)
    # a small step back of the clock (within a period) is not a jump; a large one is
    assert ros.spin_until(lambda: statuses[-1] == 'tracking', timeout=5.0, step=feed)
    clock.t -= 0.05
    clock.tick(0.0, drv)
    ros.spin_for(0.3, step=lambda: feed(tick=False))
    assert 'clock_jumped_back' not in statuses
    clock.t -= 5.0
    clock.tick(0.0, drv)
    assert ros.spin_until(lambda: 'clock_jumped_back' in statuses, timeout=3.0,
                          step=lambda: feed(tick=False))


def test_resending_a_goal_given_up_takes_it_again(ros):
    plan = ros.add(Planner(context=ros.context))
    g = PoseStamped()
    g.header.frame_id = 'odom'
    g.pose.position.x = 3.0
    g.pose.orientation.w = 1.0
    plan._on_goal(g)
    plan._planner.unreachable = 'every virtual goal used'
    plan._on_goal(g)                    # the same goal again: evaluated afresh
    assert plan._planner.unreachable is None
    assert np.allclose(plan._planner.goal, [3.0, 0.0, 0.0])


def test_a_parameter_set_beyond_the_compute_budget_is_refused_with_the_figures(ros):
    # each value inside its range, the set as a whole far too slow for a 10 Hz cycle
    node = ros.add(Planner(context=ros.context))
    r = node.set_parameters_atomically([
        Parameter('dwa.v_samples', Parameter.Type.INTEGER, 200),
        Parameter('dwa.w_samples', Parameter.Type.INTEGER, 200)])
    assert not r.successful and '1200000 exceeds the compute budget' in r.reason, r.reason
    r = node.set_parameters_atomically([
        Parameter('guide.radius', Parameter.Type.DOUBLE, 20.0),
        Parameter('guide.resolution', Parameter.Type.DOUBLE, 0.02)])
    assert not r.successful and 'wavefront cells' in r.reason, r.reason
    assert node._config.dwa.v_samples == 20 and node._config.guide.radius == 4.0
    # a cycle over its period is counted (and stops nothing: its command still goes out)
    import time
    assert node.overruns == 0
    node._stop_reason = lambda now: time.sleep(1.2 * node._period) or 'no_goal'
    node._cycle()
    assert node.overruns == 1 and not node.degraded
    # three in a row: a coarser window (the configured one is kept for later)
    node._cycle()
    node._cycle()
    assert node.overruns == 3 and node.degraded
    assert node._planner.config.dwa.v_samples == 10 and node._config.dwa.v_samples == 20
    # quick cycles again: after RESTORE_AFTER of them the configured window is back
    for _ in range(RESTORE_AFTER):
        node._account_time(1.0)
    assert not node.degraded and node._planner.config.dwa.v_samples == 20


def test_safety_critical_parameters_are_fixed_at_run_time_unless_allowed(ros):
    locked = ros.add(Planner(context=ros.context))
    for name, value in (('expect_obstacles', False), ('odom_timeout', 60.0),
                        ('robot_radius', 0.01), ('dwa.safety_margin', 0.0)):
        kind = Parameter.Type.BOOL if isinstance(value, bool) else Parameter.Type.DOUBLE
        r = locked.set_parameters([Parameter(name, kind, value)])[0]
        assert not r.successful and 'safety-critical' in r.reason, (name, r.reason)
    assert locked.get_parameter('expect_obstacles').value is True
    assert locked._config.robot_radius == 0.3
    assert locked.set_parameters([Parameter('apf.k_att', Parameter.Type.DOUBLE, 18.0)])[0] \
        .successful                                     # the rest stays tunable
    allowed = ros.add(Planner(context=ros.context, namespace='allowed', parameter_overrides=[
        Parameter('allow_unsafe_runtime_changes', Parameter.Type.BOOL, True)]))
    assert allowed.set_parameters([Parameter('odom_timeout', Parameter.Type.DOUBLE, 0.5)])[0] \
        .successful


def test_a_second_planner_on_the_same_cmd_vel_is_reported(ros):
    first = ros.add(Planner(context=ros.context))
    statuses = []
    drv = ros.add(ros_node_wall(ros, 'status_probe'))
    drv.create_subscription(String, 'planner/status', lambda m: statuses.append(m.data), 10)
    ros.spin_for(1.5)
    assert not any(s.startswith('cmd_vel_shared') for s in statuses)
    ros.add(Planner(context=ros.context))            # the same name and namespace
    assert ros.spin_until(lambda: 'cmd_vel_shared: 2 publishers on /cmd_vel' in statuses,
                          timeout=6.0), statuses[-5:]
    assert first._cmd_writers == 2


def test_the_monitor_judges_reached_on_the_truth_around_the_report():
    # The planner's goal_reached and the simulator's truth are two topics: under load the
    # status can arrive while the last truth seen is a cycle older, 4 mm outside the
    # tolerance (two bring-ups side by side on two cores: "reached_by_odometry_only").
    import os
    import time

    from amphibious_planner.resources import world_path
    from amphibious_planner.sim.world import load_world
    from amphibious_planner.tools.monitor import JUDGE_WINDOW_S, Monitor
    from nav_msgs.msg import Odometry
    import rclpy
    world = load_world(world_path('amphibious_demo'))
    tol = world.goal_tolerance
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'     # as InProcess does
    rclpy.init(domain_id=fresh_domain())
    try:
        def truth(mon, t, off):
            msg = Odometry()
            msg.header.stamp = sec_to_stamp(t)
            msg.pose.pose.position.x = float(world.goal[0] + off)
            msg.pose.pose.position.y = float(world.goal[1])
            msg.pose.pose.position.z = float(world.goal[2])
            mon._on_truth(msg)

        late = Monitor(world, 'ideal')
        truth(late, 10.0, tol + 0.004)
        late._on_status(String(data='goal_reached'))      # the truth of its cycle not here
        assert not late.goal_judged()
        for k in range(1, 7):                             # it comes, the robot stops inside
            truth(late, 10.0 + 0.1 * k, tol - 0.01)
        assert late.goal_judged()
        s = late.summary(1.0, 'goal reached')
        assert s['reached'] and s['status'] == 'reached'
        assert s['goal_error_m'] == pytest.approx(tol - 0.01)

        short = Monitor(world, 'ideal')                   # odometry said so, the truth not
        for k in range(8):
            truth(short, 10.0 + 0.1 * k, tol + 0.05)
            if k == 2:
                short._on_status(String(data='goal_reached'))
        assert short.goal_judged()
        s = short.summary(1.0, 'goal reached')
        assert not s['reached'] and s['status'] == 'reached_by_odometry_only'

        stalled = Monitor(world, 'ideal')                 # no truth after the report
        truth(stalled, 10.0, tol - 0.01)
        stalled._on_status(String(data='goal_reached'))
        assert not stalled.goal_judged()
        stalled._report = (stalled._report[0], time.monotonic() - 10.0)
        assert stalled.goal_judged() and stalled.summary(1.0, 'x')['reached']
        assert JUDGE_WINDOW_S <= 1.0
        for m in (late, short, stalled):
            m.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_a_limit_event_the_planner_missed_is_read_at_its_next_poll(ros):
    # A restarted server may announce a set before its event publisher has matched the
    # planner's subscription.  Here the planner hears no events at all (its subscription
    # is gone): the 1 Hz poll must still bring the slower set within about a second.
    srv = ros.add(DynamicsServer(context=ros.context))
    plan = ros.add(Planner(context=ros.context))
    _, _, _, _, _, medium = _stand_in_stack(ros)
    medium.publish(String(data='land'))
    assert ros.spin_until(lambda: plan._limits is not None and
                          srv.get_parameter('active.medium').value == 'land', timeout=10.0)
    assert plan._limits.max_speed > 0.1
    for sub in [s for s in plan.subscriptions if s.topic_name == '/parameter_events']:
        plan.destroy_subscription(sub)
    result = srv.set_parameters([Parameter('land.max_speed', Parameter.Type.DOUBLE, 0.06)])
    assert all(r.successful for r in result)
    assert ros.spin_until(lambda: srv.get_parameter('active.max_speed').value <= 0.06 + 1e-9,
                          timeout=5.0)
    t0 = time.monotonic()
    assert ros.spin_until(lambda: plan._limits.max_speed <= 0.06 + 1e-9, timeout=6.0)
    assert time.monotonic() - t0 <= 1.5


def test_a_node_prints_its_stacks_on_usr1_and_when_it_crashes(tmp_path):
    # the debugging aids of nodes/entry.py: USR1 prints every thread's stack and the node
    # runs on; a fatal signal (here SIGSEGV sent from outside, as a fault inside Fast DDS
    # raises it) prints them before the process ends on that signal
    procs = Processes(ros_env(fresh_domain()))
    try:
        p = procs.start('dynamics_server', [executable('dynamics_server')], str(tmp_path))
        deadline = time.monotonic() + 60.0
        while not _catches(p.pid, signal.SIGUSR1) and time.monotonic() < deadline:
            time.sleep(0.1)                 # until entry.run has set its handlers
        time.sleep(2.0)
        os.kill(p.pid, signal.SIGUSR1)
        time.sleep(1.0)
        log = procs.tail('dynamics_server', 200)
        assert p.poll() is None and 'Current thread' in log and ' in run' in log, log
        os.kill(p.pid, signal.SIGSEGV)
        assert p.wait(timeout=10.0) == -signal.SIGSEGV
        log = procs.tail('dynamics_server', 400)
        assert 'Fatal Python error: Segmentation fault' in log and ' in run' in log, log
    finally:
        procs.kill_all()


def _catches(pid: int, sig: int) -> bool:
    """Whether process ``pid`` has a handler for ``sig`` (its SigCgt mask in /proc)."""
    mask = proc_status(pid, 'SigCgt')
    return mask is not None and bool(int(mask, 16) >> (sig - 1) & 1)
