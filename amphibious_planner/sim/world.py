"""
World model: world-file loading and validation, obstacle geometry, medium and pressure.

A world (README, "Worlds") is the ground truth that the simulator and the offline
tools run against; the planner itself never sees it, only the perception built from it.

Terrain: land is flat ground at the water's surface height (z = 0 without water).  Inside
the water polygon the bottom falls from the shoreline at ``shore_slope`` (rise over run)
until it reaches ``depth``, so a crawling fish walks down the shore into deep water instead
of stepping off a cliff, and the pressure rises smoothly while it does.
"""

from dataclasses import dataclass, field, replace
import math
import os
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .motion import Motion
from ..core.medium_detector import GRAVITY
from ..core.yaml_files import load_yaml_text, read_text, YamlFileError

#: Water density, kg/m^3, for the hydrostatic pressure (gravity: the detector's).
WATER_DENSITY = 1000.0
ATMOSPHERIC_PRESSURE = 101325.0  # Pa


class WorldError(ValueError):
    """A world file that cannot be used, with the file, the key and what was expected."""

    def __init__(self, source: str, key: str, message: str):
        self.source = source
        self.key = key
        super().__init__(f'{source}: {key}: {message}')


@dataclass(frozen=True)
class Water:
    """
    The water body: a vertical prism over a polygon.

    :param polygon: (V, 2) float64, metres, the shoreline in the world frame.
    :param surface_z: metres, height of the free surface.
    :param depth: metres, depth of the flat bottom below the surface.
    :param shore_slope: rise over run of the bottom near the shoreline.
    :param current: (3,) velocity of the water, world frame, m/s (the ``robot`` profile's
        plant drifts with it; the planner is not told).
    """

    polygon: np.ndarray
    surface_z: float = 0.0
    depth: float = 3.0
    shore_slope: float = 0.5
    current: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def bottom_z(self, xy: np.ndarray) -> np.ndarray:
        """Height of the bottom under (N, 2) positions inside the polygon, metres."""
        edge = distance_to_polygon_edges(np.atleast_2d(np.asarray(xy, float))[:, :2],
                                         self.polygon)
        return self.surface_z - np.minimum(self.depth, self.shore_slope * edge)


