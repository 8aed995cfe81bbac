"""
A world file compiled to MuJoCo's MJCF: obstacles, terrain and the fish's body.

Geoms, by group (rays and contacts tell them apart by it):

* group 1, obstacles: spheres; cylinders (vertical, from below the deepest bottom to well
  above the surface: the world's cylinders have no ends); ``points`` given a size, as
  sensors and contacts need one: a point on the ground is a post of :data:`POINT_RADIUS`
  and :data:`POST_HEIGHT` (a wall of points is a fence a lidar sees), any other a ball of
  that radius.  A moving obstacle's geoms sit on a mocap body that the plant moves.
* group 2, terrain, following :meth:`World.ground_z` exactly: without water a ground plane
  at z = 0; with water, for a convex shoreline polygon, the union of convex pieces: per
  polygon edge a land slab outside the edge's line (top at the surface) and a tilted slab
  whose top is that edge's shore slope (falling at ``shore_slope`` for ``depth /
  shore_slope`` metres), and one flat bottom at ``surface_z - depth``.  Inside a convex
  polygon the distance to the nearest edge is the smallest distance to an edge line, so the
  highest of the tilted tops is the world's bottom, and outside it every point lies beyond
  some edge's line, on that edge's land slab.  (MuJoCo's height fields would do any
  polygon, but its ray test walks every cell under a ray: a sonar ping over a 0.1 m field
  took 0.9 s.)
* group 0, the fish: one ellipsoid (:class:`FishBody`) on a free joint.

Terrain contacts start 2 mm early (``margin``), which keeps a body resting on the ground
from losing and regaining its contact every few steps; obstacle contacts have no margin, so
a contact is a touch.
"""

from dataclasses import dataclass
import math
from typing import Dict, List, Tuple

import numpy as np

from .world import World
from ..core.frames import matrix_quaternion

#: Radius of the post or ball standing for each point of a ``points`` obstacle, m (half the
#: 5 cm spacing the shipped walls are sampled at, plus 1 cm, so a wall of points is closed).
POINT_RADIUS = 0.035
#: Height of the post standing for a point on the ground, m (the planner's land band).
POST_HEIGHT = 0.5
#: Water and air: density kg/m^3 and dynamic viscosity Pa s (20 degC).
WATER_DENSITY = 1000.0
WATER_VISCOSITY = 8.9e-4
AIR_DENSITY = 1.204
AIR_VISCOSITY = 1.8e-5
GRAVITY = 9.81

GROUP_FISH, GROUP_OBSTACLE, GROUP_TERRAIN = 0, 1, 2
#: MuJoCo ellipsoid fluid model coefficients of the body: blunt, slender and angular drag
#: at MuJoCo's defaults (0.5, 0.25, 1.5); Kutta and Magnus lift 0 (their default 1 is for
#: thin plates, MuJoCo's falling cards: with it the idle body sinking through a 0.054 m/s
#: current glided sideways and drifted 12 % slower than the water).
FLUID_COEFFICIENTS = (0.5, 0.25, 1.5, 0.0, 0.0)


class MjcfError(ValueError):
    """A world the MuJoCo plant cannot build (or MuJoCo is missing), with the reason."""


@dataclass(frozen=True)
class FishBody:
    """
    The fish's rigid body (every constant of its shape and mass, with where it comes from).

    :param mass: kg, paper Table 1 (10 kg in both media).
    :param half_length: m, semi-axis along x: the world's ``robot.radius``, so the body fits
        inside the disc the planner plans for (the paper's 0.75 m fin runs along it).
    :param half_width: m, semi-axis along y.
    :param excess_mass: kg of weight not carried by buoyancy when fully submerged: the body's
        volume displaces ``mass - excess_mass`` of water.  0.1 kg (1 % of its weight) makes
        it slightly negatively buoyant, as a fish that must also crawl on the bottom is
        trimmed: in still water it sinks at :meth:`sink_rate` (0.13 m/s); swimming at
        0.13 m/s it sinks at about 0.09 m/s (the drag grows with the total speed), so a fish
        that swims off the shore reaches the detector's depth within seconds.
    :param com_below_centre: m, the centre of mass lies this far below the centre of
        buoyancy (ballast), which rights the body in roll and pitch under water (a
        restoring moment of about 2 N m per radian).
    """

    mass: float = 10.0
    half_length: float = 0.3
    half_width: float = 0.125
    excess_mass: float = 0.1
    com_below_centre: float = 0.02

    @property
    def volume(self) -> float:
        """Displaced volume when submerged, m^3."""
        return (self.mass - self.excess_mass) / WATER_DENSITY

    @property
    def half_height(self) -> float:
        """Semi-axis along z, m, from the volume: V = 4/3 pi a b c."""
        return self.volume / (4.0 / 3.0 * math.pi * self.half_length * self.half_width)

    def inertia(self) -> np.ndarray:
        """Principal moments of a uniform ellipsoid, kg m^2."""
        a, b, c = self.half_length, self.half_width, self.half_height
        return self.mass / 5.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])

    def sink_rate(self) -> float:
        """
        Terminal sinking speed in still water, m/s.

        Weight minus buoyancy, excess_mass * g, against MuJoCo's blunt drag for a flow along
        z, C_blunt rho (pi a b) v^2 with C_blunt = 0.5 (the ellipsoid model's default).
        """
        area = math.pi * self.half_length * self.half_width
        return math.sqrt(self.excess_mass * GRAVITY / (0.5 * WATER_DENSITY * area))


