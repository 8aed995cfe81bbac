"""
BARN-style worlds from the project's own implementation of the BARN generator.

Perille, Truong, Xiao and Stone, "Benchmarking Metric Ground Navigation" (SSRR 2020)
build each BARN world from a 30 x 30 occupancy grid of 0.15 m cells:

1. random fill: every interior cell is an obstacle with probability ``fill``; the two side
   rows (the field's walls) are always filled;
2. smoothing by a cellular automaton, ``smooth`` times: a cell with more than four of its
   eight neighbours filled becomes filled, with fewer than four becomes free (outside the
   grid counts as filled on the walls' sides and free at the open ends);
3. the reachability check: the free cells at least ``CLEARANCE_CELLS`` cells from every
   obstacle cell must connect the field's entry (the column next to the start corridor) to
   its far end; a grid that fails is drawn again;
4. the grid becomes cylinders (r = 0.075 m) at the centres of the cells on each obstacle's
   outline (a robot never sees the hollow inside), with the walled start corridor in front
   and the open far end behind, and the challenge's start and goal.

The layout is the BARN challenge's (Perille et al. 2020, as its dataset documents it): field x in
[-4.5, 0], y in [5.1, 9.6]; corridor walls from y = 0 to the field, its back wall at
y = 0.075; start (-2.25, 3.0) facing +y, goal (-2.25, 13.0) with a 1 m tolerance.  The
fill range and smoothing counts are chosen so that the generated set's obstacle share
spans the published set's (about 9 % to 37 % of the grid with the walls, median 19 %).
Worlds are seeded: ``generated_barn_worlds(n, seed)`` is the same list on every machine.
"""

from collections import deque
from typing import List, Optional, Tuple

import numpy as np
from scipy.ndimage import binary_dilation, convolve

from ..sim.world import World, world_from_document, WorldError

CELLS = 30
RESOLUTION = 0.15
ORIGIN = (-4.425, 5.175)            # centre of cell (0, 0): row -> x, column -> y
CORRIDOR_CELLS = 34                 # corridor rows from the back wall up to the field
CYLINDER_RADIUS = 0.075
CLEARANCE_CELLS = 2                 # the reachability check's inflation, cells
START = (-2.25, 3.0, 1.5707963267948966)
GOAL = (-2.25, 13.0)
GOAL_TOLERANCE = 1.0
FILL_RANGE = (0.35, 0.60)
SMOOTH_RANGE = (1, 4)
ROBOT_RADIUS = 0.3
#: Every BARN world's bounds: the corridor, the field and the space to the goal, m.
BOUNDS = ((-6.0, -1.0, -0.5), (1.5, 15.5, 0.5))
_EIGHT = np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]])


def cellular_grid(rng: np.random.Generator, fill: float, smooth: int) -> np.ndarray:
    """Random fill and ``smooth`` cellular-automaton passes: (30, 30) bool, True = obstacle."""
    grid = rng.random((CELLS, CELLS)) < fill
    grid[0, :] = grid[-1, :] = True
    for _ in range(smooth):
        # outside the grid: filled beyond the side walls, free beyond the open ends
        padded = np.pad(grid, 1, constant_values=False)
        padded[0, :] = padded[-1, :] = True
        count = convolve(padded.astype(np.int8), _EIGHT, mode='constant')[1:-1, 1:-1]
        grid = np.where(count > 4, True, np.where(count < 4, False, grid))
        grid[0, :] = grid[-1, :] = True
    return grid


def reachable_path(grid: np.ndarray) -> Optional[List[Tuple[int, int]]]:
    """
    Breadth-first path through the cells clear of every obstacle by CLEARANCE_CELLS.

    :return: the cells (row, column) from the entry column to the far column, or None.
    """
    disc = np.ones((2 * CLEARANCE_CELLS + 1,) * 2, dtype=bool)
    free = ~binary_dilation(grid, structure=disc)
    parent = {}
    queue = deque()
    for r in np.nonzero(free[:, 0])[0]:
        parent[(int(r), 0)] = None
        queue.append((int(r), 0))
    while queue:
        cell = queue.popleft()
        if cell[1] == CELLS - 1:
            path = []
            while cell is not None:
                path.append(cell)
                cell = parent[cell]
            return path[::-1]
        r, c = cell
        for nr, nc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if 0 <= nr < CELLS and 0 <= nc < CELLS and free[nr, nc] and (nr, nc) not in parent:
                parent[(nr, nc)] = cell
                queue.append((nr, nc))
    return None


