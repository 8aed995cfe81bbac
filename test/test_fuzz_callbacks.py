"""
Property-based: every subscription callback of every node fed generated messages.

The real nodes run in this process (one Context, private domain); hypothesis builds the
messages (malformed clouds, scans, odometry, goals, pressure, media, commands, limit
events) and calls the callbacks the executor would call, then runs the planner cycle.
Outcomes checked after every message: nothing escapes a callback, the message was either
used or counted as rejected, and every cmd_vel the planner published is finite and within
the active limits.  The commands are captured by wrapping the planner's real publisher.
"""

import math
import os

from amphibious_planner.core.medium_detector import PRESSURE_RANGE_PA
from amphibious_planner.core.parameters import LIMIT_DEFAULTS, LIMIT_FIELDS
from amphibious_planner.nodes.conversions import (MAX_COORD, points_to_cloud, sec_to_stamp,
                                                  state_to_odom)
from amphibious_planner.nodes.dynamics_server import DynamicsServer
from amphibious_planner.nodes.environment_detector import EnvironmentDetector
from amphibious_planner.nodes.fish_sim import FishSim
from amphibious_planner.nodes.planner import Planner
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Twist
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParamMsg, ParameterEvent, ParameterType, \
    ParameterValue
from ros_harness import fresh_domain, InProcess
from sensor_msgs.msg import FluidPressure, LaserScan, PointCloud2, PointField
from std_msgs.msg import String

#: 600 per callback in the suite; AMPHIBIOUS_FUZZ_EXAMPLES=1500 (or more) for a deeper run
EXAMPLES = int(os.environ.get('AMPHIBIOUS_FUZZ_EXAMPLES', '600'))
FAST = settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])

anything = st.floats(allow_nan=True, allow_infinity=True, width=64)
big = st.one_of(anything, st.sampled_from([0.0, -0.0, 1e308, -1e308, 1e7, -1e7, 5e-324]))
frames = st.one_of(st.sampled_from(['odom', 'base_link', '', 'map', 'odom ', 'ODOM']),
                   st.text(max_size=20))
stamps = st.builds(Time, sec=st.integers(-2 ** 31, 2 ** 31 - 1),
                   nanosec=st.integers(0, 999_999_999))


@pytest.fixture(scope='module')
def nodes():
    ros = InProcess(fresh_domain())
    plan = ros.add(Planner(context=ros.context))
    det = ros.add(EnvironmentDetector(context=ros.context))
    dyn = ros.add(DynamicsServer(context=ros.context))
    fish = ros.add(FishSim(context=ros.context))
    sent = []
    real_publish = plan._cmd.publish

    def publish(msg):
        sent.append((msg, plan._limits, plan._medium))
        real_publish(msg)
    plan._cmd.publish = publish
    land = {f'active.{k}': LIMIT_DEFAULTS['land'][k] for k in LIMIT_FIELDS}
    plan._set_limits(land)
    plan._medium = 'land'
    g = PoseStamped()
    g.header.frame_id = 'odom'
    g.pose.position.x, g.pose.position.y = 4.0, 1.0
    g.pose.orientation.w = 1.0
    plan._on_goal(g)
    yield {'ros': ros, 'plan': plan, 'det': det, 'dyn': dyn, 'fish': fish, 'sent': sent,
           'land': land}
    ros.close()


def good_inputs(plan):
    """Fresh valid odometry and a small cloud, so that cycles really plan."""
    plan._on_odom(state_to_odom(np.zeros(3), 0.3, 0.05, 0.0, 0.0, sec_to_stamp(0), 'odom',
                                'base_link'))
    wall = np.stack([np.full(30, 1.5), np.linspace(-1, 1, 30), np.zeros(30)], axis=1)
    plan._on_cloud(points_to_cloud(wall, sec_to_stamp(0), 'odom'))


def cycle_and_check(n):
    plan, sent = n['plan'], n['sent']
    k = len(sent)
    plan._cycle()
    assert len(sent) == k + 1
    for msg, lim, medium in sent[k:]:
        v = [msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y,
             msg.angular.z]
        assert all(math.isfinite(x) for x in v), v
        assert msg.linear.y == msg.angular.x == msg.angular.y == 0.0
        if lim is not None:
            assert lim.contains(msg.linear.x, msg.angular.z, msg.linear.z), (v, lim)
        if medium != 'water':
            assert msg.linear.z == 0.0
    assert plan.errors == 0, plan._status


def used_or_rejected(plan, kind, before, cache, stamp_before):
    """Exactly one of: counted as rejected, or cached as the new value."""
    rejected = plan.rejected[kind] - before
    assert rejected in (0, 1)
    if rejected == 0:
        assert cache.value is not None and cache.stamp is not None
        assert stamp_before is None or cache.stamp >= stamp_before


