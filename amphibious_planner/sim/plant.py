"""
The plant interface: ``step(command, dt) -> Truth``, and the ground truth it returns.

A plant is what the planner drives: it takes the commanded Twist ([surge, yaw rate, heave],
body frame, as the planner publishes it) for ``dt`` seconds and says where the fish really
is.  Two plants implement it: :class:`amphibious_planner.sim.kinematic.KinematicPlant`
(the planner's own first-order model) and
:class:`amphibious_planner.sim.mujoco_plant.MujocoPlant` (rigid-body physics).  The
planner never sees a :class:`Truth`; sensors and odometry are computed from it.
"""

from dataclasses import dataclass
import math
from typing import Protocol

import numpy as np

from ..core.frames import yaw_matrix  # noqa: F401 - the plants' shared helper


@dataclass(frozen=True)
class Truth:
    """
    The fish as it is, in the world frame.

    :param t: simulated time, s.
    :param position: (3,) body centre (the ``base_link`` origin), m.
    :param rotation: (3, 3) body -> world.
    :param velocity: (3,) linear velocity over ground, world frame, m/s.
    :param yaw_rate: rotation rate about the world z axis, rad/s.
    :param medium: 'land' or 'water' at the body centre.
    :param touching: an obstacle is in contact now.
    :param contacts: contact onsets with obstacles so far (ground and bottom do not count).
    :param max_penetration_m: deepest obstacle penetration so far, m (0 without contact).
    """

    t: float
    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    yaw_rate: float
    medium: str
    touching: bool = False
    contacts: int = 0
    max_penetration_m: float = 0.0

    @property
    def yaw(self) -> float:
        """Heading: the body x axis's angle in the horizontal plane, rad."""
        return math.atan2(self.rotation[1, 0], self.rotation[0, 0])

    @property
    def body_velocity(self) -> np.ndarray:
        """(3,) linear velocity over ground in the body frame, m/s."""
        return self.rotation.T @ self.velocity


class Plant(Protocol):
    """What the closed loops drive."""

    name: str

    def truth(self) -> Truth:
        """Return the current ground truth."""

    def step(self, command: np.ndarray, dt: float) -> Truth:
        """Hold ``command`` = [v, omega, v_z] for ``dt`` seconds; return the new truth."""
