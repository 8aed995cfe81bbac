"""
Rigid transforms between the planner's frames: sensor mounts, the body, odometry.

Sensor data may arrive in any frame with a known transform to ``base_link`` (REP 105):
the planner's ``sensor_transforms`` parameter lists them, one ``"<frame_id> x y z roll
pitch yaw"`` string each (metres, radians, parent ``base_link``; roll, pitch, yaw about the
fixed x, y, z axes as in URDF and tf2).  Points go sensor -> ``base_link`` (the mount) ->
``odom`` (the odometry pose of the same moment).
"""

from dataclasses import dataclass
import math
from typing import Dict, Iterable

import numpy as np


def wrap_angle(angle):
    """Wrap an angle (a float or an array), rad, into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class Transform:
    """``p_parent = rotation @ p_child + translation``: rotation (3, 3), translation (3,) m."""

    rotation: np.ndarray
    translation: np.ndarray

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Transform (N, 3) points from the child frame into the parent frame."""
        return np.asarray(points, float).reshape(-1, 3) @ self.rotation.T + \
            self.translation[None, :]

    def then(self, parent: 'Transform') -> 'Transform':
        """Chain this transform with ``parent``'s (child -> this parent -> its parent)."""
        return Transform(parent.rotation @ self.rotation,
                         parent.rotation @ self.translation + parent.translation)


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), fixed axes (URDF, tf2 ``setRPY``); (3, 3)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """
    Rotation matrix of a quaternion of any non-zero length; (3, 3).

    The components are scaled by the largest first, so a length that overflows a float
    (1e300, 1e300) still normalises.

    :raises ValueError: a non-finite component, or a quaternion of (near) zero length.
    """
    q = np.array([x, y, z, w], dtype=float)
    if not np.all(np.isfinite(q)):
        raise ValueError(f'non-finite quaternion {q.tolist()}')
    big = float(np.abs(q).max())
    if big == 0.0:
        raise ValueError(f'zero quaternion {q.tolist()}')
    q = q / big
    n = float(np.linalg.norm(q))
    if big * n < 1e-6:
        raise ValueError(f'quaternion {q.tolist()} of length {big * n:g} (not a rotation)')
    x, y, z, w = q / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def matrix_quaternion(rot: np.ndarray) -> np.ndarray:
    """Return the unit quaternion (x, y, z, w) of a rotation matrix, w >= 0."""
    m = np.asarray(rot, dtype=float)
    t = float(np.trace(m))
    if t > 0.0:
        s = math.sqrt(t + 1.0) * 2.0
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s,
             0.25 * s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(max(1.0 + m[i, i] - m[j, j] - m[k, k], 1e-300)) * 2.0
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
    q = np.array(q) / np.linalg.norm(q)
    return -q if q[3] < 0.0 else q


def yaw_matrix(yaw: float) -> np.ndarray:
    """Return the rotation about z by ``yaw``; (3, 3)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_of(rot: np.ndarray) -> float:
    """Heading of a rotation matrix: the angle of its x axis in the horizontal plane, rad."""
    return math.atan2(rot[1, 0], rot[0, 0])


def parse_sensor_transforms(entries: Iterable[str]) -> Dict[str, Transform]:
    """
    Parse ``sensor_transforms`` entries into {frame_id: sensor -> base_link}.

    :raises ValueError: naming the entry, for anything but a frame name and six finite
        numbers, or a frame given twice.
    """
    out: Dict[str, Transform] = {}
    for i, entry in enumerate(entries):
        parts = str(entry).split()
        where = f'sensor_transforms[{i}] {str(entry)[:80]!r}'
        if len(parts) != 7:
            raise ValueError(f'{where}: expected "<frame_id> x y z roll pitch yaw" '
                             f'(7 fields), got {len(parts)}')
        frame = parts[0]
        try:
            values = [float(v) for v in parts[1:]]
        except ValueError:
            raise ValueError(f'{where}: x y z roll pitch yaw must be numbers') from None
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f'{where}: x y z roll pitch yaw must be finite')
        if any(abs(v) > 100.0 for v in values[:3]):
            raise ValueError(f'{where}: a sensor more than 100 m from base_link')
        if frame in out:
            raise ValueError(f'{where}: frame {frame!r} is given twice')
        out[frame] = Transform(rpy_matrix(*values[3:]), np.array(values[:3]))
    return out
