"""
Simulation profiles: what stands between the planner and the world.

* ``ideal``: the planner's own idealisation, as the paper reproduction and the fast unit
  tests need it: :class:`~amphibious_planner.sim.kinematic.KinematicPlant` (a first-order
  fish under exactly the planner's limits), an omnidirectional shadow-free sensor
  (:class:`~amphibious_planner.sim.perception.SimulatedSensor`, the obstacle surfaces
  within range, in ``odom``), true odometry, still water.
* ``robot``: what a robot has: :class:`~amphibious_planner.sim.mujoco_plant.MujocoPlant`
  (rigid body, fluid forces, contacts, the water's current, fins with their own bounds),
  the lidar on land and the sonar under water (:mod:`sensors`, ray-cast, in their own
  frames, the ground and the bottom included), odometry that drifts (:mod:`odometry`).
  The planner gets the data the way the node does: through
  :class:`~amphibious_planner.core.sensor_points.SensorFrames` with the mounts, then
  :meth:`~amphibious_planner.core.hybrid.HybridPlanner.terrain_filter`.

A rig is stepped by the closed loop (:mod:`loop`): :meth:`state` is what the planner
believes, :meth:`observe` the obstacle points it gets this cycle, :meth:`advance` holds a
command, and :meth:`truth` is what really happened.
"""

from typing import Dict, Optional

import numpy as np

from .kinematic import FishParams, KinematicPlant
from .odometry import DeadReckoning, OdometryErrors
from .perception import SimulatedSensor
from .plant import Truth, yaw_matrix
from .world import World
from ..core.dynamic_window import RobotState
from ..core.dynamics import DynamicLimits
from ..core.free_space import scan_free_ends
from ..core.sensor_points import robot_state, scan_points, SensorFrames

PROFILES = ('ideal', 'robot')

#: The odometry rate of the robot profile (and of ``fish_sim``'s default sim_rate), Hz.
ODOMETRY_RATE = 50.0


class IdealRig:
    """The ``ideal`` profile (see the module docstring)."""

    profile = 'ideal'

    def __init__(self, world: World, limits: Dict[str, DynamicLimits], sensor_range: float,
                 sensor_resolution: float, sensor_noise_std: float, seed: int):
        self.world = world
        self.plant = KinematicPlant(world, limits, FishParams(), seed=seed)
        self.sensor = SimulatedSensor(world, sensor_range, sensor_resolution,
                                      sensor_noise_std, seed)

    def truth(self) -> Truth:
        return self.plant.truth()

    def state(self) -> RobotState:
        s = self.plant.state
        return RobotState(s.position, s.yaw, s.v, s.w, s.vz)

    def odometry_pose(self):
        """(position, rotation body -> odom, body-frame linear velocity, yaw rate)."""
        s = self.plant.state
        return s.position.copy(), yaw_matrix(s.yaw), np.array([s.v, 0.0, s.vz]), s.w

    def observe(self, planner, medium: str, t: float) -> np.ndarray:
        return self.sensor.sense(self.plant.state.position, t)

    def advance(self, command: np.ndarray, dt: float) -> Truth:
        return self.plant.step(command, dt)

    def odometry_error(self) -> float:
        return 0.0


class RobotRig:
    """The ``robot`` profile (see the module docstring)."""

    profile = 'robot'

    def __init__(self, world: World, seed: int, odometry: OdometryErrors = OdometryErrors()):
        from .mujoco_plant import MujocoPlant
        from .sensors import Lidar, Sonar
        self.world = world
        self.plant = MujocoPlant(world)
        self.lidar = Lidar(self.plant, seed=seed + 11)
        self.sonar = Sonar(self.plant, seed=seed + 12)
        self.odometry = DeadReckoning(self.plant.truth(), odometry, seed=seed + 13)
        self.frames = SensorFrames('odom', 'base_link',
                                   {m.frame: m.transform
                                    for m in (self.lidar.mount, self.sonar.mount)})
        self._period = 1.0 / ODOMETRY_RATE

    def truth(self) -> Truth:
        return self.plant.truth()

    def state(self) -> RobotState:
        o = self.odometry
        return robot_state(o.position, o.rotation, o.linear, o.yaw_rate)

    def odometry_pose(self):
        """(position, rotation body -> odom, body-frame linear velocity, yaw rate)."""
        o = self.odometry
        return o.position.copy(), o.rotation.copy(), o.linear.copy(), o.yaw_rate

    def observe(self, planner, medium: str, t: float) -> np.ndarray:
        """
        One lidar sweep and one sonar ping, as the planner node receives them.

        Each goes through its mount and the terrain filter, and its beams clear the
        planner's memory of what they saw through (the scan's beams without a return
        too).
        """
        truth = self.plant.truth()
        o = self.odometry
        spec = self.lidar.spec
        ranges = self.lidar.scan(truth)
        scan = scan_points(ranges, spec.angle_min, spec.angle_increment, spec.range_min,
                           spec.range_max)
        free = scan_free_ends(ranges, spec.angle_min, spec.angle_increment, spec.range_max)
        parts = []
        for frame, pts, free_ends, planar in (
                (self.lidar.mount.frame, scan, free, True),
                (self.sonar.mount.frame, self.sonar.ping(truth), np.zeros((0, 3)), False)):
            if len(pts) or len(free_ends):
                odom, origin = self.frames.to_odom(frame, np.concatenate([pts, free_ends]),
                                                   o.position, o.rotation)
                planner.clear_seen_through(odom[:len(pts)], origin, o.position, medium,
                                           odom[len(pts):])
                odom = odom[:len(pts)]
            if len(pts):
                parts.append(planner.terrain_filter(odom, origin, o.position, o.rotation,
                                                    medium, t, planar_scan=planar))
        return np.concatenate(parts) if parts else np.zeros((0, 3))

    def advance(self, command: np.ndarray, dt: float) -> Truth:
        n = max(1, int(round(dt / self._period)))
        truth = None
        for _ in range(n):
            truth = self.plant.step(command, dt / n)
            self.odometry.update(truth)
        return truth

    def odometry_error(self) -> float:
        return float(np.linalg.norm(self.odometry.position - self.plant.truth().position))


def make_rig(profile: str, world: World, limits: Dict[str, DynamicLimits],
             sensor_range: float = 3.0, sensor_resolution: float = 0.05,
             sensor_noise_std: float = 0.0, seed: int = 0,
             odometry: Optional[OdometryErrors] = None):
    """Build the rig of ``profile`` ('ideal' or 'robot')."""
    if profile == 'ideal':
        return IdealRig(world, limits, sensor_range, sensor_resolution, sensor_noise_std, seed)
    if profile == 'robot':
        return RobotRig(world, seed, odometry or OdometryErrors())
    raise ValueError(f'unknown profile {profile!r} (choose from {", ".join(PROFILES)})')
