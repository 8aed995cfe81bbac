"""
Sensors as a robot has them: a 2-D lidar on land, a forward multibeam sonar under water.

Both cast rays into the MuJoCo model of :class:`~amphibious_planner.sim.mujoco_plant.
MujocoPlant` (every beam of a sweep at once: ``mj_multiRay``, or the equal, azimuth-culled
:mod:`ray_casting` in worlds of many geoms) from where they are
mounted on the body, so field of view, range and occlusion are physical: an obstacle
behind another returns nothing, nor does anything outside the beams, and the bottom and
the shore slope return like any surface.  Light does not cross the water surface and sound
does not leave the water: the lidar returns nothing while it is submerged or where its beam
ends under the surface, the sonar nothing while it is in air or where its beam would leave
the water.  Ranges get Gaussian noise from a seeded generator.

Outputs are what the drivers publish: the lidar's ranges in ``lidar_link`` (REP 117: +inf
for no return, -inf closer than ``range_min``), the sonar's returns as points in
``sonar_link`` (x forward).
"""

from dataclasses import dataclass
import math
from typing import Optional, Tuple

import numpy as np

from .mjcf import GROUP_OBSTACLE, GROUP_TERRAIN
from .ray_casting import scene_or_none
from ..core.frames import rpy_matrix, Transform


@dataclass(frozen=True)
class Mount:
    """Where a sensor sits on the body: ``frame`` at xyz (m) and roll, pitch, yaw (rad)."""

    frame: str
    xyz: Tuple[float, float, float]
    rpy: Tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def transform(self) -> Transform:
        """Return the sensor frame in ``base_link``."""
        return Transform(rpy_matrix(*self.rpy), np.asarray(self.xyz, dtype=float))

    def as_parameter(self) -> str:
        """Return the planner's ``sensor_transforms`` entry for this mount."""
        return ' '.join([self.frame] + [f'{v:.6g}' for v in (*self.xyz, *self.rpy)])


#: The simulated fish's sensors: a lidar on a short mast on the back, 0.19 m above the body's
#: top (a fish floating at the surface still sees over the beach, and a grazed ground lies
#: far enough below it to be told from obstacles); the sonar in the nose, pitched down by
#: SONAR_TILT.
LIDAR_MOUNT = Mount('lidar_link', (0.12, 0.0, 0.25))
#: Pitch of the sonar below the body's axis, rad (about 10 deg).  The fish swims nose-up by
#: up to 9 deg while it dives (measured in the plant: the ellipsoid's fluid moment against
#: a 2 cm righting arm), so a level sonar's 30 deg fan (+-15 deg) looks above the way the
#: body goes; a swimmer a little below and ahead then stays out of view until it touches.
#: On the moving family, with prediction under water: the water and shore worlds reach
#: 16 / 16 tilted, 13 / 16 level (docs/benchmarks.md).
SONAR_TILT = 0.17
SONAR_MOUNT = Mount('sonar_link', (0.27, 0.0, 0.0), (0.0, SONAR_TILT, 0.0))
#: A sonar return closer than this to the water surface is the waterline, not the water
#: (the land beyond the shore lies at the surface's height), m.
SURFACE_MARGIN = 0.005
#: From this many beam-geom pairs on, a sensor casts with :class:`~amphibious_planner.sim.
#: ray_casting.StaticScene` (azimuth-culled, about 1 ms of numpy work per sweep) rather
#: than ``mj_multiRay`` (which pays per beam and geom).  Measured on the 2-core bench
#: machine: a 720-beam sweep among 221 posts 1.3 ms against 3.6 ms, a 2 048-beam ping in
#: an underwater forest (20 rocks, 9 terrain boxes) 1.4 ms against 2.3 ms, but a 720-beam
#: sweep there 0.8 ms against 0.65 ms.  Both give the same ranges.
OWN_CASTER_PAIRS = 40_000
#: Both mounts in the planner's ``sensor_transforms`` form.
ROBOT_SENSOR_TRANSFORMS = [LIDAR_MOUNT.as_parameter(), SONAR_MOUNT.as_parameter()]


@dataclass(frozen=True)
class LidarSpec:
    """A 2-D scanning lidar: 270 deg, 720 beams, 0.1-10 m, sigma 1 cm, 10 Hz."""

    fov_deg: float = 270.0
    beams: int = 720
    range_min: float = 0.1
    range_max: float = 10.0
    noise_std: float = 0.01
    rate_hz: float = 10.0

    @property
    def angle_min(self) -> float:
        return -0.5 * math.radians(self.fov_deg)

    @property
    def angle_increment(self) -> float:
        return math.radians(self.fov_deg) / (self.beams - 1)

    def angles(self) -> np.ndarray:
        return self.angle_min + self.angle_increment * np.arange(self.beams)


