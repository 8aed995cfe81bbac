"""
The simulated robot fish: medium-dependent first-order response under acceleration limits.

Drives both the offline ``simulate`` loop and the ``fish_sim`` node.  The command
(v surge, omega yaw rate, v_z heave; body frame) is followed with a first-order lag of
time constant ``tau`` of the *true* medium, each change further limited by that medium's
acceleration and braking limits and its velocity limits (physics does not read the
planner's medium estimate).

Height: out of the water the fish stands on the ground.  In the water region it is
slightly negatively buoyant: it sinks at ``sink_rate`` on top of its own heave, rests on
the bottom and follows its slope while in contact and not swimming up (so a crawling fish
walks down the shore); otherwise it moves between bottom and surface.
"""

from dataclasses import dataclass, field
import math
from typing import Dict, Optional

import numpy as np

from .plant import Truth, yaw_matrix
from .world import World
from ..core.dynamic_window import RobotState
from ..core.dynamics import DynamicLimits
from ..core.frames import wrap_angle


@dataclass(frozen=True)
class FishParams:
    """
    Physical constants of the simulated fish.

    Response time constants per medium, s; the sinking speed of the slightly negatively
    buoyant body when it does not swim up, m/s; optional surge noise, m/s.
    """

    tau_land: float = 0.15
    tau_water: float = 0.25
    sink_rate: float = 0.02
    velocity_noise_std: float = 0.0


def _toward(current: float, target: float, alpha: float, up: float, down: float) -> float:
    """
    Take a first-order step toward ``target``, with speeding-up/slowing-down limits.

    ``up`` bounds a change that increases |v| and ``down`` one that decreases it.
    """
    delta = alpha * (target - current)
    increasing = abs(current + delta) > abs(current)
    bound = up if increasing else down
    return current + float(np.clip(delta, -bound, bound))


@dataclass
class FishModel:
    """Integrates :class:`RobotState` in a :class:`World`."""

    world: World
    limits: Dict[str, DynamicLimits]
    params: FishParams = field(default_factory=FishParams)
    seed: Optional[int] = 0

    def __post_init__(self):
        self._rng = np.random.default_rng(self.seed)

    def initial_state(self) -> RobotState:
        """Return the world's start pose at rest."""
        return RobotState(self.world.start.astype(float).copy(), float(self.world.start_yaw))

    def true_medium(self, position: np.ndarray) -> str:
        """'land' or 'water' at ``position`` (ground truth)."""
        return str(self.world.medium_at(position[None])[0])

    def step(self, s: RobotState, command: np.ndarray, dt: float) -> RobotState:
        """
        Advance by ``dt`` seconds under ``command`` = [v, omega, v_z].

        Non-finite commands are treated as 0 (the fish stops rather than integrates NaN).
        """
        cmd = np.where(np.isfinite(command), command, 0.0)
        medium = self.true_medium(s.position)
        lim = self.limits[medium]
        tau = self.params.tau_water if medium == 'water' else self.params.tau_land
        alpha = 1.0 - math.exp(-dt / tau) if tau > 0 else 1.0
        v_cmd = float(np.clip(cmd[0], lim.min_speed, lim.max_speed))
        w_cmd = float(np.clip(cmd[1], -lim.max_yaw_rate, lim.max_yaw_rate))
        vz_cmd = float(np.clip(cmd[2], -lim.max_heave_speed, lim.max_heave_speed))
        v = _toward(s.v, v_cmd, alpha, lim.max_accel * dt, lim.max_decel * dt)
        w = _toward(s.w, w_cmd, alpha, lim.max_yaw_accel * dt, lim.max_yaw_accel * dt)
        vz = _toward(s.vz, vz_cmd, alpha, lim.max_heave_accel * dt, lim.max_heave_accel * dt)
        if self.params.velocity_noise_std > 0.0:
            v += float(self._rng.normal(0.0, self.params.velocity_noise_std))
        v = float(np.clip(v, lim.min_speed, lim.max_speed))
        w = float(np.clip(w, -lim.max_yaw_rate, lim.max_yaw_rate))
        vz = float(np.clip(vz, -lim.max_heave_speed, lim.max_heave_speed))

        p = s.position.copy()
        p[0] += v * dt * math.cos(s.yaw)
        p[1] += v * dt * math.sin(s.yaw)
        yaw = wrap_angle(s.yaw + w * dt)
        ground_before = float(self.world.ground_z(s.position[None])[0])
        ground = float(self.world.ground_z(p[None])[0])
        wet = bool(self.world.in_water_region(p[None])[0])
        if not wet:
            p[2] = ground
            vz = 0.0
        else:
            surface = self.world.water.surface_z
            climb = vz - self.params.sink_rate
            on_bottom = s.position[2] <= ground_before + 1e-3
            if on_bottom and climb <= 0.0:
                p[2] = ground
            else:
                p[2] = float(np.clip(s.position[2] + climb * dt, ground, surface))
        return RobotState(p, yaw, v, w, vz)


class KinematicPlant:
    """
    :class:`FishModel` behind the plant interface (the ``ideal`` profile's plant).

    The body is level (rotation about z only), the velocity is what the model integrates,
    and a contact is the robot disc (``world.robot_radius``) touching an obstacle surface
    (a moving one where it is at that instant).
    """

    name = 'kinematic'

    def __init__(self, world: World, limits: Dict[str, DynamicLimits],
                 params: FishParams = FishParams(), seed: Optional[int] = 0):
        self.world = world
        self.model = FishModel(world, limits, params, seed=seed)
        self.state = self.model.initial_state()
        self._t = 0.0
        self._contacts = 0
        self._touching = False
        self._penetration = 0.0

    def truth(self) -> Truth:
        """Return the current ground truth."""
        s = self.state
        rot = yaw_matrix(s.yaw)
        vel = np.array([s.v * math.cos(s.yaw), s.v * math.sin(s.yaw), s.vz])
        return Truth(self._t, s.position.copy(), rot, vel, s.w,
                     self.model.true_medium(s.position), self._touching, self._contacts,
                     self._penetration)

    def step(self, command: np.ndarray, dt: float) -> Truth:
        """Advance the model by ``dt`` under ``command``."""
        self.state = self.model.step(self.state, np.asarray(command, float), dt)
        self._t += dt
        clearance = float(self.world.clearance(self.state.position[None], self._t)[0])
        touching = clearance < 0.0
        if touching and not self._touching:
            self._contacts += 1
        self._touching = touching
        if touching:
            self._penetration = max(self._penetration, -clearance)
        return self.truth()
