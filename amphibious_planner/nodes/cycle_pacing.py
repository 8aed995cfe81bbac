"""
Pacing of the planner node's cycles, without ROS.

:class:`CycleCredit` thins odometry-driven cycles to the control rate; :class:`OverrunGuard`
counts cycles that took longer than the control period and decides when the planner works
on a coarser window (:func:`coarse_window`) and when the configured one is back.
"""

from dataclasses import replace
from typing import Optional

from ..core.dynamic_window import DwaParams

#: Cycles in a row over the control period before the window is made coarser, and cycles
#: in a row under half of it before the configured window is back.
DEGRADE_AFTER = 3
RESTORE_AFTER = 100


class CycleCredit:
    """
    Thin odometry-driven cycles to the control rate with a token bucket that tolerates jitter.

    Credit grows by one per control period of receive time (at most :attr:`MAX`) and a
    cycle spends one; a message runs a cycle when at least :attr:`SPEND_AT` is there, so
    over any stretch the cycles never outnumber the periods by more than the burst, and
    odometry at the control rate runs every message however late each one is, up to half
    a period (a fixed minimum gap between cycles would drop the on-time message after a
    late one).  Only odometry-driven cycles spend credit: the watchdog timer doing so could
    phase-lock just before each message and starve them.
    """

    MAX = 1.5
    SPEND_AT = 0.5

    def __init__(self, period: float):
        self.period = period
        self.credit = 0.0
        self._last: Optional[float] = None

    def due(self, now: float) -> bool:
        """Whether the message received at ``now`` (s) runs a cycle."""
        last, self._last = self._last, now
        if last is None or now < last:              # first message, or the clock went back
            self.credit = 1.0
        else:
            self.credit = min(self.MAX, self.credit + (now - last) / self.period)
        if self.credit < self.SPEND_AT:
            return False
        self.credit -= 1.0
        return True


def coarse_window(dwa: DwaParams) -> DwaParams:
    """Return the window with half the samples on every axis (at least 3, heave 1)."""
    return replace(dwa, v_samples=max(3, dwa.v_samples // 2),
                   w_samples=max(3, dwa.w_samples // 2),
                   v_samples_3d=max(3, dwa.v_samples_3d // 2),
                   w_samples_3d=max(3, dwa.w_samples_3d // 2),
                   vz_samples=max(1, dwa.vz_samples // 2))


class OverrunGuard:
    """
    Count cycles over their period, and degrade rather than stall.

    After :data:`DEGRADE_AFTER` of them in a row the planner is to work on a coarser
    window until :data:`RESTORE_AFTER` cycles in a row have taken under half the period.
    """

    DEGRADE = 'degrade'
    RESTORE = 'restore'

    def __init__(self, period_s: float):
        self.period_ms = 1e3 * period_s
        self.overruns = 0               # cycles that took longer than the control period
        self.degraded = False           # planning on a coarser window for lack of time
        self.late = 0                   # cycles in a row over the period
        self._quick = 0                 # cycles in a row under half of it

    def account(self, cycle_ms: float) -> Optional[str]:
        """Count one cycle; return :attr:`DEGRADE`, :attr:`RESTORE` or None (no change)."""
        if cycle_ms > self.period_ms:
            self.overruns += 1          # the command went out late; said in diagnostics
            self.late += 1
            self._quick = 0
        else:
            self.late = 0
            self._quick = self._quick + 1 if cycle_ms < 0.5 * self.period_ms else 0
        if not self.degraded and self.late >= DEGRADE_AFTER:
            self.degraded = True
            return self.DEGRADE
        if self.degraded and self._quick >= RESTORE_AFTER:
            self.degraded = False
            return self.RESTORE
        return None

    def new_config(self) -> None:
        """Give a new parameter set its own chance: the full window, until it overruns."""
        self.degraded = False