def _fmt(values) -> str:
    return ' '.join(f'{float(v):.9g}' for v in np.ravel(values))


def _box(name: str, centre, half, rot: np.ndarray, group: int) -> str:
    quat = _quat(rot)
    return (f'<geom name="{name}" type="box" group="{group}" pos="{_fmt(centre)}" '
            f'size="{_fmt(half)}" quat="{_fmt(quat)}" contype="2" conaffinity="1" '
            'friction="0.001 0.00001 0.00001" margin="0.002"/>')


def _quat(rot: np.ndarray) -> np.ndarray:
    """Return MuJoCo's (w, x, y, z) quaternion of a rotation matrix (columns: box axes)."""
    x, y, z, w = matrix_quaternion(rot)
    return np.array([w, x, y, z])


def convex_orientation(polygon: np.ndarray) -> float:
    """Return +1 for a convex counter-clockwise polygon, -1 for clockwise, 0 if not convex."""
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    c = np.roll(polygon, -2, axis=0)
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - b[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - b[:, 0])
    scale = max(float(np.abs(cross).max()), 1e-12)
    if (cross >= -1e-9 * scale).all():
        return 1.0
    if (cross <= 1e-9 * scale).all():
        return -1.0
    return 0.0


def terrain_geoms(world: World) -> List[str]:
    """MJCF geoms of the terrain (group 2); see the module docstring."""
    lo, hi = world.bounds
    span = float(np.linalg.norm(hi[:2] - lo[:2])) + 20.0
    if world.water is None:
        return [f'<geom name="ground" type="plane" group="{GROUP_TERRAIN}" pos="0 0 0" '
                f'size="{span:.3f} {span:.3f} 0.1" contype="2" conaffinity="1" '
                'friction="0.001 0.00001 0.00001" margin="0.002"/>']
    w = world.water
    orient = convex_orientation(w.polygon)
    if orient == 0.0:
        raise MjcfError(f'{world.source}: water.polygon: the MuJoCo plant needs a convex '
                        'shoreline (the ideal profile takes any polygon)')
    top = w.surface_z
    bottom = top - w.depth
    thick = w.depth + 2.0
    run = w.depth / w.shore_slope                    # width of the shore slope, m
    geoms = []
    centroid = w.polygon.mean(axis=0)
    geoms.append(_box('bottom', [centroid[0], centroid[1], bottom - 0.5 * thick],
                      [span, span, 0.5 * thick], np.eye(3), GROUP_TERRAIN))
    for i, a in enumerate(w.polygon):
        b = w.polygon[(i + 1) % len(w.polygon)]
        u = (b - a) / max(float(np.linalg.norm(b - a)), 1e-12)
        inward = orient * np.array([-u[1], u[0]])
        mid = 0.5 * (a + b)
        along = 0.5 * float(np.linalg.norm(b - a)) + span
        x_axis = np.array([u[0], u[1], 0.0])
        # land beyond this edge's line: top at the surface
        y_axis = np.array([-inward[0], -inward[1], 0.0])
        rot = np.stack([x_axis, y_axis, np.cross(x_axis, y_axis)], axis=1)
        if rot[2, 2] < 0.0:
            rot[:, 1] = -rot[:, 1]
            rot[:, 2] = -rot[:, 2]
        centre = np.array([mid[0], mid[1], top - 0.5 * thick]) + 0.5 * span * \
            np.array([-inward[0], -inward[1], 0.0])
        geoms.append(_box(f'land_{i}', centre, [along, 0.5 * span, 0.5 * thick], rot,
                          GROUP_TERRAIN))
        # the shore slope: a slab whose top face falls inward at shore_slope
        down = np.array([inward[0], inward[1], -w.shore_slope])
        down /= np.linalg.norm(down)
        z_axis = np.cross(x_axis, down)
        if z_axis[2] < 0.0:
            x_axis = -x_axis
            z_axis = -z_axis
        rot = np.stack([x_axis, down, z_axis], axis=1)
        slope_len = math.hypot(run, w.depth)
        top_centre = np.array([mid[0], mid[1], top]) + 0.5 * slope_len * down
        centre = top_centre - 0.5 * z_axis
        geoms.append(_box(f'shore_{i}', centre, [along, 0.5 * slope_len, 0.5], rot,
                          GROUP_TERRAIN))
    return geoms


