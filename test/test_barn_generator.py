"""The project's BARN generator: the cellular automaton, the reachability check, the layout."""

from amphibious_planner.sim.world import World
from amphibious_planner.tools import barn_generator as bg
from amphibious_planner.tools.bench_worlds import barn_keys, barn_world, find_barn_data
import numpy as np
import pytest


def test_smoothing_fills_a_cell_with_five_filled_neighbours_and_clears_one_with_three():
    rng = np.random.default_rng(0)
    grid = bg.cellular_grid(rng, 0.0, 0)
    assert grid[0].all() and grid[-1].all() and not grid[1:-1].any()
    # a plus sign of five cells: its centre has 4 filled neighbours (kept), each arm 3
    # (cleared); the cells between two arms have 3 (stay free)
    g = np.zeros((30, 30), dtype=bool)
    g[0, :] = g[-1, :] = True
    g[10, 9:12] = True
    g[9:12, 10] = True
    one = _smooth_once(g)
    assert one[10, 10] and not one[10, 9] and not one[9, 10] and not one[9, 9]
    # a free cell with five filled neighbours is filled
    h = np.zeros((30, 30), dtype=bool)
    h[0, :] = h[-1, :] = True
    h[14, 14:17] = True
    h[15, 14] = h[15, 16] = True
    assert _smooth_once(h)[15, 15]


def _smooth_once(grid):
    # cellular_grid's pass on a given grid: fill 0 keeps it, then one smoothing pass
    class Fixed:
        def random(self, shape):
            return np.where(grid, -1.0, 2.0)
    return bg.cellular_grid(Fixed(), 0.5, 1)


def test_the_reachability_check_needs_two_free_cells_either_side():
    g = np.zeros((30, 30), dtype=bool)
    g[0, :] = g[-1, :] = True
    g[:, 15] = True
    g[12:18, 15] = False            # a 6-cell gap: a path of cells 2 clear of both sides
    path = bg.reachable_path(g)
    assert path is not None and path[0][1] == 0 and path[-1][1] == 29
    assert all(14 <= r <= 15 for r, c in path if c == 15)
    g[12:18, 15] = True
    g[13:17, 15] = False            # 4 cells: no cell is 2 clear of both gap ends
    assert bg.reachable_path(g) is None


def test_generated_worlds_are_seeded_reachable_and_in_the_challenges_layout():
    a = bg.generated_barn_worlds(6)
    b = bg.generated_barn_worlds(6)
    assert [w.name for w in a] == [f'barn_gen_{i:03d}' for i in range(6)]
    for x, y in zip(a, b):
        assert isinstance(x, World) and np.array_equal(x.cylinders, y.cylinders)
    assert not np.array_equal(a[0].cylinders, a[1].cylinders)
    assert not np.array_equal(a[0].cylinders, bg.generated_barn_world(0, seed=1).cylinders)
    for w in a:
        c = w.cylinders
        assert np.allclose(c[:, 2], bg.CYLINDER_RADIUS)
        assert np.allclose(w.start[:2], (-2.25, 3.0)) and np.allclose(w.goal[:2], (-2.25, 13.0))
        assert c[:, 0].min() == pytest.approx(-4.425) and c[:, 0].max() == pytest.approx(-0.075)
        # the corridor's back wall, the side walls, an open far end past the field
        assert np.sum(np.isclose(c[:, 1], 0.075)) == 30
        assert c[:, 1].max() < 9.6
        field = c[c[:, 1] > 5.1]
        inner = (field[:, 0] > -4.4) & (field[:, 0] < -0.1)
        assert inner.sum() > 10


def test_the_generated_set_is_as_dense_as_the_published_one():
    fills = []
    for i in range(40):
        rng = np.random.default_rng([0, i])
        while True:
            g = bg.cellular_grid(rng, float(rng.uniform(*bg.FILL_RANGE)),
                                 int(rng.integers(bg.SMOOTH_RANGE[0], bg.SMOOTH_RANGE[1] + 1)))
            if bg.reachable_path(g) is not None:
                break
        fills.append(g.mean())
    # the published 250: 9 % to 37 % of the grid filled, walls included, median 19 %
    assert 0.14 <= float(np.median(fills)) <= 0.26
    assert min(fills) >= 0.07 and max(fills) <= 0.5


def test_without_data_the_bench_uses_the_generated_worlds(monkeypatch, tmp_path):
    monkeypatch.setenv('AMPHIBIOUS_BARN', 'generated')
    assert find_barn_data() is None
    assert barn_keys(None, 3) == [0, 1, 2]
    assert barn_world(None, 2).name == 'barn_gen_002'
    monkeypatch.setenv('AMPHIBIOUS_BARN', str(tmp_path / 'missing.npz'))
    with pytest.raises(FileNotFoundError, match='missing.npz'):
        find_barn_data()
