"""
Message <-> numpy conversion for every node, in one place (no sensor_msgs_py needed).

Every ``*_to_*`` reader returns its result or raises :class:`Rejected` with a short reason
that the node logs (throttled) and counts; none of them lets a non-finite value through.
"""

import math
from typing import Sequence, Tuple

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Twist, Vector3
from nav_msgs.msg import Odometry, Path
import numpy as np
from sensor_msgs.msg import LaserScan, PointCloud2, PointField
from std_msgs.msg import ColorRGBA, Header

from ..core.dynamic_window import RobotState


class Rejected(ValueError):
    """A message that cannot be used; the text says why."""


#: Coordinates beyond this (m) are not a robot's or an obstacle's position in any real
#: odometry frame; they are rejected (poses) or dropped (points) like non-finite ones.
MAX_COORD = 1e6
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
    q = np.array([x, y, z, w], dtype=float)
    n = float(np.linalg.norm(q))
    if not np.all(np.isfinite(q)) or n < 1e-6:
        raise Rejected(f'invalid quaternion {q.tolist()}')
    x, y, z, w = q / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def yaw_of(rot: np.ndarray) -> float:
    """Return the heading (rotation about z) of a rotation matrix."""
    return math.atan2(rot[1, 0], rot[0, 0])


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
    vel = np.array([lin.x, lin.z, ang.z], dtype=float)
    if not np.all(np.isfinite(vel)):
        raise Rejected(f'non-finite twist {vel.tolist()}')
    if np.any(np.abs(vel) > MAX_RATE):
        raise Rejected(f'twist {vel.tolist()} beyond {MAX_RATE:g}')
    return RobotState(position, yaw_of(rot), float(lin.x), float(ang.z), float(lin.z)), rot


def goal_to_array(msg: PoseStamped) -> np.ndarray:
    """Return the goal position (3,); Rejected if not finite."""
    p, _ = pose_to_array(msg.pose)
    return p


def state_to_odom(position: np.ndarray, yaw: float, v: float, w: float, vz: float,
                  stamp: Time, frame: str, child: str) -> Odometry:
    """Build an Odometry message (twist in the body frame)."""
    msg = Odometry()
    msg.header = Header(stamp=stamp, frame_id=frame)
    msg.child_frame_id = child
    msg.pose.pose.position = Point(x=float(position[0]), y=float(position[1]),
                                   z=float(position[2]))
    msg.pose.pose.orientation = yaw_to_quaternion(yaw)
    msg.twist.twist.linear = Vector3(x=float(v), y=0.0, z=float(vz))
    msg.twist.twist.angular = Vector3(x=0.0, y=0.0, z=float(w))
    return msg


# ----------------------------------------------------------------------------- clouds
_FLOAT32 = PointField.FLOAT32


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
    Turn a LaserScan into points in the scan's frame (z = 0).

    Ranges that are not finite or outside [range_min, range_max] are dropped.

    :raises Rejected: a zero or non-finite angle increment or bad limits.
    """
    inc = float(msg.angle_increment)
    a0 = float(msg.angle_min)
    if not (math.isfinite(inc) and math.isfinite(a0)) or abs(inc) < 1e-9:
        raise Rejected(f'angle_increment {inc} / angle_min {a0} unusable')
    lo, hi = float(msg.range_min), float(msg.range_max)
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0.0 or hi <= lo:
        raise Rejected(f'range limits [{lo}, {hi}] unusable')
    r = np.asarray(msg.ranges, dtype=float)
    ang = a0 + inc * np.arange(len(r))
    ok = np.isfinite(r) & (r >= lo) & (r <= hi) & (r <= MAX_COORD)
    r, ang = r[ok], ang[ok]
    return np.stack([r * np.cos(ang), r * np.sin(ang), np.zeros_like(r)], axis=1)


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
