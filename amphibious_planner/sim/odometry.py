"""
Odometry as a robot has it: dead reckoning from the body's velocity, drifting from the truth.

The robot measures its velocity over ground in the body frame (leg odometry on land, a
Doppler velocity log under water) and its yaw rate (a gyro); roll and pitch come from the
IMU's gravity vector and are taken as true.  Each run draws, from its seed:

* a speed scale error ``s`` ~ N(0, ``scale_std``), clipped to +-``scale_max``: every
  measured velocity is (1 + s) times the true one;
* a gyro bias ``b`` ~ N(0, ``yaw_bias_std``) rad/s, clipped to +-``yaw_bias_max``;

and every sample adds white noise (``speed_noise``, ``yaw_rate_noise``).  The pose is the
integral of the measured velocity rotated by the integrated heading (trapezoid rule at the
update rate).  Over a run of length L metres and T seconds the position error is bounded by
``|s| L + |b| T L / 2`` plus the integrated noise (:meth:`OdometryErrors.bound`).
The truth is never given to the planner; it is published apart, for scoring only.
"""

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from .plant import Truth
from ..core.frames import wrap_angle


@dataclass(frozen=True)
class OdometryErrors:
    """
    The error model: a navigation-grade velocity-aided dead reckoning.

    A Doppler velocity log or leg odometry with a calibrated tactical gyro: the kind a
    robot that must stop within 0.2 m of a goal it cannot see needs.

    :param scale_std: 0.1 % speed scale error (1 sigma), clipped at ``scale_max`` (0.3 %).
    :param yaw_bias_std: gyro bias after calibration, 1e-5 rad/s (2 deg/h), clipped at
        ``yaw_bias_max`` (3e-5 rad/s).
    :param speed_noise: m/s per sample, white.
    :param yaw_rate_noise: rad/s per sample, white.

    With it a 15 m, 120 s run ends 2-5 cm off (``odometry_error_m``); a MEMS gyro's
    20 deg/h (1e-4 rad/s) gives 10-15 cm, which the goal tolerance must then allow.
    """

    scale_std: float = 0.001
    scale_max: float = 0.003
    yaw_bias_std: float = 1e-5
    yaw_bias_max: float = 3e-5
    speed_noise: float = 0.005
    yaw_rate_noise: float = 0.001

    def bound(self, length: float, duration: float, dt: float, sigmas: float = 4.0) -> float:
        """
        Largest position error after ``length`` m in ``duration`` s (updates every ``dt``).

        Scale and bias at their clip limits, the noise random walk at ``sigmas`` standard
        deviations: speed noise integrates to sigma sqrt(T dt); the heading's noise
        (sigma_w sqrt(T dt)) swings the path by at most that angle times L.
        """
        walk = math.sqrt(duration * dt)
        return (self.scale_max * length + 0.5 * self.yaw_bias_max * duration * length
                + sigmas * (self.speed_noise * walk * math.sqrt(3.0)
                            + self.yaw_rate_noise * walk * length))


class DeadReckoning:
    """
    The odometry pose (``odom`` frame, which starts at the true start pose) and twist.

    Each update integrates the body's true motion since the last one, as a velocity sensor
    sampled far faster than the update rate would (so a body that bounces on the shore
    between two updates is not aliased), and adds the error model to it: the displacement
    in the body frame scaled by (1 + s) plus noise, the heading change plus the gyro bias
    and noise; the displacement is rotated by the odometry's own heading.

    :param start: the truth at the start (odom's origin coincides with it).
    """

    def __init__(self, start: Truth, errors: OdometryErrors = OdometryErrors(),
                 seed: Optional[int] = 0):
        rng = np.random.default_rng(seed)
        self.errors = errors
        self.scale = float(np.clip(rng.normal(0.0, errors.scale_std), -errors.scale_max,
                                   errors.scale_max))
        self.yaw_bias = float(np.clip(rng.normal(0.0, errors.yaw_bias_std),
                                      -errors.yaw_bias_max, errors.yaw_bias_max))
        self._rng = rng
        self.position = start.position.astype(float).copy()
        self.yaw = start.yaw
        self.rotation = start.rotation.copy()
        self.linear = np.zeros(3)           # body frame, m/s (what odometry's twist says)
        self.yaw_rate = 0.0
        self._last = start
        self.t = start.t

    def update(self, truth: Truth) -> None:
        """Integrate the motion from the last update's truth to ``truth``."""
        dt = truth.t - self.t
        if dt <= 0.0:
            return
        e = self.errors
        rng = self._rng
        last = self._last
        turn = wrap_angle(truth.yaw - last.yaw)
        # roll and pitch: the attitude with the heading taken out, R_z(-yaw) R
        tilt = _rotate_rows(-truth.yaw, truth.rotation.tolist())
        # the step in the body frame of the middle of the interval: (R_z(mid) tilt)^T dp
        dp = (truth.position - last.position).tolist()
        seen = _transpose_times(tilt, _rotate(-(last.yaw + 0.5 * turn), dp))
        noise = rng.normal(0.0, e.speed_noise, 3).tolist()
        step_body = [(1.0 + self.scale) * v + n * dt for v, n in zip(seen, noise)]
        turn_measured = turn + (self.yaw_bias + float(rng.normal(0.0, e.yaw_rate_noise))) * dt
        mid = self.yaw + 0.5 * turn_measured
        moved = _rotate(mid, _times(tilt, step_body))
        self.position = self.position + np.array(moved)
        self.yaw = wrap_angle(self.yaw + turn_measured)
        # attitude: the odometry heading with the true roll and pitch (the IMU's gravity)
        self.rotation = np.array(_rotate_rows(self.yaw, tilt))
        self.linear = np.array(step_body) / dt
        self.yaw_rate = turn_measured / dt
        self._last = truth
        self.t = truth.t


def _rotate(yaw: float, v):
    """R_z(yaw) v for a 3-vector (list)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]


def _rotate_rows(yaw: float, m):
    """R_z(yaw) M for a 3x3 matrix (nested lists)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return [[c * a - s * b for a, b in zip(m[0], m[1])],
            [s * a + c * b for a, b in zip(m[0], m[1])], list(m[2])]


def _times(m, v):
    """M v for a 3x3 matrix (nested lists) and a 3-vector."""
    return [r[0] * v[0] + r[1] * v[1] + r[2] * v[2] for r in m]


def _transpose_times(m, v):
    """M^T v for a 3x3 matrix (nested lists) and a 3-vector."""
    return [m[0][k] * v[0] + m[1][k] * v[1] + m[2][k] * v[2] for k in range(3)]
