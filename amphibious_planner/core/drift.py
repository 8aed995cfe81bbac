"""
The water current as the planner sees it: odometry's motion minus what the fins did.

A swimming fish's controller holds a speed through the water (its fins push against the
water, not the ground), so odometry, which measures motion over the ground, reports that
speed plus the current ``c`` (horizontal, world frame).  In the body frame:

* sway (odometry twist ``linear.y``): a fish cannot swim sideways, so it is the current's
  part across the body, ``n(yaw) . c`` with ``n = (-sin yaw, cos yaw)``;
* surge (``linear.x``) minus the speed through the water the planner's own commands give
  (:class:`WaterSpeed`: each command approached at the acceleration / braking limits) is
  the part along the body, ``a(yaw) . c`` with ``a = (cos yaw, sin yaw)``.

Each sample is one or two scalar measurements of ``c``; their least-squares solution with
exponential forgetting (time constant ``tau``) is the estimate.  Sway counts always; the
surge residual only once the command has been held for :data:`SETTLE_S` (a real fish
follows a change of command with a lag of its own, which the planner's ramp does not
know: counted, it would read as a current).  While the heading and the command stay the
same, the along-body part is known from surge and the across part from sway, so a head
current is seen at once; a small prior keeps an unobserved direction at zero.  Estimates
below :data:`NOISE_FLOOR` are reported as no current, so still water stays exactly still
water.  For water only: on land the ground holds the body, and the estimator is reset.
"""

import math
from typing import Optional

import numpy as np

from .dynamic_window import _ramp
from .dynamics import DynamicLimits

#: Weight, s, of the prior "no current" against each second of evidence.
PRIOR_S = 0.2
#: Longest gap between two samples that still counts as continuous, s.
MAX_GAP_S = 1.0
#: Estimates slower than this are reported as 0, m/s.
NOISE_FLOOR = 0.01
#: The surge residual counts once the command has been held this long, s.
SETTLE_S = 1.5
#: Commands closer than this count as the same, m/s.
HELD_TOLERANCE = 0.005


class WaterSpeed:
    """The surge through the water that the commands give, as the planner models it."""

    def __init__(self):
        self.value: Optional[float] = None

    def advance(self, command: float, limits: DynamicLimits, dt: float) -> None:
        """Approach ``command`` for ``dt`` seconds at the limits' acceleration / braking."""
        if self.value is None or not math.isfinite(command):
            return
        target = min(max(command, limits.min_speed), limits.max_speed)
        # the rollouts' own surge profile (dynamic_window._ramp), one step long
        self.value = float(_ramp(self.value, np.array([target]), limits.max_accel,
                                 limits.max_decel, np.array([dt]))[0, 0])


class DriftEstimator:
    """
    The horizontal current (odom frame) from odometry's residual velocity.

    :param time_constant: forgetting time constant, s; 0 disables the estimate (always 0).
    :param max_speed: the estimate is clipped to this speed, m/s (a bound on believable
        currents; also bounds what bad odometry can do to the rollouts).
    """

    def __init__(self, time_constant: float, max_speed: float):
        self.time_constant = float(time_constant)
        self.max_speed = float(max_speed)
        self.reset()

    def reset(self) -> None:
        """Forget every sample (a new medium, a jump of the clock)."""
        self._info = np.zeros((2, 2))
        self._moment = np.zeros(2)
        self._t: Optional[float] = None
        self._command: Optional[float] = None
        self._held: Optional[float] = None      # the command being held, and since when
        self._held_since = 0.0
        self._limits: Optional[DynamicLimits] = None
        self.water_speed = WaterSpeed()
        self.velocity = np.zeros(3)

    def commanded(self, surge: float, limits: DynamicLimits) -> None:
        """Note the surge command just sent and the limits it was planned under."""
        self._command = float(surge)
        self._limits = limits
        if self._held is None or abs(self._command - self._held) > HELD_TOLERANCE:
            self._held = self._command
            self._held_since = self._t if self._t is not None else 0.0

    def update(self, yaw: float, surge: float, sway: float, t: float) -> np.ndarray:
        """
        Take one odometry sample (body-frame surge and sway, m/s); return the estimate.

        :return: (3,) m/s, the vertical part 0.  Non-finite samples and time going
            backwards are ignored (the estimate is kept).
        """
        if self.time_constant <= 0.0:
            return self.velocity
        if not all(math.isfinite(x) for x in (yaw, surge, sway, t)):
            return self.velocity
        if self._t is None or t < self._t or self.water_speed.value is None:
            self._t = t
            self.water_speed.value = surge      # the first sample: taken as no current
            return self.velocity
        dt = min(t - self._t, MAX_GAP_S)
        self._t = t
        if dt <= 0.0:
            return self.velocity
        if self._command is not None and self._limits is not None:
            self.water_speed.advance(self._command, self._limits, dt)
        cy, sy = math.cos(yaw), math.sin(yaw)
        across = np.array([-sy, cy])
        keep = math.exp(-dt / self.time_constant)
        self._info = keep * self._info + dt * np.outer(across, across)
        self._moment = keep * self._moment + dt * sway * across
        settled = self._held is not None and t - self._held_since >= SETTLE_S and \
            abs(self.water_speed.value - self._held) <= HELD_TOLERANCE
        if settled:
            ahead = np.array([cy, sy])
            self._info += dt * np.outer(ahead, ahead)
            self._moment += dt * (surge - self.water_speed.value) * ahead
        c = np.linalg.solve(self._info + PRIOR_S * np.eye(2), self._moment)
        speed = float(np.hypot(c[0], c[1]))
        if speed < NOISE_FLOOR:
            c = np.zeros(2)
        elif speed > self.max_speed:
            c = c * (self.max_speed / speed)
        self.velocity = np.array([c[0], c[1], 0.0])
        return self.velocity

    def through_water(self, yaw: float, surge: float) -> float:
        """Odometry's surge less the current's part along the body: the fins' speed."""
        return surge - (math.cos(yaw) * self.velocity[0] + math.sin(yaw) * self.velocity[1])


__all__ = ['DriftEstimator', 'NOISE_FLOOR', 'PRIOR_S', 'SETTLE_S', 'WaterSpeed']
