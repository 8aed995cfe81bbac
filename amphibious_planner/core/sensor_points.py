"""
Sensor data to planning points, and odometry to the planner's state.

The node's and the offline loop's one path from what a robot publishes to what
:class:`HybridPlanner` takes.

A scan becomes points in its own frame (:func:`scan_points`); :class:`SensorFrames` says
how a frame reaches ``odom``: the odometry frame itself, the body frame (with the
odometry pose), or a sensor mount (``sensor_transforms``, then the pose).  Only points
that came through a mount are raw sensor data (terrain included); see :mod:`terrain`.
"""

import math
from typing import Mapping, Optional, Tuple

import numpy as np

from .dynamic_window import RobotState
from .frames import Transform, yaw_of

#: Coordinates beyond this (m) are not a robot's or an obstacle's position in any real
#: odometry frame; points beyond it are dropped like non-finite ones.
MAX_COORD = 1e6


def scan_points(ranges: np.ndarray, angle_min: float, angle_increment: float,
                range_min: float, range_max: float) -> np.ndarray:
    """
    Turn a planar scan into points in the scan's frame (z = 0), (N, 3) metres.

    Ranges that are not finite or outside [range_min, range_max] are dropped (REP 117:
    +-inf and NaN carry no point).

    :raises ValueError: a zero or non-finite angle increment, a sweep of more than one
        turn or with non-finite angles, unusable range limits.
    """
    r = np.asarray(ranges, dtype=float).reshape(-1)
    inc = float(angle_increment)
    a0 = float(angle_min)
    if not (math.isfinite(inc) and math.isfinite(a0)) or abs(inc) < 1e-9:
        raise ValueError(f'angle_increment {inc} / angle_min {a0} unusable')
    sweep = abs(inc) * max(len(r) - 1, 0)
    if sweep > 2.0 * math.pi + 1e-6 or abs(a0) > 4.0 * math.pi:
        raise ValueError(f'{len(r)} beams of {inc} rad from {a0} rad: more than one turn')
    lo, hi = float(range_min), float(range_max)
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0.0 or hi <= lo:
        raise ValueError(f'range limits [{lo}, {hi}] unusable')
    ang = a0 + inc * np.arange(len(r))
    ok = np.isfinite(r) & (r >= lo) & (r <= hi) & (r <= MAX_COORD)
    r, ang = r[ok], ang[ok]
    return np.stack([r * np.cos(ang), r * np.sin(ang), np.zeros_like(r)], axis=1)


def robot_state(position: np.ndarray, rotation: np.ndarray, linear: np.ndarray,
                yaw_rate: float) -> RobotState:
    """
    Build the planner's state from odometry: pose in ``odom``, body-frame twist (REP 105).

    Surge is the body x speed, sway the body y speed; heave the vertical speed in
    ``odom`` (the body's twist rotated, so a pitched body's surge is not taken for heave);
    yaw rate about z.
    """
    lin = np.asarray(linear, dtype=float).reshape(3)
    vz = float(rotation[2, 0] * lin[0] + rotation[2, 1] * lin[1] + rotation[2, 2] * lin[2])
    return RobotState(np.asarray(position, dtype=float).reshape(3), yaw_of(rotation),
                      float(lin[0]), float(yaw_rate), vz, float(lin[1]))


class SensorFrames:
    """
    Which frames the planner takes data in, and how they reach ``odom``.

    :param odom: the odometry (planning) frame.
    :param base: the body frame.
    :param mounts: {frame_id: sensor -> base transform}.
    """

    def __init__(self, odom: str, base: str, mounts: Mapping[str, Transform] = None):
        self.odom = odom
        self.base = base
        self.mounts = dict(mounts or {})

    def known(self, frame: str) -> bool:
        """Whether data in ``frame`` can be used."""
        return frame in (self.odom, self.base) or frame in self.mounts

    def describe(self) -> str:
        """List the frames for messages."""
        return ', '.join(repr(f) for f in [self.odom, self.base] + sorted(self.mounts))

    def to_odom(self, frame: str, points: np.ndarray, position: Optional[np.ndarray],
                rotation: Optional[np.ndarray]) -> Tuple[np.ndarray, Optional[np.ndarray]]:
        """
        Transform points in ``frame`` into ``odom`` with the odometry pose.

        :return: (points (N, 3), the sensor's origin in odom when they came through a
            mount, else None).
        :raises KeyError: an unknown frame.
        :raises ValueError: a body or sensor frame before any odometry.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        if frame == self.odom:
            return pts, None
        mount = self.mounts.get(frame)
        if mount is None and frame != self.base:
            raise KeyError(frame)
        if position is None or rotation is None:
            raise ValueError(f'points in {frame!r} before any odometry')
        rot = np.asarray(rotation)
        pos = np.asarray(position, dtype=float)
        if mount is None:
            return pts @ rot.T + pos[None, :], None
        return mount.apply(pts) @ rot.T + pos[None, :], rot @ mount.translation + pos
