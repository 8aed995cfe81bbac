"""
Amphibious dynamics: per-medium limit sets and their blending during a transition.

Sits between the medium decision (:mod:`medium_detector`) and the planner: the dynamics
server holds one :class:`DynamicLimits` per medium and, when the medium changes, moves the
*active* set to the new one linearly over ``transition_steps`` control periods (paper,
section 5.2: 0 steps switches at once, 20 blends).
"""

from dataclasses import dataclass
from typing import Mapping, Optional

import numpy as np

from .parameters import LIMIT_DEFAULTS, LIMIT_FIELDS

MEDIA = ('land', 'water')


@dataclass(frozen=True)
class DynamicLimits:
    """
    Velocity and acceleration limits of one medium (or a blend of two).

    Speeds m/s, yaw rate rad/s, accelerations m/s^2 and rad/s^2.  The yaw rate range is
    symmetric, [-max_yaw_rate, max_yaw_rate]; heave likewise.
    """

    max_speed: float
    min_speed: float
    max_yaw_rate: float
    max_accel: float
    max_decel: float
    max_yaw_accel: float
    max_heave_speed: float
    max_heave_accel: float

    @staticmethod
    def for_medium(medium: str) -> 'DynamicLimits':
        """Return the default (paper Table 1 + docs/paper.md) set of ``medium``."""
        return DynamicLimits(**LIMIT_DEFAULTS[medium])

    @staticmethod
    def from_mapping(values: Mapping[str, float], prefix: str = '') -> 'DynamicLimits':
        """Build from ``values[prefix + field]`` for every field."""
        return DynamicLimits(**{k: float(values[prefix + k]) for k in LIMIT_FIELDS})

    def as_array(self) -> np.ndarray:
        """Return the fields as a float64 vector in ``LIMIT_FIELDS`` order."""
        return np.array([getattr(self, k) for k in LIMIT_FIELDS], dtype=float)

    def problems(self) -> Optional[str]:
        """Return why this set is unusable, or None when it is valid."""
        for k in LIMIT_FIELDS:
            v = getattr(self, k)
            if not np.isfinite(v):
                return f'{k} is not finite ({v})'
            if k != 'min_speed' and v < 0.0:
                return f'{k} must be >= 0, got {v}'
        if self.min_speed > self.max_speed:
            return f'min_speed {self.min_speed} exceeds max_speed {self.max_speed}'
        if self.max_speed > 0.0 and self.max_accel <= 0.0:
            return 'max_accel must be > 0 when max_speed > 0'
        if self.max_speed > 0.0 and self.max_decel <= 0.0:
            return 'max_decel must be > 0 when max_speed > 0 (the robot must be able to stop)'
        if self.max_yaw_rate > 0.0 and self.max_yaw_accel <= 0.0:
            return 'max_yaw_accel must be > 0 when max_yaw_rate > 0'
        if self.max_heave_speed > 0.0 and self.max_heave_accel <= 0.0:
            return 'max_heave_accel must be > 0 when max_heave_speed > 0'
        return None

    def contains(self, v: float, w: float, vz: float, tol: float = 1e-9) -> bool:
        """Return True if the command (v, w, vz) lies inside this set's velocity limits."""
        return (self.min_speed - tol <= v <= self.max_speed + tol
                and abs(w) <= self.max_yaw_rate + tol
                and abs(vz) <= self.max_heave_speed + tol)


def blend(a: DynamicLimits, b: DynamicLimits, s: float) -> DynamicLimits:
    """
    Linear interpolation between two limit sets: ``s`` = 0 gives ``a``, 1 gives ``b``.

    Every field of a convex combination of valid sets stays within both sets' range, so
    a blend of valid sets is valid.
    """
    s = float(np.clip(s, 0.0, 1.0))
    if s == 1.0:
        return b
    va, vb = a.as_array(), b.as_array()
    return DynamicLimits(*((1.0 - s) * va + s * vb))


class LimitBlender:
    """
    The active limit set, following the medium over ``transition_steps`` control periods.

    Call :meth:`set_medium` when the medium changes and :meth:`step` once per control
    period.  A change during a blend starts a new blend from wherever the active set is,
    so the active set is always continuous.  ``unknown`` keeps the current set.
    """

    def __init__(self, limits: Mapping[str, DynamicLimits], transition_steps: int,
                 initial_medium: str = 'land'):
        self._limits = dict(limits)
        self._steps = int(transition_steps)
        self._target_medium = initial_medium
        self._active = self._limits[initial_medium]
        self._from = self._active
        self._k = self._steps

    @property
    def active(self) -> DynamicLimits:
        """Return the limit set in force now."""
        return self._active

    @property
    def target_medium(self) -> str:
        """Return the medium the active set is moving to (or has reached)."""
        return self._target_medium

    @property
    def progress(self) -> float:
        """Return the fraction of the current blend done, 1.0 when settled."""
        return 1.0 if self._steps == 0 else min(1.0, self._k / self._steps)

    @property
    def blending(self) -> bool:
        """Return True while the active set is between two media."""
        return self.progress < 1.0

    def set_limits(self, limits: Mapping[str, DynamicLimits],
                   transition_steps: Optional[int] = None) -> None:
        """Replace the per-medium sets (and optionally the step count); re-blend smoothly."""
        self._limits = dict(limits)
        if transition_steps is not None:
            self._steps = int(transition_steps)
        self._from = self._active
        self._k = 0
        self._advance(0)

    def set_medium(self, medium: str) -> bool:
        """Start moving to ``medium``'s set; return True if that is a change."""
        if medium not in self._limits or medium == self._target_medium:
            return False
        self._target_medium = medium
        self._from = self._active
        self._k = 0
        self._advance(0)
        return True

    def step(self) -> DynamicLimits:
        """Advance the blend by one control period and return the active set."""
        self._advance(1)
        return self._active

    def _advance(self, n: int) -> None:
        self._k = min(self._k + n, self._steps)
        target = self._limits[self._target_medium]
        if self._steps == 0:
            self._active = target
        else:
            self._active = blend(self._from, target, self._k / self._steps)
