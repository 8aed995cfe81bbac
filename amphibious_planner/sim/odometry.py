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

from .plant import Truth, yaw_matrix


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
        turn = (truth.yaw - last.yaw + math.pi) % (2.0 * math.pi) - math.pi
        # the step in the body frame of the middle of the interval
        mid_true = last.yaw + 0.5 * turn
        tilt = yaw_matrix(-truth.yaw) @ truth.rotation
        step_body = (yaw_matrix(mid_true) @ tilt).T @ (truth.position - last.position)
        step_body = (1.0 + self.scale) * step_body + rng.normal(0.0, e.speed_noise, 3) * dt
        turn_measured = turn + (self.yaw_bias + float(rng.normal(0.0, e.yaw_rate_noise))) * dt
        mid = self.yaw + 0.5 * turn_measured
        self.position = self.position + (yaw_matrix(mid) @ tilt) @ step_body
        self.yaw = (self.yaw + turn_measured + math.pi) % (2.0 * math.pi) - math.pi
        # attitude: the odometry heading with the true roll and pitch (the IMU's gravity)
        self.rotation = yaw_matrix(self.yaw) @ tilt
        self.linear = step_body / dt
        self.yaw_rate = turn_measured / dt
        self._last = truth
        self.t = truth.t