def outline(grid: np.ndarray) -> np.ndarray:
    """Cells of ``grid`` with a free 4-neighbour (or on the grid's edge): (30, 30) bool."""
    inner = np.pad(grid, 1, constant_values=False)
    interior = inner[:-2, 1:-1] & inner[2:, 1:-1] & inner[1:-1, :-2] & inner[1:-1, 2:]
    return grid & ~interior


def _centres(cells: np.ndarray, y0: float) -> List[Tuple[float, float]]:
    rows, cols = np.nonzero(cells)
    return [(ORIGIN[0] + RESOLUTION * r, y0 + RESOLUTION * c) for r, c in zip(rows, cols)]


def world_from_grid(grid: np.ndarray, name: str) -> World:
    """Turn a field grid into the challenge's world (corridor, field, start and goal)."""
    corridor = np.zeros((CELLS, CORRIDOR_CELLS), dtype=bool)
    corridor[0, :] = corridor[-1, :] = True
    corridor[:, 0] = True
    y_corridor = ORIGIN[1] - RESOLUTION * CORRIDOR_CELLS
    points = _centres(corridor, y_corridor) + _centres(outline(grid), ORIGIN[1])
    return barn_land_world(name, START, GOAL, GOAL_TOLERANCE,
                           [(round(float(x), 4), round(float(y), 4)) for x, y in points],
                           CYLINDER_RADIUS)


def barn_land_world(name: str, start, goal, tolerance: float, centres,
                    radius: float) -> World:
    """
    Return a BARN world as a land world: posts of ``radius`` at ``centres`` (x, y).

    :param start: (x, y, yaw); ``goal`` (x, y) with ``tolerance``, m.
    :raises WorldError: the fish (r = ``ROBOT_RADIUS``) cannot stand at the start or goal.
    """
    doc = {'name': name,
           'start': {'position': [float(start[0]), float(start[1]), 0.0],
                     'yaw': float(start[2])},
           'goal': {'position': [float(goal[0]), float(goal[1]), 0.0],
                    'tolerance': float(tolerance)},
           'robot': {'radius': ROBOT_RADIUS},
           'obstacles': [{'type': 'cylinder', 'center': [float(x), float(y)],
                          'radius': float(radius)} for x, y in centres],
           'bounds': {'min': list(BOUNDS[0]), 'max': list(BOUNDS[1])}}
    return world_from_document(doc, source=name)


def generated_barn_world(index: int, seed: int = 0) -> World:
    """
    Return the ``index``-th generated world of the set ``seed``, named ``barn_gen_<index>``.

    Grids are drawn (fill, smoothing, cells) from a generator seeded by (seed, index) until
    one passes the reachability check and its world loads.
    """
    rng = np.random.default_rng([seed, index])
    for _ in range(1000):
        fill = float(rng.uniform(*FILL_RANGE))
        smooth = int(rng.integers(SMOOTH_RANGE[0], SMOOTH_RANGE[1] + 1))
        grid = cellular_grid(rng, fill, smooth)
        if reachable_path(grid) is None:
            continue
        try:
            return world_from_grid(grid, f'barn_gen_{index:03d}')
        except WorldError:
            continue
    raise RuntimeError(f'no reachable BARN grid in 1000 draws (index {index}, seed {seed})')


def generated_barn_worlds(count: int, seed: int = 0) -> List[World]:
    """Return the first ``count`` generated worlds of the set ``seed``."""
    return [generated_barn_world(i, seed) for i in range(count)]


__all__ = ['cellular_grid', 'generated_barn_world', 'generated_barn_worlds', 'outline',
           'reachable_path', 'world_from_grid']