def obstacle_geoms(world: World) -> List[str]:
    """
    MJCF of the obstacles (geoms of group 1, named ``obstacle_<i>``).

    A static obstacle is geoms of the world body; a moving one (``motion``) is a mocap body
    ``moving_<j>`` (j: its index in ``world.obstacle_labels``) at the obstacle's reference
    point holding its geoms, which the plant moves along the motion.
    """
    lo, hi = world.bounds
    z_lo = float(lo[2]) - 1.0
    if world.water is not None:
        z_lo = min(z_lo, world.water.surface_z - world.water.depth - 1.0)
    z_hi = float(hi[2]) + 3.0
    common = f'group="{GROUP_OBSTACLE}" contype="4" conaffinity="1" friction="0.5 0.005 0.0001"'
    motions = world.motions or (None,) * world.obstacle_count
    entries: List[List[Tuple[str, np.ndarray, str]]] = []     # per obstacle: its geoms
    for s in world.spheres:
        entries.append([('sphere', s[:3], f'{s[3]:.9g}')])
    for c in world.cylinders:
        entries.append([('cylinder', np.array([c[0], c[1], 0.5 * (z_lo + z_hi)]),
                         f'{c[2]:.9g} {0.5 * (z_hi - z_lo):.9g}')])
    ground = world.ground_z(world.points) if len(world.points) else np.zeros(0)
    groups: Dict[int, List[Tuple[str, np.ndarray, str]]] = {}
    for p, g, grp in zip(world.points, ground, world.point_groups):
        if abs(p[2] - g) <= 0.01:
            geom = ('cylinder', np.array([p[0], p[1], g + 0.5 * POST_HEIGHT]),
                    f'{POINT_RADIUS} {0.5 * POST_HEIGHT}')
        else:
            geom = ('sphere', p, f'{POINT_RADIUS}')
        groups.setdefault(int(grp), []).append(geom)
    entries += [groups[g] for g in sorted(groups)]
    out = []
    k = 0
    for j, (geoms, motion) in enumerate(zip(entries, motions)):
        origin = np.zeros(3) if motion is None else motion.start
        lines = []
        for kind, pos, size in geoms:
            lines.append(f'<geom name="obstacle_{k}" type="{kind}" pos="{_fmt(pos - origin)}" '
                         f'size="{size}" {common}/>')
            k += 1
        if motion is None:
            out += lines
        else:
            out += [f'<body name="moving_{j}" mocap="true" pos="{_fmt(origin)}">'] + lines + \
                ['</body>']
    return out


def start_centre(world: World, body: FishBody) -> np.ndarray:
    """Where the body's centre starts: the start pose, lifted onto the ground or bottom."""
    p = world.start.astype(float).copy()
    resting = float(world.ground_z(p[None])[0]) + body.half_height
    p[2] = max(p[2], resting) if world.in_water_region(p[None])[0] else resting
    return p


def world_to_mjcf(world: World, body: FishBody, timestep: float) -> str:
    """Return the MJCF document of ``world`` with the fish at its start pose."""
    start = start_centre(world, body)
    yaw = float(world.start_yaw)
    quat = [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]
    a, b, c = body.half_length, body.half_width, body.half_height
    inertia = body.inertia()
    parts = [
        f'<mujoco model="{world.name}">',
        f'<option timestep="{timestep:.9g}" integrator="implicitfast" gravity="0 0 '
        f'{-GRAVITY}" density="0" viscosity="0" cone="elliptic"/>',
        '<size memory="8M"/>',
        '<worldbody>',
    ]
    parts += terrain_geoms(world)
    parts += obstacle_geoms(world)
    parts += [
        f'<body name="fish" pos="{_fmt(start)}" quat="{_fmt(quat)}">',
        '<freejoint name="fish"/>',
        f'<inertial pos="0 0 {-body.com_below_centre:.9g}" mass="{body.mass:.9g}" '
        f'diaginertia="{_fmt(inertia)}"/>',
        f'<geom name="fish" type="ellipsoid" group="{GROUP_FISH}" size="{_fmt([a, b, c])}" '
        'mass="0" contype="1" conaffinity="6" condim="4" '
        f'fluidshape="ellipsoid" fluidcoef="{_fmt(FLUID_COEFFICIENTS)}" '
        'friction="0.85 0.04 0.0001"/>',
        '</body>',
        '</worldbody>',
        '</mujoco>',
    ]
    return '\n'.join(parts)