# ----------------------------------------------------------------------------- clouds
FIELD_NAMES = st.sampled_from(['x', 'y', 'z', 'intensity', 'rgb', 'X', ''])


@st.composite
def clouds(draw):
    msg = PointCloud2()
    msg.header.frame_id = draw(frames)
    msg.header.stamp = draw(stamps)
    names = draw(st.lists(FIELD_NAMES, max_size=6))
    if draw(st.booleans()):
        names = ['x', 'y', 'z'] + names
    fields = []
    for name in names:
        fields.append(PointField(name=name, offset=draw(st.integers(0, 40)),
                                 datatype=draw(st.sampled_from([7, 7, 7, 8, 1, 2, 0, 9, 255])),
                                 count=draw(st.sampled_from([1, 1, 0, 3, 1000]))))
    msg.fields = fields
    msg.point_step = draw(st.sampled_from([0, 4, 12, 16, 32, 2 ** 32 - 1]) |
                          st.integers(0, 64))
    msg.width = draw(st.integers(0, 300) | st.sampled_from([2 ** 32 - 1, 2 ** 31]))
    msg.height = draw(st.integers(0, 3) | st.sampled_from([2 ** 32 - 1]))
    msg.row_step = draw(st.integers(0, 5000) | st.sampled_from([2 ** 32 - 1]))
    msg.is_bigendian = draw(st.booleans())
    kind = draw(st.sampled_from(['consistent', 'random', 'floats']))
    if kind == 'consistent':
        n = draw(st.integers(0, 300))
        pts = np.array(draw(st.lists(big, min_size=3 * n, max_size=3 * n)),
                       dtype=np.float64).reshape(-1, 3)
        with np.errstate(over='ignore', invalid='ignore'):
            good = points_to_cloud(pts.astype(np.float32), msg.header.stamp,
                                   msg.header.frame_id)
        good.is_bigendian = msg.is_bigendian
        if draw(st.booleans()):                          # truncated or oversized buffer
            cut = draw(st.integers(-40, 40))
            data = bytes(good.data)
            good.data = data[:max(0, len(data) + cut)] if cut < 0 else data + b'\x00' * cut
        return good
    if kind == 'floats':
        msg.data = np.array(draw(st.lists(big, max_size=600)), dtype=np.float32).tobytes()
    else:
        msg.data = draw(st.binary(max_size=4000))
    return msg


@FAST
@given(msg=clouds())
def test_cloud_callback(nodes, msg):
    plan = nodes['plan']
    good_inputs(plan)
    before = plan.rejected['obstacles']
    stamp_before = plan._cloud.stamp
    plan._on_cloud(msg)
    used_or_rejected(plan, 'obstacles', before, plan._cloud, stamp_before)
    pts = plan._cloud.value
    assert pts is not None and np.isfinite(pts).all() and np.all(np.abs(pts) <= 2 * MAX_COORD)
    cycle_and_check(nodes)


# ----------------------------------------------------------------------------- scans
@st.composite
def scans(draw):
    msg = LaserScan()
    msg.header.frame_id = draw(frames)
    msg.header.stamp = draw(stamps)
    msg.angle_min = draw(big)
    msg.angle_max = draw(big)
    msg.angle_increment = draw(st.one_of(big, st.sampled_from([0.0, -0.01, 1e-12, 0.01])))
    msg.range_min = draw(big)
    msg.range_max = draw(big)
    msg.ranges = draw(st.lists(st.floats(width=32), max_size=720))
    return msg


@FAST
@given(msg=scans())
def test_scan_callback(nodes, msg):
    plan = nodes['plan']
    good_inputs(plan)
    before = plan.rejected['scan']
    plan._on_scan(msg)
    assert plan.rejected['scan'] - before in (0, 1)
    if plan._scan.value is not None:
        assert np.isfinite(plan._scan.value).all()
    cycle_and_check(nodes)


# ----------------------------------------------------------------------------- odometry
@st.composite
def odometry(draw):
    msg = state_to_odom(np.zeros(3), 0.0, 0.0, 0.0, 0.0, draw(stamps), draw(frames),
                        draw(frames))
    p = msg.pose.pose
    p.position.x, p.position.y, p.position.z = draw(big), draw(big), draw(big)
    q = draw(st.sampled_from(['valid', 'zero', 'random', 'unnormalised']))
    if q == 'valid':
        yaw = draw(st.floats(-10, 10))
        p.orientation.z, p.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    elif q == 'zero':
        p.orientation.x = p.orientation.y = p.orientation.z = p.orientation.w = 0.0
    elif q == 'unnormalised':
        p.orientation.z, p.orientation.w = 3.0, draw(st.floats(-100, 100))
    else:
        p.orientation.x, p.orientation.y = draw(big), draw(big)
        p.orientation.z, p.orientation.w = draw(big), draw(big)
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z = draw(big), draw(big), draw(big)
    t.angular.x, t.angular.y, t.angular.z = draw(big), draw(big), draw(big)
    return msg


