"""Message <-> numpy: PointCloud2 of any float32 layout, LaserScan, odometry, goals."""

import math
import struct

from amphibious_planner.nodes.conversions import (body_to_odom, cloud_to_points,
                                                  goal_to_array, odom_to_state,
                                                  points_to_cloud, Rejected,
                                                  scan_to_points, state_to_odom)
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from sensor_msgs.msg import LaserScan, PointCloud2, PointField

F32, F64 = PointField.FLOAT32, PointField.FLOAT64


def make_cloud(points, point_step=16, offsets=(0, 4, 8), row_pad=0, height=1,
               big_endian=False, extra_fields=(), dtype=F32):
    """Pack points into a PointCloud2 with an arbitrary layout."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    width = len(pts) // height
    row_step = width * point_step + row_pad
    data = bytearray(b'\xab' * (row_step * height))
    fmt = ('>' if big_endian else '<') + 'f'
    for i, p in enumerate(pts):
        r, c = divmod(i, width)
        base = r * row_step + c * point_step
        for off, v in zip(offsets, p):
            data[base + off:base + off + 4] = struct.pack(fmt, v)
    msg = PointCloud2()
    msg.header.frame_id = 'odom'
    msg.height, msg.width = height, width
    msg.fields = [PointField(name=n, offset=o, datatype=dtype, count=1)
                  for n, o in zip('xyz', offsets)] + list(extra_fields)
    msg.is_bigendian = big_endian
    msg.point_step, msg.row_step = point_step, row_step
    msg.data = bytes(data)
    return msg


PTS = np.array([[1.0, 2.0, 3.0], [-1.5, 0.25, 0.0], [4.0, -2.0, 1.0], [0.1, 0.2, 0.3]])


@pytest.mark.parametrize('layout', [
    {}, {'point_step': 12}, {'point_step': 32, 'offsets': (8, 16, 24)},
    {'offsets': (4, 0, 8)}, {'row_pad': 7, 'height': 2}, {'big_endian': True},
    {'point_step': 20, 'offsets': (12, 4, 16),
     'extra_fields': (PointField(name='intensity', offset=0, datatype=F32, count=1),)},
])
def test_cloud_layouts(layout):
    out = cloud_to_points(make_cloud(PTS, **layout))
    np.testing.assert_allclose(out, PTS, rtol=1e-6)


def test_cloud_drops_nan_and_inf_points():
    pts = np.vstack([PTS, [[np.nan, 0, 0], [0, np.inf, 0]]])
    np.testing.assert_allclose(cloud_to_points(make_cloud(pts)), PTS, rtol=1e-6)


def test_cloud_round_trip_and_empty():
    np.testing.assert_allclose(cloud_to_points(points_to_cloud(PTS, Time(), 'odom')), PTS,
                               rtol=1e-6)
    assert cloud_to_points(points_to_cloud(np.zeros((0, 3)), Time(), 'odom')).shape == (0, 3)


@pytest.mark.parametrize('mutate, words', [
    (lambda m: setattr(m, 'fields', m.fields[:2]), "no 'z' field"),
    (lambda m: setattr(m.fields[0], 'datatype', F64), 'not a float32'),
    (lambda m: setattr(m, 'data', m.data[:-5]), 'bytes, needs'),
    (lambda m: setattr(m, 'row_step', 3), 'row_step'),
    (lambda m: setattr(m, 'point_step', 8), 'does not fit point_step'),
    (lambda m: setattr(m.fields[1], 'count', 3), 'not a float32 scalar'),
    (lambda m: (setattr(m, 'height', 2000), setattr(m, 'width', 1000)),
     '2000000 points: more than the 1000000'),
])
def test_malformed_clouds_are_rejected(mutate, words):
    msg = make_cloud(PTS)
    mutate(msg)
    with pytest.raises(Rejected, match=words):
        cloud_to_points(msg)


def scan(ranges, inc=0.5, a0=-0.5, lo=0.1, hi=10.0):
    m = LaserScan()
    m.header.frame_id = 'base_link'
    m.angle_min, m.angle_increment = a0, inc
    m.angle_max = a0 + inc * (len(ranges) - 1)
    m.range_min, m.range_max = lo, hi
    m.ranges = [float(r) for r in ranges]
    return m


def test_scan_to_points_honours_limits_and_non_finite():
    pts = scan_to_points(scan([1.0, math.inf, math.nan, 0.05, 20.0, 2.0]))
    np.testing.assert_allclose(pts, [[math.cos(-0.5), math.sin(-0.5), 0.0],
                                     [2 * math.cos(2.0), 2 * math.sin(2.0), 0.0]])


@pytest.mark.parametrize('kw', [{'inc': 0.0}, {'inc': math.nan}, {'lo': 5.0, 'hi': 1.0},
                                {'lo': -1.0}, {'hi': math.inf}])
def test_bad_scans_are_rejected(kw):
    with pytest.raises(Rejected):
        scan_to_points(scan([1.0, 2.0], **kw))


def test_odometry_round_trip_and_rejections():
    msg = state_to_odom(np.array([1.0, 2.0, -0.5]), 0.7, 0.2, 0.1, -0.05, Time(), 'odom',
                        'base_link')
    state, rot = odom_to_state(msg)
    np.testing.assert_allclose(state.position, [1.0, 2.0, -0.5])
    assert state.yaw == pytest.approx(0.7) and state.v == pytest.approx(0.2)
    assert state.w == pytest.approx(0.1) and state.vz == pytest.approx(-0.05)
    np.testing.assert_allclose(body_to_odom(np.array([[1.0, 0.0, 0.0]]), state.position, rot),
                               [[1 + math.cos(0.7), 2 + math.sin(0.7), -0.5]])
    for field, value in (('x', math.nan), ('w', 0.0)):
        bad = state_to_odom(np.zeros(3), 0.0, 0, 0, 0, Time(), 'odom', 'base_link')
        q = bad.pose.pose.orientation
        if field == 'w':
            q.z = q.w = 0.0
        else:
            bad.pose.pose.position.x = value
        with pytest.raises(Rejected):
            odom_to_state(bad)
    bad = state_to_odom(np.zeros(3), 0.0, 0, 0, 0, Time(), 'odom', 'base_link')
    bad.twist.twist.linear.x = math.inf
    with pytest.raises(Rejected, match='twist'):
        odom_to_state(bad)


def test_non_normalised_quaternion_is_normalised():
    msg = state_to_odom(np.zeros(3), 0.3, 0, 0, 0, Time(), 'odom', 'base_link')
    q = msg.pose.pose.orientation
    q.z, q.w = q.z * 5.0, q.w * 5.0
    assert odom_to_state(msg)[0].yaw == pytest.approx(0.3)


def test_goal_with_nan_is_rejected():
    g = PoseStamped()
    g.pose.orientation.w = 1.0
    g.pose.position.x = 2.0
    np.testing.assert_allclose(goal_to_array(g), [2.0, 0.0, 0.0])
    g.pose.position.y = math.nan
    with pytest.raises(Rejected):
        goal_to_array(g)