@dataclass(frozen=True)
class World:
    """
    A validated world.

    Obstacles are kept as arrays by type so that every query is vectorised.
    Shapes: ``spheres`` (S, 4) [x, y, z, r]; ``cylinders`` (C, 3) [x, y, r] (vertical,
    infinite height); ``points`` (P, 3) with ``point_groups`` (P,) int, the index of the
    world-file entry each point came from.
    """

    name: str
    start: np.ndarray
    start_yaw: float
    goal: np.ndarray
    goal_tolerance: float
    robot_radius: float
    spheres: np.ndarray
    cylinders: np.ndarray
    points: np.ndarray
    point_groups: np.ndarray
    water: Optional[Water]
    bounds: np.ndarray  # (2, 3): min and max corner
    source: str = '<memory>'
    obstacle_labels: Tuple[str, ...] = field(default=())
    #: One entry per obstacle (``obstacle_labels`` order): its :class:`Motion`, or None for
    #: a static one; empty when nothing moves.
    motions: Tuple[Optional[Motion], ...] = field(default=())

    # ------------------------------------------------------------------ geometry
    @property
    def is_planar(self) -> bool:
        """Return True for a 2-D world: no water and every z equal to 0."""
        if self.water is not None:
            return False
        zs = [self.start[2], self.goal[2]]
        zs += list(self.spheres[:, 2]) + list(self.points[:, 2])
        return bool(np.allclose(zs, 0.0)) if zs else True

    @property
    def moving(self) -> bool:
        """Return True when some obstacle moves (``motion`` in the world file)."""
        return any(m is not None for m in self.motions)

    def at(self, t: float) -> 'World':
        """
        Return a static snapshot: every obstacle where its motion has it at time ``t``.

        Without moving obstacles, the world itself.
        """
        if not self.moving:
            return self
        sph, cyl, pts = self.spheres.copy(), self.cylinders.copy(), self.points.copy()
        ns, nc = len(sph), len(cyl)
        for i, m in enumerate(self.motions):
            if m is None:
                continue
            d = m.displacement(float(t))
            if i < ns:
                sph[i, :3] += d
            elif i < ns + nc:
                cyl[i - ns, :2] += d[:2]
            else:
                pts[self.point_groups == i - ns - nc] += d
        return replace(self, spheres=sph, cylinders=cyl, points=pts, motions=())

    @property
    def obstacle_count(self) -> int:
        """Return the number of world-file obstacle entries."""
        n_groups = int(self.point_groups.max()) + 1 if len(self.point_groups) else 0
        return len(self.spheres) + len(self.cylinders) + n_groups

    def obstacle_distances(self, q: np.ndarray, t=None) -> np.ndarray:
        """
        Distance from points to each obstacle's surface (negative inside).

        :param q: (N, 3) float64, metres.
        :param t: the time of each point, a scalar or (N,), s: moving obstacles are where
            their motion has them then.  None: where they start.
        :return: (N, n_obstacles) float64, metres, columns in ``obstacle_labels`` order.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        cols = []
        if len(self.spheres):
            d = np.linalg.norm(q[:, None, :] - self.spheres[None, :, :3], axis=2)
            cols.append(d - self.spheres[None, :, 3])
        if len(self.cylinders):
            d = np.linalg.norm(q[:, None, :2] - self.cylinders[None, :, :2], axis=2)
            cols.append(d - self.cylinders[None, :, 2])
        if len(self.points):
            d = np.linalg.norm(q[:, None, :] - self.points[None, :, :], axis=2)
            n_groups = int(self.point_groups.max()) + 1
            per_group = np.full((len(q), n_groups), np.inf)
            for g in range(n_groups):
                per_group[:, g] = d[:, self.point_groups == g].min(axis=1)
            cols.append(per_group)
        if not cols:
            return np.full((len(q), 0), np.inf)
        out = np.concatenate(cols, axis=1)
        if t is not None and self.moving:
            self._moving_distances(q, np.broadcast_to(np.asarray(t, float), (len(q),)), out)
        return out

    def _moving_distances(self, q: np.ndarray, t: np.ndarray, out: np.ndarray) -> None:
        """Overwrite the moving obstacles' columns of ``out`` with their distances at ``t``."""
        ns, nc = len(self.spheres), len(self.cylinders)
        for i, m in enumerate(self.motions):
            if m is None:
                continue
            rel = q - m.displacement(t)          # the point as seen from the unmoved obstacle
            if i < ns:
                s = self.spheres[i]
                out[:, i] = np.linalg.norm(rel - s[:3], axis=1) - s[3]
            elif i < ns + nc:
                c = self.cylinders[i - ns]
                out[:, i] = np.linalg.norm(rel[:, :2] - c[:2], axis=1) - c[2]
            else:
                group = self.points[self.point_groups == i - ns - nc]
                out[:, i] = np.linalg.norm(rel[:, None, :] - group[None, :, :],
                                           axis=2).min(axis=1)

    def clearance(self, q: np.ndarray, t=None) -> np.ndarray:
        """
        Clearance of the robot (a sphere of ``robot_radius``) at positions ``q``.

        :param q: (N, 3) or (3,) float64, metres.
        :param t: the time of each position (scalar or (N,)), s, for moving obstacles.
        :return: (N,) float64, metres; negative means collision.  +inf without obstacles.
        """
        d = self.obstacle_distances(q, t)
        if d.shape[1] == 0:
            return np.full(d.shape[0], np.inf)
        return d.min(axis=1) - self.robot_radius

    # ------------------------------------------------------------------ water
    def in_water_region(self, xy: np.ndarray) -> np.ndarray:
        """Return (N,) bool: the horizontal position lies inside the water polygon."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))[:, :2]
        if self.water is None:
            return np.zeros(len(xy), dtype=bool)
        return points_in_polygon(xy, self.water.polygon)

    def ground_z(self, xy: np.ndarray) -> np.ndarray:
        """
        Terrain height under horizontal positions: the ground on land, the bottom in water.

        :param xy: (N, 2) or (N, 3) float64, metres.
        :return: (N,) float64, metres.
        """
        xy = np.atleast_2d(np.asarray(xy, dtype=float))[:, :2]
        if self.water is None:
            return np.zeros(len(xy))
        w = self.water
        z = np.full(len(xy), w.surface_z)
        inside = points_in_polygon(xy, w.polygon)
        if inside.any():
            z[inside] = w.bottom_z(xy[inside])
        return z

    def depth_at(self, q: np.ndarray) -> np.ndarray:
        """Return (N,) metres below the water surface (0 on land or above the surface)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if self.water is None:
            return np.zeros(len(q))
        inside = self.in_water_region(q)
        return np.where(inside, np.maximum(0.0, self.water.surface_z - q[:, 2]), 0.0)

    def pressure_at(self, q: np.ndarray,
                    atmospheric: float = ATMOSPHERIC_PRESSURE) -> np.ndarray:
        """Return (N,) Pa: atmospheric plus hydrostatic pressure at positions ``q``."""
        return atmospheric + WATER_DENSITY * GRAVITY * self.depth_at(q)

    def medium_at(self, q: np.ndarray) -> np.ndarray:
        """Return (N,) array of 'land' / 'water': the true medium (for ground truth)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        wet = self.in_water_region(q)
        if self.water is not None:
            wet &= q[:, 2] < self.water.surface_z - 1e-9
        return np.where(wet, 'water', 'land')

    def feasible_z(self, q: np.ndarray) -> np.ndarray:
        """
        Project positions onto where the robot can be.

        On the ground on land, between the bottom and the surface in water.

        :param q: (N, 3) float64, metres.
        :return: (N, 3) float64, metres.
        """
        q = np.array(np.atleast_2d(q), dtype=float)
        ground = self.ground_z(q)
        wet = self.in_water_region(q)
        top = np.where(wet, self.water.surface_z if self.water is not None else 0.0, ground)
        q[:, 2] = np.clip(q[:, 2], ground, top)
        return q


# ---------------------------------------------------------------------- polygon helpers
def points_in_polygon(xy: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """
    Even-odd ray casting for many points at once.

    :param xy: (N, 2) float64.
    :param polygon: (V, 2) float64, vertices in order (closed implicitly).
    :return: (N,) bool.
    """
    x = xy[:, 0:1]
    y = xy[:, 1:2]
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    straddle = (a[None, :, 1] > y) != (b[None, :, 1] > y)
    dy = b[:, 1] - a[:, 1]
    safe_dy = np.where(dy == 0.0, 1.0, dy)
    x_cross = a[None, :, 0] + (y - a[None, :, 1]) * (b[:, 0] - a[:, 0])[None, :] / safe_dy
    hits = straddle & (x < x_cross)
    return (np.count_nonzero(hits, axis=1) % 2) == 1


def distance_to_polygon_edges(xy: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Return (N,) distance from each point to the nearest polygon edge, metres."""
    a = polygon[None, :, :]
    b = np.roll(polygon, -1, axis=0)[None, :, :]
    p = xy[:, None, :]
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=2) / np.maximum(np.sum(ab * ab, axis=2), 1e-12),
                0.0, 1.0)
    closest = a + t[:, :, None] * ab
    return np.linalg.norm(p - closest, axis=2).min(axis=1)


