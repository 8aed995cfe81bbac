"""
Benchmark worlds: seeded families that break the classic methods, and the BARN set.

Families (``generate(family, seed)``): goal beside an obstacle, obstacle on the start-goal
line, symmetric pair, U-shaped trap, narrow gap, cluttered forest (2-D land), underwater
forest (3-D) and shore crossing (land start, water goal, obstacles on both sides).  Every
world is validated by the same loader as a world file.  BARN worlds are read from
``../shared/benchmarks/barn/barn_train.npz`` (never copied into the repository) when it is
there or named, and otherwise generated (:mod:`barn_generator`).
"""

from dataclasses import replace
import math
import os
from typing import Dict, List, Optional

import numpy as np

from .barn_generator import barn_land_world, generated_barn_world
from .common import UsageError
from ..sim.world import Water, World, world_from_document, WorldError

FAMILIES = ('goal_beside_obstacle', 'obstacle_on_line', 'symmetric_pair', 'u_trap',
            'narrow_gap', 'cluttered_forest', 'underwater_forest', 'shore_crossing', 'moving')
#: What the ``moving`` family's seeds make, in turn (seed modulo 3).
MOVING_KINDS = ('land', 'water', 'shore')
#: Speeds of the moving obstacles, m/s (the fish: 0.13 on land, 0.23 under water).
LAND_MOVER_SPEED, WATER_MOVER_SPEED = (0.03, 0.10), (0.05, 0.20)
ROBOT_RADIUS = 0.3
WATER = [[6.0, -30.0], [60.0, -30.0], [60.0, 30.0], [6.0, 30.0]]
#: The slope and depth of the bottom off the shore of WATER.
SHORE_SLOPE, WATER_DEPTH = 0.5, 3.0


def _wall(a, b, z=0.0, step=0.05) -> List[List[float]]:
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(2, int(math.ceil(np.linalg.norm(b - a) / step)) + 1)
    return [[float(x), float(y), z] for x, y in np.linspace(a, b, n)]


def _moving_doc(seed: int, rng: np.random.Generator) -> Dict:
    """
    Return the document of a ``moving`` world: 3-8 obstacles crossing the way, a few still.

    By seed: a BARN-like field on land (cylinders at 0.03-0.10 m/s), open water (spheres at
    0.05-0.20 m/s, a little vertical motion) or a shore crossing with swimmers (spheres
    in the water).  Each bounces inside a box between the start and the goal (none starts
    nearer than 1.5 m to either), heading across the start-goal line within 0.8 rad
    (46 deg): none runs at the robot's start.
    """
    kind = MOVING_KINDS[seed % len(MOVING_KINDS)]
    length = float(rng.uniform(8.0, 11.0))
    wet = kind != 'land'
    z_start = -float(rng.uniform(1.0, 2.0)) if kind == 'water' else 0.0
    z_goal = -float(rng.uniform(0.8, 2.0)) if wet else 0.0
    if kind == 'shore':
        # the water (WATER) begins at x = 6; its bottom is 2.5 m deep from x = 11
        length = float(rng.uniform(13.5, 15.0))
    x_lo = 11.0 if kind == 'shore' else 1.5
    box_min = [x_lo, -3.0, -2.4]
    box_max = [length - 1.5, 3.0, -0.4]
    obstacles: List[Dict] = []
    speeds = WATER_MOVER_SPEED if wet else LAND_MOVER_SPEED
    for _ in range(int(rng.integers(2, 5))):               # static ones, off the line
        p = [float(rng.uniform(x_lo, length - 1.5)),
             float(rng.choice([-1, 1]) * rng.uniform(1.2, 2.5))]
        if wet:
            obstacles.append({'type': 'sphere', 'radius': float(rng.uniform(0.2, 0.4)),
                              'center': p + [float(rng.uniform(-2.2, -0.6))]})
        else:
            obstacles.append({'type': 'cylinder', 'center': p,
                              'radius': float(rng.uniform(0.1, 0.3))})
    for _ in range(int(rng.integers(3, 9))):
        r = float(rng.uniform(0.15, 0.35))
        speed = float(rng.uniform(*speeds))
        across = float(rng.choice([-1.0, 1.0])) * 0.5 * math.pi + float(rng.uniform(-0.8, 0.8))
        v = [speed * math.cos(across), speed * math.sin(across)]
        x = float(rng.uniform(box_min[0] + r, box_max[0] - r))
        y = float(rng.uniform(-2.6, 2.6))
        box = {'min': [box_min[0], box_min[1], box_min[2] if wet else -1.0],
               'max': [box_max[0], box_max[1], box_max[2] if wet else 1.0]}
        if wet:
            z = float(rng.uniform(-2.2 + r, -0.6 - r))
            vz = float(rng.uniform(-0.2, 0.2)) * speed
            obstacles.append({'type': 'sphere', 'center': [x, y, z], 'radius': r,
                              'motion': {'velocity': v + [vz], 'box': box}})
        else:
            obstacles.append({'type': 'cylinder', 'center': [x, y], 'radius': r,
                              'motion': {'velocity': v, 'box': box}})
    doc = {'name': f'moving_{kind}_{seed}',
           'start': {'position': [0.0, 0.0, z_start], 'yaw': float(rng.uniform(-0.5, 0.5))},
           'goal': {'position': [length, float(rng.uniform(-1.0, 1.0)), z_goal],
                    'tolerance': 0.25},
           'robot': {'radius': ROBOT_RADIUS}, 'obstacles': obstacles,
           'bounds': {'min': [-2.0, -5.0, -3.5], 'max': [length + 2.0, 5.0, 1.0]}}
    if kind == 'water':
        doc['water'] = {'polygon': [[-5.0, -30.0], [60.0, -30.0], [60.0, 30.0], [-5.0, 30.0]],
                        'depth': WATER_DEPTH, 'shore_slope': SHORE_SLOPE}
    elif kind == 'shore':
        doc['water'] = {'polygon': WATER, 'depth': WATER_DEPTH, 'shore_slope': SHORE_SLOPE}
    return doc


