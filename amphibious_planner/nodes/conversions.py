"""
Message <-> numpy conversion for every node, in one place (no sensor_msgs_py needed).

Every ``*_to_*`` reader returns its result or raises :class:`Rejected` with a short reason
that the node logs (throttled) and counts; none of them lets a non-finite value through.
"""

import math
from typing import Sequence, Tuple

from builtin_interfaces.msg import Time
from geometry_msgs.msg import (Point, Pose, PoseStamped, Quaternion, TransformStamped, Twist,
                               Vector3)
from nav_msgs.msg import Odometry, Path
import numpy as np
from sensor_msgs.msg import LaserScan, PointCloud2, PointField
from std_msgs.msg import ColorRGBA, Header

from ..core.dynamic_window import RobotState
from ..core.frames import matrix_quaternion, quaternion_matrix, yaw_matrix
from ..core.sensor_points import MAX_COORD, robot_state, scan_points


class Rejected(ValueError):
    """A message that cannot be used; the text says why."""


#: Speeds beyond this (m/s, rad/s) in odometry are rejected.
MAX_RATE = 1e3


# ----------------------------------------------------------------------------- time
def sec_to_stamp(t: float) -> Time:
    """Return seconds as a builtin_interfaces/Time (clamped at 0)."""
    t = max(0.0, float(t))
    sec = int(math.floor(t))
    return Time(sec=sec, nanosec=min(999_999_999, int(round((t - sec) * 1e9))))


# ----------------------------------------------------------------------------- poses
def quaternion_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Return the rotation matrix of a quaternion; Rejected if not finite or zero."""
    try:
        return quaternion_matrix(x, y, z, w)
    except ValueError as e:
        raise Rejected(f'invalid quaternion: {e}') from None


def yaw_to_quaternion(yaw: float) -> Quaternion:
    """Return the quaternion of a rotation by ``yaw`` about z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def pose_to_array(pose: Pose) -> Tuple[np.ndarray, np.ndarray]:
    """Return (position (3,), rotation (3, 3)) of a pose; Rejected if not finite."""
    p = np.array([pose.position.x, pose.position.y, pose.position.z], dtype=float)
    if not np.all(np.isfinite(p)):
        raise Rejected(f'non-finite position {p.tolist()}')
    if np.any(np.abs(p) > MAX_COORD):
        raise Rejected(f'position {p.tolist()} beyond {MAX_COORD:g} m')
    o = pose.orientation
    return p, quaternion_to_matrix(o.x, o.y, o.z, o.w)


def odom_to_state(msg: Odometry) -> Tuple[RobotState, np.ndarray]:
    """
    Convert odometry (pose in the odometry frame, twist in the body frame, REP 105).

    :return: (state, rotation (3, 3) body -> odom).
    """
    position, rot = pose_to_array(msg.pose.pose)
    lin = msg.twist.twist.linear
    ang = msg.twist.twist.angular
    vel = np.array([lin.x, lin.y, lin.z, ang.z], dtype=float)
    if not np.all(np.isfinite(vel)):
        raise Rejected(f'non-finite twist {vel.tolist()}')
    if np.any(np.abs(vel) > MAX_RATE):
        raise Rejected(f'twist {vel.tolist()} beyond {MAX_RATE:g}')
    return robot_state(position, rot, vel[:3], float(vel[3])), rot


def goal_to_array(msg: PoseStamped) -> np.ndarray:
    """Return the goal position (3,); Rejected if not finite."""
    p, _ = pose_to_array(msg.pose)
    return p


def state_to_odom(position: np.ndarray, yaw: float, v: float, w: float, vz: float,
                  stamp: Time, frame: str, child: str) -> Odometry:
    """Build an Odometry message of a level body (twist in the body frame)."""
    return pose_to_odom(position, yaw_matrix(yaw), np.array([v, 0.0, vz]), w, stamp, frame,
                        child)


