"""
Medium from pressure: land, water or unknown, with filtering, hysteresis and debounce.

First link of the amphibious chain (paper, Figure 6: "before the environment is confirmed
the robot is in a static state"): pressure -> depth -> running median (spikes) ->
low-pass (noise) -> hysteresis band -> debounce -> medium.  The median over the last
``median_window`` readings removes isolated spikes of any size (a 1 MPa glitch would
otherwise hold the low-pass past the threshold for longer than the debounce); until the
window is full (start-up, a jump back of the clock) the decision holds and the low-pass
waits, so a spike among the first readings cannot start it.  Depth is
(p - p_atm) / (rho g).  The medium is ``unknown`` until the first decision, which needs
``debounce_s`` of consistent readings; afterwards it changes only when the filtered depth
has been past the far threshold of the band for ``debounce_s``, so noise around either
threshold never flips it.
"""

from dataclasses import dataclass
import math
from typing import List, Optional

from .parameters import DETECTOR_SPECS, spec_defaults

#: Gravity, m/s^2, for the hydrostatic depth (p - p_atm) / (rho g).
GRAVITY = 9.80665
#: Pressures a sensor on this robot can read, Pa: from the air 16 km up (10 kPa) to the
#: deepest ocean (110 MPa, 11 km); a reading outside is a fault, not a depth.
PRESSURE_RANGE_PA = (1.0e4, 1.2e8)

UNKNOWN = 'unknown'
LAND = 'land'
WATER = 'water'


@dataclass(frozen=True)
@spec_defaults(DETECTOR_SPECS)
class DetectorParams:
    """Thresholds in metres of water, times in seconds, pressure in Pa."""

    atmospheric_pressure: float
    water_density: float
    enter_water_depth: float
    exit_water_depth: float
    debounce_s: float
    filter_tau_s: float
    median_window: int

    def problems(self) -> Optional[str]:
        """Return why these parameters are unusable, or None."""
        if self.exit_water_depth >= self.enter_water_depth:
            return (f'exit_water_depth ({self.exit_water_depth}) must be below '
                    f'enter_water_depth ({self.enter_water_depth})')
        return None


class MediumDetector:
    """Stateful pressure-to-medium decision; feed it timestamped readings."""

    def __init__(self, params: DetectorParams = DetectorParams()):
        problem = params.problems()
        if problem:
            raise ValueError(problem)
        self.params = params
        self._medium = UNKNOWN
        self._depth: Optional[float] = None
        self._last_t: Optional[float] = None
        self._candidate: Optional[str] = None
        self._candidate_since = 0.0
        self._recent: List[float] = []
        self._filling = True            # the filter starts at the next full window
        self.switches = 0

    @property
    def medium(self) -> str:
        """Return the current decision: 'land', 'water' or 'unknown'."""
        return self._medium

    @property
    def depth(self) -> Optional[float]:
        """Return the filtered depth estimate, m (None before the first reading)."""
        return self._depth

    def retune(self, params: DetectorParams) -> None:
        """Swap in new parameters, keeping the decided medium and the filter state."""
        problem = params.problems()
        if problem:
            raise ValueError(problem)
        self.params = params

    def reset(self) -> None:
        """Forget everything (e.g. after the clock jumped back)."""
        self.__init__(self.params)

    def update(self, pressure: float, t: float) -> str:
        """
        Take one reading and return the medium.

        :param pressure: absolute pressure, Pa.  Non-finite readings are ignored.
        :param t: time of the reading, s.  A reading older than the previous one resets
            the filter timing (clock jump) but keeps the decided medium.
        """
        p = self.params
        if not (math.isfinite(pressure) and math.isfinite(t)):
            return self._medium
        raw = (pressure - p.atmospheric_pressure) / (p.water_density * GRAVITY)
        if self._last_t is not None and t < self._last_t:
            self._recent = []           # a jump back: the window and the filter start afresh
            self._filling = True
        window = max(1, p.median_window)
        self._recent = (self._recent + [raw])[-window:]
        raw = sorted(self._recent)[len(self._recent) // 2]
        if len(self._recent) < window:
            # Filling the window (start-up, after a jump back): a median of fewer readings
            # lets a spike through (one of two), and a low-pass started from it would hold
            # a 5 m spike past the debounce.  The decision waits; the filter starts from
            # the first full window's median.
            self._depth, self._last_t, self._candidate = raw, t, None
            self._filling = True        # (also after a retune that widened the window)
            return self._medium
        if self._filling:
            self._filling = False
            self._depth = raw
            self._candidate = None
        else:
            dt = t - self._last_t
            alpha = 1.0 if p.filter_tau_s <= 0.0 else 1.0 - math.exp(-dt / p.filter_tau_s)
            self._depth += alpha * (raw - self._depth)
        self._last_t = t

        d = self._depth
        if self._medium == WATER:
            wanted = LAND if d < p.exit_water_depth else WATER
        elif self._medium == LAND:
            wanted = WATER if d > p.enter_water_depth else LAND
        else:
            # First decision: the middle of the band separates the two.
            wanted = WATER if d > 0.5 * (p.enter_water_depth + p.exit_water_depth) else LAND

        if wanted == self._medium:
            self._candidate = None
            return self._medium
        if wanted != self._candidate:
            self._candidate = wanted
            self._candidate_since = t
        if t - self._candidate_since >= p.debounce_s:
            if self._medium != UNKNOWN:
                self.switches += 1
            self._medium = wanted
            self._candidate = None
        return self._medium