@FAST
@given(msg=odometry())
def test_odometry_callback(nodes, msg):
    plan = nodes['plan']
    good_inputs(plan)
    before = plan.rejected['odom']
    plan._on_odom(msg)
    rejected = plan.rejected['odom'] - before
    assert rejected in (0, 1)
    state, rot = plan._odom.value
    assert np.isfinite(state.position).all() and np.isfinite(rot).all()
    assert np.isfinite([state.yaw, state.v, state.w, state.vz]).all()
    cycle_and_check(nodes)


# ----------------------------------------------------------------------------- goals
@st.composite
def goals(draw):
    g = PoseStamped()
    g.header.frame_id = draw(frames)
    g.header.stamp = draw(stamps)
    g.pose.position.x, g.pose.position.y, g.pose.position.z = draw(big), draw(big), \
        draw(big)
    g.pose.orientation.w = draw(st.one_of(st.just(1.0), big))
    g.pose.orientation.z = draw(st.one_of(st.just(0.0), big))
    return g


@FAST
@given(msg=goals())
def test_goal_callback(nodes, msg):
    plan = nodes['plan']
    good_inputs(plan)
    before = plan.rejected['goal']
    plan._on_goal(msg)
    assert plan.rejected['goal'] - before in (0, 1)
    assert plan._planner.goal is not None and np.isfinite(plan._planner.goal).all()
    cycle_and_check(nodes)


# ----------------------------------------------------------------------------- media, limits
@FAST
@given(text=st.one_of(st.sampled_from(['land', 'water', 'unknown', 'LAND', '']),
                      st.text(max_size=50)))
def test_medium_callbacks(nodes, text):
    plan, dyn = nodes['plan'], nodes['dyn']
    before, dyn_before = plan.rejected['medium'], dyn.rejected
    plan._on_medium(String(data=text))
    dyn._on_medium(String(data=text))
    ok = text in ('land', 'water', 'unknown')
    assert plan.rejected['medium'] - before == (0 if ok else 1)
    assert dyn.rejected - dyn_before == (0 if ok or text == 'unknown' else 1)
    assert plan._medium in ('land', 'water', 'unknown')
    assert dyn._blender.active.problems() is None
    good_inputs(plan)
    cycle_and_check(nodes)
    plan._medium = 'land'


@FAST
@given(values=st.dictionaries(st.sampled_from([f'active.{k}' for k in LIMIT_FIELDS] +
                                              ['active.medium', 'land.max_speed', 'x']),
                              big, max_size=8),
       node=st.sampled_from(['/dynamics_server', '/other', '']))
def test_limit_event_callback(nodes, values, node):
    plan = nodes['plan']
    ev = ParameterEvent(node=node)
    ev.changed_parameters = [ParamMsg(name=k, value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=v)) for k, v in values.items()]
    plan._on_param_event(ev)
    assert plan._limits is not None and plan._limits.problems() is None
    good_inputs(plan)
    cycle_and_check(nodes)
    plan._set_limits(dict(nodes['land']))          # back to sane limits for the next case


# ----------------------------------------------------------------------------- pressure
@FAST
@given(p=big, var=big, frame=frames, stamp=stamps)
def test_pressure_callback(nodes, p, var, frame, stamp):
    det = nodes['det']
    before = det.rejected
    msg = FluidPressure(fluid_pressure=p, variance=var)
    msg.header.frame_id = frame
    msg.header.stamp = stamp
    det._on_pressure(msg)
    lo, hi = PRESSURE_RANGE_PA
    ok = math.isfinite(p) and lo <= p <= hi             # a pressure on Earth, or rejected
    assert det.rejected - before == (0 if ok else 1)
    assert det._detector.medium in ('land', 'water', 'unknown')
    d = det._detector.depth
    assert d is None or math.isfinite(d)
    det._on_timer()


# ----------------------------------------------------------------------------- fish_sim
@FAST
@given(v=st.tuples(big, big, big, big, big, big))
def test_fish_sim_command_callback(nodes, v):
    fish = nodes['fish']
    t = Twist()
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = v
    fish._on_cmd(t)
    assert np.isfinite(fish._cmd).all()
    fish._step()
    s = fish.truth               # the robot profile's MuJoCo fish
    assert np.isfinite(s.position).all() and math.isfinite(s.yaw)
    assert np.isfinite(s.velocity).all() and math.isfinite(s.yaw_rate)
    # whatever it is told, the fins give what physics lets them (top speed ~0.3 m/s)
    assert np.linalg.norm(s.velocity) <= 0.4