# ---------------------------------------------------------------------- loading
#: Obstacles a world file may hold (a BARN world has about 300; each is a MuJoCo geom and
#: a column of the exact ground-truth distance).
MAX_OBSTACLES = 20_000
_TOP_KEYS = {'name', 'start', 'goal', 'robot', 'obstacles', 'water', 'bounds'}
_REQUIRED = {'start', 'goal'}


class _Reader:
    """Typed access into the parsed YAML with errors that name the file and key."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, message: str):
        raise WorldError(self.source, key, message)

    def mapping(self, value: Any, key: str, allowed: set,
                required: Sequence[str] = ()) -> Dict[str, Any]:
        if not isinstance(value, dict):
            self.fail(key, f'expected a mapping, got {type(value).__name__}')
        unknown = sorted(set(value) - allowed)
        if unknown:
            self.fail(f'{key}.{unknown[0]}' if key else unknown[0],
                      f'unknown key (allowed: {", ".join(sorted(allowed))})')
        for r in required:
            if r not in value:
                self.fail(f'{key}.{r}' if key else r, 'missing required key')
        return value

    def number(self, value: Any, key: str, positive: bool = False,
               non_negative: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(key, f'expected a number, got {value!r}')
        v = float(value)
        if not math.isfinite(v):
            self.fail(key, f'expected a finite number, got {value!r}')
        if positive and v <= 0.0:
            self.fail(key, f'expected a number > 0, got {value!r}')
        if non_negative and v < 0.0:
            self.fail(key, f'expected a number >= 0, got {value!r}')
        return v

    def vector(self, value: Any, key: str, sizes: Sequence[int] = (3,)) -> np.ndarray:
        if not isinstance(value, (list, tuple)) or len(value) not in sizes:
            want = ' or '.join(f'a list of {n} numbers' for n in sizes)
            self.fail(key, f'expected {want}, got {value!r}')
        return np.array([self.number(v, f'{key}[{i}]') for i, v in enumerate(value)])


def load_world(path: str) -> World:
    """
    Load and validate a world file.

    :param path: path to a YAML world file.
    :return: the validated :class:`World`.
    :raises WorldError: on any problem, naming the file, the key and what was expected.
    """
    source = os.path.basename(path)
    try:
        text = read_text(path, source)
    except YamlFileError as e:
        raise WorldError(source, '<file>', e.reason) from None
    return parse_world(text, source=source,
                       default_name=os.path.splitext(os.path.basename(path))[0])


def parse_world(text: str, source: str = '<string>', default_name: str = 'world') -> World:
    """Parse and validate world-file YAML text (see :func:`load_world`)."""
    r = _Reader(source)
    try:
        doc = load_yaml_text(text, source)
    except YamlFileError as e:
        raise WorldError(source, '<file>', e.reason) from None
    if doc is None:
        r.fail('<file>', 'empty world file')
    return world_from_document(doc, source, default_name)


def world_from_document(doc, source: str = '<document>', default_name: str = 'world') -> World:
    """Validate a world already parsed into Python objects (the YAML's mapping)."""
    r = _Reader(source)
    doc = r.mapping(doc, '', _TOP_KEYS, _REQUIRED)

    name = doc.get('name', default_name)
    if not isinstance(name, str) or not name:
        r.fail('name', f'expected a non-empty string, got {name!r}')

    start = r.mapping(doc['start'], 'start', {'position', 'yaw'}, ['position'])
    start_pos = r.vector(start['position'], 'start.position')
    start_yaw = r.number(start.get('yaw', 0.0), 'start.yaw')

    goal = r.mapping(doc['goal'], 'goal', {'position', 'tolerance'}, ['position'])
    goal_pos = r.vector(goal['position'], 'goal.position')
    tol = r.number(goal.get('tolerance', 0.2), 'goal.tolerance', positive=True)

    robot = r.mapping(doc.get('robot', {}) or {}, 'robot', {'radius'})
    radius = r.number(robot.get('radius', 0.3), 'robot.radius', positive=True)

    spheres: List[List[float]] = []
    cylinders: List[List[float]] = []
    points: List[np.ndarray] = []
    groups: List[np.ndarray] = []
    labels_s, labels_c, labels_p = [], [], []
    moves_s, moves_c, moves_p = [], [], []      # each entry's motion block, or None
    obstacles = doc.get('obstacles', []) or []
    if not isinstance(obstacles, list):
        r.fail('obstacles', f'expected a list, got {type(obstacles).__name__}')

    def too_many(count: int, key: str) -> None:
        if count > MAX_OBSTACLES:
            r.fail(key, f'{count} obstacles: more than the {MAX_OBSTACLES} a world may hold '
                   '(spheres, cylinders and points together; each is a MuJoCo geom and a '
                   'column of the exact ground-truth distances)')
    too_many(len(obstacles), 'obstacles')
    point_count = point_entries = 0
    for i, ob in enumerate(obstacles):
        key = f'obstacles[{i}]'
        if not isinstance(ob, dict) or 'type' not in ob:
            r.fail(key, 'expected a mapping with a "type" (sphere, cylinder, points)')
        kind = ob['type']
        if kind == 'sphere':
            ob = r.mapping(ob, key, {'type', 'center', 'radius', 'motion'},
                           ['center', 'radius'])
            c = r.vector(ob['center'], f'{key}.center')
            rad = r.number(ob['radius'], f'{key}.radius', positive=True)
            spheres.append([*c, rad])
            labels_s.append(f'{key} (sphere)')
            moves_s.append(_motion_block(r, ob, key, c, np.full(3, rad), planar=False))
        elif kind == 'cylinder':
            ob = r.mapping(ob, key, {'type', 'center', 'radius', 'motion'},
                           ['center', 'radius'])
            c = r.vector(ob['center'], f'{key}.center', sizes=(2,))
            rad = r.number(ob['radius'], f'{key}.radius', positive=True)
            cylinders.append([*c, rad])
            labels_c.append(f'{key} (cylinder)')
            moves_c.append(_motion_block(r, ob, key, np.array([c[0], c[1], 0.0]),
                                         np.array([rad, rad, 0.0]), planar=True))
        elif kind == 'points':
            ob = r.mapping(ob, key, {'type', 'points', 'motion'}, ['points'])
            pts = ob['points']
            if not isinstance(pts, list) or not pts:
                r.fail(f'{key}.points', 'expected a non-empty list of [x, y, z]')
            point_count += len(pts)
            point_entries += 1
            too_many(len(obstacles) - point_entries + point_count, f'{key}.points')
            arr = np.array([r.vector(p, f'{key}.points[{j}]') for j, p in enumerate(pts)])
            groups.append(np.full(len(arr), len(points), dtype=int))
            points.append(arr)
            labels_p.append(f'{key} (points)')
            centroid = arr.mean(axis=0)
            moves_p.append(_motion_block(r, ob, key, centroid,
                                         np.abs(arr - centroid).max(axis=0), planar=False))
        else:
            r.fail(f'{key}.type', f'expected sphere, cylinder or points, got {kind!r}')

    water = None
    if doc.get('water') is not None:
        wd = r.mapping(doc['water'], 'water',
                       {'polygon', 'surface_z', 'depth', 'shore_slope', 'current'}, ['polygon'])
        poly = wd['polygon']
        if not isinstance(poly, list) or len(poly) < 3:
            r.fail('water.polygon', 'expected a list of at least 3 [x, y] vertices')
        poly_arr = np.array([r.vector(p, f'water.polygon[{j}]', sizes=(2,))
                             for j, p in enumerate(poly)])
        area = 0.5 * abs(np.dot(poly_arr[:, 0], np.roll(poly_arr[:, 1], -1))
                         - np.dot(poly_arr[:, 1], np.roll(poly_arr[:, 0], -1)))
        if area < 1e-9:
            r.fail('water.polygon', 'polygon has zero area')
        water = Water(polygon=poly_arr,
                      surface_z=r.number(wd.get('surface_z', 0.0), 'water.surface_z'),
                      depth=r.number(wd.get('depth', 3.0), 'water.depth', positive=True),
                      shore_slope=r.number(wd.get('shore_slope', 0.5), 'water.shore_slope',
                                           positive=True),
                      current=r.vector(wd.get('current', [0.0, 0.0, 0.0]), 'water.current'))

    sph = np.array(spheres, dtype=float).reshape(-1, 4)
    cyl = np.array(cylinders, dtype=float).reshape(-1, 3)
    pts_arr = np.concatenate(points) if points else np.zeros((0, 3))
    grp_arr = np.concatenate(groups) if groups else np.zeros(0, dtype=int)

    if doc.get('bounds') is not None:
        bd = r.mapping(doc['bounds'], 'bounds', {'min', 'max'}, ['min', 'max'])
        lo = r.vector(bd['min'], 'bounds.min')
        hi = r.vector(bd['max'], 'bounds.max')
        if np.any(hi < lo):
            r.fail('bounds', f'max {hi.tolist()} is below min {lo.tolist()}')
    else:
        blocks = [b for b in moves_s + moves_c + moves_p if b is not None]
        route = [b.route for b in blocks if b.route is not None]
        lo, hi = _default_bounds(start_pos, goal_pos, sph, cyl, pts_arr, water,
                                 np.concatenate(route) if route else np.zeros((0, 3)))
    motions = tuple(None if b is None else b.motion(r, lo, hi)
                    for b in moves_s + moves_c + moves_p)

    world = World(name=name, start=start_pos, start_yaw=start_yaw, goal=goal_pos,
                  goal_tolerance=tol, robot_radius=radius, spheres=sph, cylinders=cyl,
                  points=pts_arr, point_groups=grp_arr, water=water,
                  bounds=np.stack([lo, hi]), source=source,
                  obstacle_labels=tuple(labels_s + labels_c + labels_p),
                  motions=motions if any(m is not None for m in motions) else ())
    _check_pose(r, world, 'start.position', start_pos)
    _check_pose(r, world, 'goal.position', goal_pos)
    return world


@dataclass
class _MotionBlock:
    """A parsed, checked ``motion`` block; :meth:`motion` resolves the box (bounds known)."""

    key: str
    start: np.ndarray               # the entry's reference point
    extent: np.ndarray              # its half size about that point per axis
    velocity: Optional[np.ndarray] = None
    box: Optional[Tuple[np.ndarray, np.ndarray]] = None
    route: Optional[np.ndarray] = None      # the waypoints, (W, 3)
    speed: float = 0.0
    loop: bool = True

    def motion(self, r: '_Reader', lo: np.ndarray, hi: np.ndarray) -> Motion:
        if self.velocity is None:
            route = np.vstack([self.start[None], self.route] +
                              ([self.start[None]] if self.loop else []))
            return Motion(self.start, route=route, speed=self.speed, loop=self.loop)
        b_lo, b_hi = self.box if self.box is not None else (lo, hi)
        low, high = b_lo + self.extent, b_hi - self.extent
        fixed = self.velocity == 0.0        # an axis it does not move along is not bounded
        low, high = np.where(fixed, self.start, low), np.where(fixed, self.start, high)
        where = f'{self.key}.motion.box' if self.box is not None else 'bounds'
        if np.any(high < low):
            r.fail(where, f'too small for {self.key} ({(2.0 * self.extent).tolist()} m '
                          'across) to move in')
        if np.any(self.start < low - 1e-9) or np.any(self.start > high + 1e-9):
            r.fail(where, f'{self.key} does not lie wholly inside it at the start')
        return Motion(self.start, velocity=self.velocity, low=low, high=high)


def _motion_block(r: '_Reader', ob: Dict[str, Any], key: str, start: np.ndarray,
                  extent: np.ndarray, planar: bool) -> Optional[_MotionBlock]:
    """Check an obstacle's ``motion`` (``planar``: a cylinder, which moves horizontally)."""
    if ob.get('motion') is None:
        return None
    k = f'{key}.motion'
    m = r.mapping(ob['motion'], k, {'velocity', 'box', 'waypoints', 'speed', 'loop'})
    if ('velocity' in m) == ('waypoints' in m):
        r.fail(k, 'give either velocity (bouncing) or waypoints (with speed)')
    block = _MotionBlock(key, start, extent)
    if 'velocity' in m:
        unknown = sorted({'speed', 'loop'} & set(m))
        if unknown:
            r.fail(f'{k}.{unknown[0]}', 'belongs to waypoints, not to velocity')
        v = r.vector(m['velocity'], f'{k}.velocity', sizes=(2, 3) if planar else (3,))
        if planar and len(v) == 3 and v[2] != 0.0:
            r.fail(f'{k}.velocity', 'a cylinder moves horizontally: vz must be 0')
        block.velocity = np.array([v[0], v[1], 0.0 if planar else v[2]])
        if m.get('box') is not None:
            bd = r.mapping(m['box'], f'{k}.box', {'min', 'max'}, ['min', 'max'])
            b_lo = r.vector(bd['min'], f'{k}.box.min')
            b_hi = r.vector(bd['max'], f'{k}.box.max')
            if np.any(b_hi < b_lo):
                r.fail(f'{k}.box', f'max {b_hi.tolist()} is below min {b_lo.tolist()}')
            block.box = (b_lo, b_hi)
        return block
    if 'box' in m:
        r.fail(f'{k}.box', 'belongs to velocity (a bouncing motion), not to waypoints')
    if 'speed' not in m:
        r.fail(f'{k}.speed', 'missing required key (m/s along the waypoints)')
    block.speed = r.number(m['speed'], f'{k}.speed', non_negative=True)
    loop = m.get('loop', True)
    if not isinstance(loop, bool):
        r.fail(f'{k}.loop', f'expected true or false, got {loop!r}')
    block.loop = loop
    wps = m['waypoints']
    if not isinstance(wps, list) or not wps:
        r.fail(f'{k}.waypoints', 'expected a non-empty list of [x, y, z]')
    route = np.array([r.vector(w, f'{k}.waypoints[{j}]', sizes=(2, 3) if planar else (3,))
                      .tolist() + ([0.0] if planar else [])
                      for j, w in enumerate(wps)], dtype=float)[:, :3]
    if planar:
        route[:, 2] = 0.0
    block.route = route
    return block


def _default_bounds(start, goal, sph, cyl, pts, water,
                    waypoints: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Bounding box of everything in the world, padded by 2 m horizontally."""
    stack = [start[None], goal[None], waypoints]
    if len(sph):
        stack += [sph[:, :3] - sph[:, 3:4], sph[:, :3] + sph[:, 3:4]]
    if len(cyl):
        z = np.zeros((len(cyl), 1))
        stack += [np.hstack([cyl[:, :2] - cyl[:, 2:3], z]),
                  np.hstack([cyl[:, :2] + cyl[:, 2:3], z])]
    if len(pts):
        stack.append(pts)
    if water is not None:
        z = np.full((len(water.polygon), 1), water.surface_z)
        stack += [np.hstack([water.polygon, z]), np.hstack([water.polygon, z - water.depth])]
    allp = np.concatenate(stack)
    pad = np.array([2.0, 2.0, 0.5])
    return allp.min(axis=0) - pad, allp.max(axis=0) + pad


def _check_pose(r: _Reader, world: World, key: str, pos: np.ndarray) -> None:
    """Reject a start or goal out of bounds, in collision or off the terrain."""
    lo, hi = world.bounds
    if np.any(pos < lo - 1e-9) or np.any(pos > hi + 1e-9):
        r.fail(key, f'{pos.tolist()} is outside the world bounds '
                    f'{lo.tolist()} .. {hi.tolist()}')
    d = world.obstacle_distances(pos[None])[0]
    if len(d):
        i = int(np.argmin(d))
        if d[i] < world.robot_radius:
            where = 'inside' if d[i] < 0 else f'{d[i]:.3f} m from'
            r.fail(key, f'{pos.tolist()} is {where} {world.obstacle_labels[i]}, closer than '
                        f'the robot radius {world.robot_radius} m')
    ground = float(world.ground_z(pos[None])[0])
    wet = bool(world.in_water_region(pos[None])[0])
    if wet:
        top = world.water.surface_z
        if pos[2] < ground - 1e-6 or pos[2] > top + 1e-6:
            r.fail(key, f'z = {pos[2]} is outside the water column here '
                        f'[{ground:.3f}, {top:.3f}] (bottom .. surface)')
    elif abs(pos[2] - ground) > 1e-6:
        r.fail(key, f'z = {pos[2]} is off the ground: on land the robot stands at '
                    f'z = {ground}')
