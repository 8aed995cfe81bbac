"""
Traditional artificial potential field (paper eqs. 10-16), in 3-D.

Forces are the negative gradients of the potentials.  Eq. 16 as printed has the sign of
the bracket reversed; derived from eq. 12 the repulsion is

    F_rep = k_rep (1/rho - 1/rho0) (q - q0) / (|q - q0| rho^2),   rho < rho0,

which for a point robot (rho = |q - q0|) is k_rep (1/rho - 1/rho0) (q - q0) / rho^3 and
points away from the obstacle.  Here rho is the *clearance*: distance to the obstacle's
nearest point minus the robot radius, so a robot of radius r is treated exactly as a
point robot facing obstacles grown by r.

Each obstacle repels from its nearest point ``q0`` (see :mod:`obstacles`): for a point
obstacle that is the point, for a sampled surface it is the sample nearest to the robot,
which makes the potential the paper's function of the distance to the obstacle whatever
the sampling density.  ``nearest`` arrays are (n, 3), metres, one row per obstacle.
"""

from dataclasses import dataclass

import numpy as np

#: Clearances are floored here so that a robot touching an obstacle gets a large, finite
#: push instead of an infinity; metres.
MIN_CLEARANCE = 1e-3


@dataclass(frozen=True)
class FieldForces:
    """Attraction, repulsion and their sum at one position; (3,) float64 each."""

    attraction: np.ndarray
    repulsion: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """Return the resultant force F = F_att + F_rep."""
        return self.attraction + self.repulsion


def attractive_potential(q: np.ndarray, goal: np.ndarray, k_att: float) -> float:
    """Eq. 11: U_att = 1/2 k_att |q - q_g|^2."""
    d = np.asarray(q, float) - goal
    return 0.5 * k_att * float(d @ d)


def attractive_force(q: np.ndarray, goal: np.ndarray, k_att: float) -> np.ndarray:
    """Eq. 15: F_att = -grad U_att = -k_att (q - q_g); (3,)."""
    return -k_att * (np.asarray(q, float) - goal)


def clearances(q: np.ndarray, nearest: np.ndarray, radius: float):
    """
    Distances and clearances from ``q`` to each obstacle's nearest point.

    :return: (dist (n,), rho (n,), unit (n, 3)): centre distance, clearance floored at
        :data:`MIN_CLEARANCE`, and the unit vector from the obstacle to ``q``.
    """
    diff = np.asarray(q, float)[None, :] - nearest
    dist = np.linalg.norm(diff, axis=1)
    safe = np.maximum(dist, 1e-12)
    rho = np.maximum(dist - radius, MIN_CLEARANCE)
    return dist, rho, diff / safe[:, None]


def repulsive_potential(q: np.ndarray, nearest: np.ndarray, k_rep: float, rho0: float,
                        radius: float = 0.0) -> float:
    """Eq. 12 summed over obstacles: 1/2 k_rep (1/rho - 1/rho0)^2 for rho < rho0."""
    if len(nearest) == 0:
        return 0.0
    _, rho, _ = clearances(q, nearest, radius)
    inside = rho < rho0
    return float(0.5 * k_rep * np.sum((1.0 / rho[inside] - 1.0 / rho0) ** 2))


def repulsive_force(q: np.ndarray, nearest: np.ndarray, k_rep: float, rho0: float,
                    radius: float = 0.0) -> np.ndarray:
    """Eq. 16 (sign corrected), summed over obstacles; (3,)."""
    if len(nearest) == 0:
        return np.zeros(3)
    _, rho, unit = clearances(q, nearest, radius)
    inside = rho < rho0
    mag = k_rep * (1.0 / rho[inside] - 1.0 / rho0) / rho[inside] ** 2
    return (mag[:, None] * unit[inside]).sum(axis=0)


def traditional_forces(q: np.ndarray, goal: np.ndarray, nearest: np.ndarray,
                       k_att: float, k_rep: float, rho0: float,
                       radius: float = 0.0) -> FieldForces:
    """Eq. 14: the traditional field's attraction and repulsion at ``q``."""
    return FieldForces(attractive_force(q, goal, k_att),
                       repulsive_force(q, nearest, k_rep, rho0, radius))


def traditional_potential(q: np.ndarray, goal: np.ndarray, nearest: np.ndarray,
                          k_att: float, k_rep: float, rho0: float,
                          radius: float = 0.0) -> float:
    """Eq. 10: U = U_att + U_rep."""
    return (attractive_potential(q, goal, k_att)
            + repulsive_potential(q, nearest, k_rep, rho0, radius))