def _doc(family: str, seed: int, rng: np.random.Generator) -> Dict:
    if family == 'moving':
        return _moving_doc(seed, rng)
    length = float(rng.uniform(7.0, 10.0))
    heading = float(rng.uniform(-0.6, 0.6))
    u = np.array([math.cos(heading), math.sin(heading)])
    n = np.array([-u[1], u[0]])
    start = np.zeros(2)
    goal = start + length * u
    obstacles: List[Dict] = []
    z_goal = 0.0
    water = None

    def cyl(p, r):
        obstacles.append({'type': 'cylinder', 'center': [float(p[0]), float(p[1])],
                          'radius': float(r)})

    if family == 'goal_beside_obstacle':
        r = float(rng.uniform(0.15, 0.4))
        side = float(rng.uniform(-1.2, 1.2))
        d = ROBOT_RADIUS + r + float(rng.uniform(0.05, 0.25))
        cyl(goal + d * (math.cos(side) * u + math.sin(side) * n), r)
        for _ in range(3):
            cyl(start + rng.uniform(0.3, 0.7) * length * u + rng.uniform(-2, 2) * n,
                rng.uniform(0.2, 0.4))
    elif family == 'obstacle_on_line':
        cyl(start + rng.uniform(0.35, 0.65) * length * u, rng.uniform(0.3, 0.8))
    elif family == 'symmetric_pair':
        mid = start + rng.uniform(0.35, 0.6) * length * u
        r = float(rng.uniform(0.25, 0.45))
        gap = float(rng.uniform(0.2, 0.5))            # narrower than the robot: a trap
        for s in (-1, 1):
            cyl(mid + s * (gap / 2 + r) * n, r)
    elif family == 'u_trap':
        mid = start + rng.uniform(0.45, 0.6) * length * u
        w, depth = float(rng.uniform(1.2, 2.2)), float(rng.uniform(0.8, 1.5))
        pts = (_wall(mid - w * n, mid + w * n)
               + _wall(mid - w * n, mid - w * n - depth * u)
               + _wall(mid + w * n, mid + w * n - depth * u))
        obstacles.append({'type': 'points', 'points': pts})
    elif family == 'narrow_gap':
        mid = start + rng.uniform(0.4, 0.6) * length * u
        gap = 2 * ROBOT_RADIUS + float(rng.uniform(0.2, 0.45))
        off = float(rng.uniform(-0.5, 0.5))
        obstacles.append({'type': 'points', 'points':
                          _wall(mid + (off + gap / 2) * n, mid + (off + 3.0) * n)
                          + _wall(mid + (off - gap / 2) * n, mid + (off - 3.0) * n)})
    elif family == 'cluttered_forest':
        for _ in range(int(rng.integers(15, 30))):
            cyl(start + rng.uniform(0.1, 0.9) * length * u + rng.uniform(-2.5, 2.5) * n,
                rng.uniform(0.1, 0.3))
    elif family == 'underwater_forest':
        water = [[-5.0, -30.0], [60.0, -30.0], [60.0, 30.0], [-5.0, 30.0]]
        z0 = -float(rng.uniform(1.0, 2.0))
        z_goal = -float(rng.uniform(1.0, 2.0))
        obstacles_3d = []
        for _ in range(int(rng.integers(12, 24))):
            p = start + rng.uniform(0.1, 0.9) * length * u + rng.uniform(-2.0, 2.0) * n
            obstacles_3d.append({'type': 'sphere', 'center': [float(p[0]), float(p[1]),
                                                              float(rng.uniform(-2.6, -0.4))],
                                 'radius': float(rng.uniform(0.2, 0.5))})
        obstacles = obstacles_3d
        return {'name': f'{family}_{seed}',
                'start': {'position': [0.0, 0.0, z0], 'yaw': float(rng.uniform(-3, 3))},
                'goal': {'position': [float(goal[0]), float(goal[1]), z_goal],
                         'tolerance': 0.25},
                'robot': {'radius': ROBOT_RADIUS}, 'obstacles': obstacles,
                'water': {'polygon': water, 'depth': 3.0, 'shore_slope': 0.5}}
    elif family == 'shore_crossing':
        heading = float(rng.uniform(-0.3, 0.3))
        goal = np.array([float(rng.uniform(10.0, 13.0)), 10.0 * math.tan(heading)])
        z_goal = -float(rng.uniform(0.6, 2.0))
        water = WATER
        for _ in range(int(rng.integers(3, 6))):
            cyl([rng.uniform(1.5, 5.2), rng.uniform(-2, 2) + 0.5 * goal[1]],
                rng.uniform(0.15, 0.4))
        for _ in range(int(rng.integers(3, 6))):
            centre = [float(rng.uniform(7.5, goal[0] - 0.8)),
                      float(rng.uniform(-2, 2) + 0.8 * goal[1]), float(rng.uniform(-2.2, -0.4))]
            radius = float(rng.uniform(0.25, 0.5))
            # a rock may be half sunk in the slope, not buried under it (nothing sees or
            # touches it there, but its surface would count in the clearance)
            bottom = float(Water(np.array(WATER), depth=WATER_DEPTH,
                                 shore_slope=SHORE_SLOPE).bottom_z(centre[:2])[0])
            if centre[2] + radius < bottom + 0.05:
                centre[2] = float(rng.uniform(bottom + 0.05 - radius, -0.4))
            obstacles.append({'type': 'sphere', 'center': centre, 'radius': radius})
    else:
        raise ValueError(f'unknown family {family!r}')
    yaw = float(heading + rng.uniform(-0.5, 0.5))
    doc = {'name': f'{family}_{seed}',
           'start': {'position': [0.0, 0.0, 0.0], 'yaw': yaw},
           'goal': {'position': [float(goal[0]), float(goal[1]), z_goal], 'tolerance': 0.25},
           'robot': {'radius': ROBOT_RADIUS}, 'obstacles': obstacles}
    if water is not None:
        doc['water'] = {'polygon': water, 'depth': WATER_DEPTH, 'shore_slope': SHORE_SLOPE}
    return doc