def pose_to_odom(position: np.ndarray, rotation: np.ndarray, linear: np.ndarray,
                 yaw_rate: float, stamp: Time, frame: str, child: str) -> Odometry:
    """Build an Odometry message: pose in ``frame``, body-frame linear velocity, yaw rate."""
    msg = Odometry()
    msg.header = Header(stamp=stamp, frame_id=frame)
    msg.child_frame_id = child
    msg.pose.pose.position = Point(x=float(position[0]), y=float(position[1]),
                                   z=float(position[2]))
    x, y, z, w = matrix_quaternion(rotation)
    msg.pose.pose.orientation = Quaternion(x=float(x), y=float(y), z=float(z), w=float(w))
    msg.twist.twist.linear = Vector3(x=float(linear[0]), y=float(linear[1]),
                                     z=float(linear[2]))
    msg.twist.twist.angular = Vector3(x=0.0, y=0.0, z=float(yaw_rate))
    return msg


def pose_to_transform(translation: np.ndarray, rotation: np.ndarray, stamp: Time,
                      parent: str, child: str) -> TransformStamped:
    """Build the TransformStamped of ``child`` in ``parent`` (rotation: child -> parent)."""
    t = TransformStamped()
    t.header = Header(stamp=stamp, frame_id=parent)
    t.child_frame_id = child
    t.transform.translation = Vector3(x=float(translation[0]), y=float(translation[1]),
                                      z=float(translation[2]))
    x, y, z, w = matrix_quaternion(rotation)
    t.transform.rotation = Quaternion(x=float(x), y=float(y), z=float(z), w=float(w))
    return t


# ----------------------------------------------------------------------------- clouds
_FLOAT32 = PointField.FLOAT32


#: Points a cloud may hold (a 128-beam 3-D lidar sweep has about 260 000; ``bench step``
#: runs clouds of 100 000 within the cycle).
MAX_CLOUD_POINTS = 1_000_000


def cloud_to_points(msg: PointCloud2) -> np.ndarray:
    """
    Extract x, y, z from a PointCloud2 of any float32 layout; NaN / inf points dropped.

    Honours ``point_step``, ``row_step``, ``height`` and ``is_bigendian``; needs the x, y
    and z fields to be FLOAT32 scalars inside the point.

    :return: (N, 3) float64.
    :raises Rejected: missing or non-float32 fields, inconsistent steps or a short buffer.
    """
    fields = {f.name: f for f in msg.fields}
    offsets = []
    for name in ('x', 'y', 'z'):
        f = fields.get(name)
        if f is None:
            raise Rejected(f'cloud has no {name!r} field')
        if f.datatype != _FLOAT32 or f.count not in (0, 1):
            raise Rejected(f'cloud field {name!r} is not a float32 scalar '
                           f'(datatype {f.datatype}, count {f.count})')
        if f.offset + 4 > msg.point_step:
            raise Rejected(f'cloud field {name!r} at offset {f.offset} does not fit '
                           f'point_step {msg.point_step}')
        offsets.append(int(f.offset))
    width, height = int(msg.width), int(msg.height)
    n = width * height
    if n == 0:
        return np.zeros((0, 3))
    if n > MAX_CLOUD_POINTS:
        raise Rejected(f'cloud of {width} x {height} = {n} points: more than the '
                       f'{MAX_CLOUD_POINTS} a cycle may take (downsample it upstream)')
    if msg.row_step < width * msg.point_step:
        raise Rejected(f'row_step {msg.row_step} < width {width} * point_step '
                       f'{msg.point_step}')
    need = (height - 1) * msg.row_step + width * msg.point_step
    try:
        buf = np.frombuffer(memoryview(msg.data), dtype=np.uint8)
    except TypeError:               # a plain list of ints
        buf = np.asarray(msg.data, dtype=np.uint8)
    if len(buf) < need:
        raise Rejected(f'cloud data has {len(buf)} bytes, needs {need}')
    step = int(msg.point_step)
    if height > 1 and msg.row_step != width * step:
        # rows with padding: gather them into one dense block first
        rows = np.lib.stride_tricks.as_strided(buf, shape=(height, width * step),
                                               strides=(msg.row_step, 1))
        buf = np.ascontiguousarray(rows).reshape(-1)
    # One record per point with x, y, z at their offsets: strided float32 reads, no
    # per-field byte copies and no reduction across the (N, 3) rows (0.43 -> 0.04 ms at
    # 10 000 points).
    f4 = '>f4' if msg.is_bigendian else '<f4'
    record = np.dtype({'names': ['x', 'y', 'z'], 'formats': [f4] * 3, 'offsets': offsets,
                       'itemsize': step})
    rec = buf[:n * step].view(record)
    out = np.empty((n, 3))
    keep = np.ones(n, dtype=bool)
    for k, name in enumerate(('x', 'y', 'z')):
        col = out[:, k]
        col[:] = rec[name]
        keep &= np.abs(col) <= MAX_COORD                # drops NaN and inf too
    return out if keep.all() else out[keep]


