"""
What the planner node keeps of its inputs between cycles, without ROS.

:class:`Cached` is the latest message of one input with its receive times;
:class:`ObstacleInputs` merges the fresh cloud and scan points into the one array a cycle
plans with, and knows when an obstacle set built ahead of the cycle serves it;
:class:`LimitsFollower` keeps the active limits the dynamics server's ``active.*``
parameters give, from its answers to polls and from parameter events.
"""

from dataclasses import dataclass
import math
import time
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from ..core.dynamics import DynamicLimits
from ..core.parameters import LIMIT_FIELDS


class Cached:
    """The latest message of one input with its receive time (node clock and steady, s)."""

    __slots__ = ('value', 'stamp', 'steady')

    def __init__(self):
        self.value = None
        self.stamp: Optional[float] = None
        self.steady: Optional[float] = None

    def take(self, value, now: float, steady: Optional[float] = None) -> None:
        """Cache ``value`` received at ``now`` (node clock; steady clock: now unless given)."""
        self.value, self.stamp = value, now
        self.steady = time.monotonic() if steady is None else steady

    def forget_times(self) -> None:
        """Forget when it came (the clock went back): it is no longer fresh."""
        self.stamp = self.steady = None

    def fresh(self, now: float, timeout: float) -> bool:
        """Whether a value is cached and came at most ``timeout`` before ``now``."""
        return self.value is not None and self.stamp is not None and \
            now - self.stamp <= timeout


@dataclass
class BuiltSet:
    """Points whose obstacle set was built ahead of the cycle."""

    points: np.ndarray
    since: float                    # receive time of their oldest part, s


class ObstacleInputs:
    """
    The obstacle points from the cloud and the scan, as one array per cycle.

    :meth:`points` returns the same array object until a part is new or goes stale (so the
    planner can tell a set it built ahead of time is for these points); then it marks the
    points :attr:`due` for building ahead of the cycle.
    """

    def __init__(self):
        self.cloud = Cached()
        self.scan = Cached()
        self.due = False                    # the newest points' set is still to be built
        self.prepared: Optional[BuiltSet] = None
        self._from: tuple = ()
        self._since = math.inf              # receive time of the oldest part
        self._points = np.zeros((0, 3))

    def points(self, now: float, timeout: float) -> Tuple[np.ndarray, bool]:
        """Return (the fresh points as one array, whether that array is new)."""
        fresh = [c for c in (self.cloud, self.scan) if c.fresh(now, timeout)]
        if len(fresh) == len(self._from) and \
                all(c.value is a for c, a in zip(fresh, self._from)):
            return self._points, False
        self._from = tuple(c.value for c in fresh)
        self._since = min((c.stamp for c in fresh), default=math.inf)
        self._points = fresh[0].value if len(fresh) == 1 else \
            np.vstack(self._from) if fresh else np.zeros((0, 3))
        self.due = True                     # new points, or a part went stale
        return self._points, True

    def for_cycle(self, points: np.ndarray, now: float, timeout: float) -> np.ndarray:
        """
        Return the points a cycle plans with, given the newest ``points``.

        The newest, unless their set is still to be built (they arrived just before this
        cycle's odometry): then the points of the last set built, while all of them are
        within ``timeout``, so the cycle does not build a set itself.
        """
        p = self.prepared
        if self.due and p is not None and p.points is not points and now - p.since <= timeout:
            return p.points
        return points

    def built(self, points: np.ndarray, ok: bool) -> None:
        """Note that a set of ``points`` was built ahead of the cycle (``ok``) or not."""
        self.prepared = BuiltSet(points, self._since) if ok else None

    def forget_times(self) -> None:
        """Forget when the points came (the clock went back): none is fresh."""
        self.cloud.forget_times()
        self.scan.forget_times()


class LimitsFollower:
    """
    The active limits as the dynamics server states them (``<prefix><field>`` values).

    A poll's answer that was asked before the latest parameter event is dropped (it may be
    older than the event); an event's values are merged into the last full set.  An
    incomplete set is ignored; an invalid one is refused and the last limits are kept.
    """

    def __init__(self, fields: Sequence[str] = LIMIT_FIELDS, prefix: str = 'active.'):
        self.names = tuple(prefix + f for f in fields)
        self.prefix = prefix
        self.limits: Optional[DynamicLimits] = None
        self.last_event = -math.inf         # steady time of the latest event, s
        self._values: Dict[str, float] = {}

    def event(self, update: Dict[str, float], now: Optional[float] = None) -> Optional[str]:
        """Take an event's changed values (steady time ``now``); return why refused, or None."""
        if not update:
            return None
        self.last_event = time.monotonic() if now is None else now
        merged = dict(self._values)
        merged.update(update)
        return self.take(merged)

    def answer(self, values: Dict[str, float], asked: float) -> Optional[str]:
        """Take a poll's answer asked at steady time ``asked``; return why refused, or None."""
        if self.last_event >= asked:
            return None     # an event came since the question: the answer may be older
        return self.take(values)

    def take(self, values: Dict[str, float]) -> Optional[str]:
        """Take a full set of values; return why refused, or None."""
        if not all(n in values for n in self.names):
            return None
        limits = DynamicLimits.from_mapping(values, self.prefix)
        problem = limits.problems()
        if problem:
            return f'invalid active limits ({problem}); keeping the last'
        self._values = dict(values)
        self.limits = limits
        return None