def generate(family: str, seed: int) -> World:
    """Return a valid world of ``family``; the seed picks it (retrying invalid draws)."""
    for attempt in range(100):
        rng = np.random.default_rng([seed, attempt, FAMILIES.index(family)])
        doc = _doc(family, seed, rng)
        try:
            return world_from_document(doc, source=f'{doc["name"]}.yaml')
        except WorldError:
            continue
    raise RuntimeError(f'no valid {family} world for seed {seed}')


#: Not generated: the bundled demo world, one run per seed (sensor noise and odometry
#: errors change with it); ``bench quality --families`` may name it.
DEMO_FAMILY = 'amphibious_demo'


def family_world(family: str, key: int) -> World:
    """World ``key`` of ``family`` (the demo family is the same world for every key)."""
    if family == DEMO_FAMILY:
        from ..resources import world_path
        from ..sim.world import load_world
        return load_world(world_path(DEMO_FAMILY))
    return generate(family, key)


def with_cross_current(world: World, speed: float, side: int = 1) -> World:
    """
    Return ``world`` with a horizontal current of ``speed`` m/s across the start-goal line.

    ``side`` +1 sets it toward the left of the line (seen from the start), -1 the right.
    """
    d = world.goal[:2] - world.start[:2]
    n = np.array([-d[1], d[0]]) / max(float(np.linalg.norm(d)), 1e-9)
    current = np.array([n[0], n[1], 0.0]) * float(speed) * (1 if side >= 0 else -1)
    return replace(world, water=replace(world.water, current=current))