def points_to_cloud(points: np.ndarray, stamp: Time, frame: str) -> PointCloud2:
    """Build a dense x, y, z float32 PointCloud2 from (N, 3) points."""
    pts = np.asarray(points, dtype='<f4').reshape(-1, 3)
    msg = PointCloud2()
    msg.header = Header(stamp=stamp, frame_id=frame)
    msg.height = 1
    msg.width = len(pts)
    msg.fields = [PointField(name=n, offset=4 * i, datatype=_FLOAT32, count=1)
                  for i, n in enumerate('xyz')]
    msg.is_bigendian = False
    msg.point_step = 12
    msg.row_step = 12 * len(pts)
    msg.is_dense = True
    msg.data = pts.tobytes()
    return msg


def scan_to_points(msg: LaserScan) -> np.ndarray:
    """
    Turn a LaserScan into points in the scan's frame (z = 0) (:func:`scan_points`).

    :raises Rejected: a zero or non-finite angle increment, more than one turn, bad limits.
    """
    try:
        return scan_points(msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min,
                           msg.range_max)
    except ValueError as e:
        raise Rejected(str(e)) from None


def points_to_scan(ranges: np.ndarray, angle_min: float, angle_increment: float,
                   range_min: float, range_max: float, stamp: Time, frame: str,
                   scan_time: float) -> LaserScan:
    """Build a LaserScan (ranges in m; +-inf and NaN pass as they are, REP 117)."""
    msg = LaserScan()
    msg.header = Header(stamp=stamp, frame_id=frame)
    msg.angle_min = float(angle_min)
    msg.angle_increment = float(angle_increment)
    msg.angle_max = float(angle_min + angle_increment * (len(ranges) - 1))
    msg.range_min, msg.range_max = float(range_min), float(range_max)
    msg.scan_time = float(scan_time)
    msg.ranges = np.asarray(ranges, dtype=np.float32).tolist()
    return msg


def body_to_odom(points: np.ndarray, position: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Transform (N, 3) body-frame points with the odometry pose."""
    return np.asarray(points, float) @ rot.T + position[None, :]


# ----------------------------------------------------------------------------- outputs
def command_to_twist(command: Sequence[float]) -> Twist:
    """Body-frame Twist from [v, omega, v_z]; everything else 0."""
    t = Twist()
    t.linear.x = float(command[0])
    t.linear.z = float(command[2])
    t.angular.z = float(command[1])
    return t


def rollout_to_path(positions: np.ndarray, yaws: np.ndarray, stamp: Time,
                    frame: str) -> Path:
    """Build the nav_msgs/Path of one rollout ((T, 3) positions, (T,) yaws)."""
    path = Path()
    path.header = Header(stamp=stamp, frame_id=frame)
    for p, yaw in zip(positions, yaws):
        ps = PoseStamped()
        ps.header = path.header
        ps.pose.position = Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
        ps.pose.orientation = yaw_to_quaternion(float(yaw))
        path.poses.append(ps)
    return path


def score_colour(score: float, lo: float, hi: float, alpha: float = 0.6) -> ColorRGBA:
    """Red (worst) .. green (best); grey for inadmissible (non-finite) scores."""
    if not math.isfinite(score):
        return ColorRGBA(r=0.5, g=0.5, b=0.5, a=0.25)
    s = 0.0 if hi - lo < 1e-12 else (score - lo) / (hi - lo)
    return ColorRGBA(r=float(1.0 - s), g=float(s), b=0.1, a=alpha)