@dataclass(frozen=True)
class SonarSpec:
    """A forward multibeam sonar: 120 x 30 deg, 128 x 16 beams, 0.3-8 m, sigma 2 cm, 10 Hz."""

    h_fov_deg: float = 120.0
    v_fov_deg: float = 30.0
    h_beams: int = 128
    v_beams: int = 16
    range_min: float = 0.3
    range_max: float = 8.0
    noise_std: float = 0.02
    rate_hz: float = 10.0

    def directions(self) -> np.ndarray:
        """Return the unit beam directions in ``sonar_link``, (h_beams * v_beams, 3)."""
        az = np.radians(np.linspace(-0.5 * self.h_fov_deg, 0.5 * self.h_fov_deg, self.h_beams))
        el = np.radians(np.linspace(-0.5 * self.v_fov_deg, 0.5 * self.v_fov_deg, self.v_beams))
        a, e = np.meshgrid(az, el, indexing='ij')
        return np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)],
                        axis=-1).reshape(-1, 3)


class _RayCaster:
    """Rays from one mount on the fish into the plant's obstacles and terrain."""

    def __init__(self, plant, mount: Mount, local_dirs: np.ndarray, cutoff: float):
        import mujoco
        self._mj = mujoco
        self.plant = plant
        self.mount = mount
        self._local = np.ascontiguousarray(local_dirs, dtype=float)
        self._n = len(local_dirs)
        self._cutoff = float(cutoff)
        self._groups = np.zeros(6, dtype=np.uint8)
        self._groups[GROUP_OBSTACLE] = 1
        self._groups[GROUP_TERRAIN] = 1
        self._geom = np.zeros(self._n, dtype=np.int32)
        self._dist = np.zeros(self._n)
        tf = mount.transform
        self._r_mount, self._t_mount = tf.rotation, tf.translation
        self._scene = None
        if self._n * plant.model.ngeom >= OWN_CASTER_PAIRS:
            self._scene = scene_or_none(plant.model, plant.data,
                                        (GROUP_OBSTACLE, GROUP_TERRAIN), plant.fish)

    def origin_and_rotation(self, truth) -> Tuple[np.ndarray, np.ndarray]:
        """Return the sensor's position and rotation (sensor -> world) for the body pose."""
        rot = truth.rotation @ self._r_mount
        return truth.position + truth.rotation @ self._t_mount, rot

    def cast(self, origin: np.ndarray, rot: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Return (world directions (n, 3), distances (n,), -1 for no hit)."""
        dirs = self._local @ rot.T
        if self._scene is not None:
            return dirs, self._scene.cast(origin, dirs, self._cutoff)
        self._mj.mj_multiRay(self.plant.model, self.plant.data, origin,
                             np.ascontiguousarray(dirs).reshape(-1), self._groups, 1,
                             self.plant.fish, self._geom, self._dist, None, self._n,
                             self._cutoff)
        return dirs, self._dist.copy()


class Lidar:
    """The land lidar (see the module docstring)."""

    def __init__(self, plant, spec: LidarSpec = LidarSpec(), mount: Mount = LIDAR_MOUNT,
                 seed: Optional[int] = 0):
        self.spec = spec
        self.mount = mount
        a = spec.angles()
        local = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
        self._rays = _RayCaster(plant, mount, local, spec.range_max)
        self._plant = plant
        self._rng = np.random.default_rng(seed)

    def scan(self, truth) -> np.ndarray:
        """Return the ranges of one sweep, (beams,) m; +inf no return, -inf too close."""
        s = self.spec
        origin, rot = self._rays.origin_and_rotation(truth)
        ranges = np.full(s.beams, np.inf)
        if self._plant.under_water(origin)[0]:
            return ranges               # a submerged lidar sees nothing
        dirs, dist = self._rays.cast(origin, rot)
        hit = dist >= 0.0
        ends = origin[None, :] + dirs * dist[:, None]
        hit &= ~self._plant.under_water(ends)
        r = dist + self._rng.normal(0.0, s.noise_std, s.beams)
        ranges[hit] = r[hit]
        ranges[hit & (r < s.range_min)] = -np.inf
        ranges[hit & (r > s.range_max)] = np.inf
        return ranges


class Sonar:
    """The underwater multibeam sonar (see the module docstring)."""

    def __init__(self, plant, spec: SonarSpec = SonarSpec(), mount: Mount = SONAR_MOUNT,
                 seed: Optional[int] = 0):
        self.spec = spec
        self.mount = mount
        self._local = spec.directions()
        self._rays = _RayCaster(plant, mount, self._local, spec.range_max)
        self._plant = plant
        self._rng = np.random.default_rng(seed)

    def ping(self, truth) -> np.ndarray:
        """Return the returns of one ping as points in ``sonar_link``, (M, 3) m."""
        s = self.spec
        origin, rot = self._rays.origin_and_rotation(truth)
        if not self._plant.under_water(origin)[0]:
            return np.zeros((0, 3))     # sound does not leave the water
        dirs, dist = self._rays.cast(origin, rot)
        r = dist + self._rng.normal(0.0, s.noise_std, len(dist))
        keep = (dist >= 0.0) & (r >= s.range_min) & (r <= s.range_max)
        ends = origin[None, :] + dirs[keep] * dist[keep, None]
        # the hit must be in the water: not on the shore above the waterline, not beyond
        # the surface (a straight ray between two points under it stays under it)
        keep[keep] = self._plant.under_water(ends, SURFACE_MARGIN)
        return self._local[keep] * r[keep, None]