GENERATED_BARN = 'generated'


def find_barn_data(explicit: Optional[str] = None) -> Optional[str]:
    """
    Choose the BARN worlds: a path to ``barn_train.npz``, or None for the generated set.

    ``explicit`` (``bench --barn-data``) wins: a path, or ``generated``.  Then
    ``$AMPHIBIOUS_BARN``; then ``shared/benchmarks/barn/barn_train.npz`` beside the
    checkout; without any, the project's own generated worlds (:mod:`barn_generator`).
    A path given that does not exist is an error (FileNotFoundError), never a fallback.
    """
    for given in (explicit, os.environ.get('AMPHIBIOUS_BARN')):
        if given:
            if given == GENERATED_BARN:
                return None
            if not os.path.isfile(given):
                raise FileNotFoundError(f'BARN data not found at {given}')
            return given
    here = os.path.dirname(os.path.abspath(__file__))
    for up in range(2, 6):
        base = os.path.join(here, *(['..'] * up))
        cand = os.path.join(base, 'shared', 'benchmarks', 'barn', 'barn_train.npz')
        if os.path.exists(cand):
            return os.path.normpath(cand)
    return None


def barn_data_arg(choice: Optional[str]) -> Optional[str]:
    """Return the BARN file ``--barn-data`` and the environment choose (None: generated)."""
    try:
        return find_barn_data(choice)
    except FileNotFoundError as e:
        raise UsageError(f'{e} (--barn-data or AMPHIBIOUS_BARN: a barn_train.npz, '
                         'or "generated" for the project\'s own BARN-style worlds)')


def barn_keys(data: Optional[str], count: int) -> List[int]:
    """Return the first ``count`` keys of the BARN set: world numbers, or generated indices."""
    if data is None:
        return list(range(count))
    return [int(i) for i in np.load(data)['world_ids'][:count]]


def barn_world(data: Optional[str], key: int) -> World:
    """Return one BARN world by its key (see :func:`barn_keys`)."""
    if data is None:
        return generated_barn_world(key)
    return barn_worlds(data, only=key)[0]


def barn_worlds(path: str, limit: Optional[int] = None,
                only: Optional[int] = None) -> List[World]:
    """Load the BARN worlds as land worlds (cylinders r = 0.075, the challenge's start/goal)."""
    d = np.load(path)
    ids = d['world_ids'][:limit] if limit else d['world_ids']
    if only is not None:
        ids = [only]
    start = d['start']
    goal = d['goal']
    tol = float(d['goal_tolerance'])
    r = float(d['cylinder_radius'])
    out = []
    for i in ids:
        name = f'barn_{int(i):03d}'
        try:
            out.append(barn_land_world(name, start, goal, tol, d[f'obstacles_{int(i):03d}'], r))
        except WorldError:
            continue            # a start or goal the fish (r = 0.3) cannot stand on
    return out
