"""Obstacle sets: density-independent repulsion, grouping, voxel reduction, cropping."""

from amphibious_planner.core.obstacles import (_group_sparse, group_obstacles, ObstacleSet,
                                               voxel_reduce)
from amphibious_planner.core.potentials import repulsive_force
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest


def wall(spacing, length=4.0, x=1.0, z=0.0):
    y = np.arange(-length / 2, length / 2 + 1e-9, spacing)
    return np.stack([np.full_like(y, x), y, np.full_like(y, z)], axis=1)


def surface_wall(spacing, x=1.0):
    y, z = np.meshgrid(np.arange(-1.5, 1.5 + 1e-9, spacing), np.arange(-1, 1 + 1e-9, spacing))
    return np.stack([np.full(y.size, x), y.ravel(), z.ravel()], axis=1)


@given(st.floats(-0.8, 0.45), st.floats(-1.0, 1.0), st.floats(-0.5, 0.5), st.booleans())
@settings(max_examples=300, deadline=None)
def test_repulsion_does_not_change_with_10x_sampling_density(x, y, z, surface):
    q = np.array([x, y, z if surface else 0.0])
    make = surface_wall if surface else wall
    forces = []
    for spacing in (0.01, 0.1):
        obs = ObstacleSet(make(spacing), voxel_size=0.05, merge_distance=0.15)
        near = obs.nearest_per_obstacle(q, 1.3)
        assert len(near) == (1 if 1.0 - x < 1.29 else len(near))   # one wall, one obstacle
        assert len(near) <= 1
        forces.append(repulsive_force(q, near, 5.0, 1.0, 0.3))
    f1, f10 = forces
    # 5 % of the push, plus 0.05 N for the influence edge (rho -> rho0), where the force
    # itself goes to zero and a millimetre of distance is a large relative change.
    assert np.linalg.norm(f1 - f10) <= 0.05 * np.linalg.norm(f1) + 0.05


def test_summing_raw_points_would_scale_with_density():
    # The property above is not vacuous: the naive sum over points grows ~10x.
    q = np.array([0.2, 0.0, 0.0])
    dense = repulsive_force(q, wall(0.01), 5.0, 1.0, 0.3)
    sparse = repulsive_force(q, wall(0.1), 5.0, 1.0, 0.3)
    assert np.linalg.norm(dense) > 8 * np.linalg.norm(sparse)


def test_separate_obstacles_stay_separate_and_touching_cells_merge():
    a = wall(0.05, length=1.0, x=1.0)
    b = wall(0.05, length=1.0, x=2.0)                  # 1 m apart: two obstacles
    labels = group_obstacles(np.vstack([a, b]), 0.15)
    assert len(set(labels[:len(a)])) == 1 and len(set(labels[len(a):])) == 1
    assert labels[0] != labels[-1]
    c = wall(0.05, length=1.0, x=1.1)                  # 10 cm from a: one obstacle
    assert len(set(group_obstacles(np.vstack([a, c]), 0.15))) == 1


def test_voxel_reduce_keeps_one_point_per_voxel_at_the_mean():
    pts = np.array([[0.01, 0.01, 0.0], [0.03, 0.03, 0.0], [0.21, 0.0, 0.0]])
    red = voxel_reduce(pts, 0.05)
    assert len(red) == 2
    assert np.any(np.all(np.isclose(red, [0.02, 0.02, 0.0]), axis=1))
    assert np.any(np.all(np.isclose(red, [0.21, 0.0, 0.0]), axis=1))


def test_crop_and_nonfinite_points():
    pts = np.vstack([wall(0.05), [[np.nan, 0, 0], [np.inf, 1, 1], [50.0, 0.0, 0.0]]])
    obs = ObstacleSet(pts, 0.05, 0.15, center=np.zeros(3), crop_radius=3.0)
    assert np.all(np.isfinite(obs.points)) and np.all(np.linalg.norm(obs.points, axis=1) <= 3)
    assert len(ObstacleSet(pts, 0.05, 0.15)) == len(ObstacleSet(pts[:-3], 0.05, 0.15)) + 1
    land = ObstacleSet(np.array([[1.0, 0, 0.4], [1.0, 0, 0.9], [np.nan, 0, 0]]), 0.05, 0.15,
                       center=np.array([0, 0, 0.2]), crop_radius=2.0, plane_band=0.5)
    np.testing.assert_allclose(land.points, [[1.0, 0.0, 0.2]])   # band 0.5, on the plane
    empty = ObstacleSet(np.zeros((0, 3)))
    assert len(empty) == 0 and np.isinf(empty.distance(np.zeros((2, 3)))).all()
    assert empty.nearest_per_obstacle(np.zeros(3), 1.0).shape == (0, 3)


def test_nearest_per_obstacle_returns_each_obstacles_closest_point():
    a = wall(0.05, length=1.0, x=0.8)
    b = wall(0.05, length=1.0, x=-0.6)
    obs = ObstacleSet(np.vstack([a, b]), 0.05, 0.15)
    near = obs.nearest_per_obstacle(np.array([0.0, 0.1, 0.0]), 1.5)
    assert len(near) == 2
    assert sorted(np.round(np.abs(near[:, 0]), 2).tolist()) == [0.6, 0.8]


@pytest.mark.parametrize('seed', range(4))
def test_dense_and_sparse_grouping_give_the_same_obstacles(seed):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-4.0, 4.0, (12, 3))
    pts = np.concatenate([c + rng.normal(0.0, 0.25, (300, 3)) for c in centres])
    dense = group_obstacles(pts, 0.3)
    cells = np.floor(pts / 0.3).astype(np.int64)
    sparse = _group_sparse(cells)
    assert dense.min() == 0 and len(np.unique(dense)) == dense.max() + 1

    def partition(lab):
        return {tuple(np.flatnonzero(lab == v)) for v in np.unique(lab)}
    assert partition(dense) == partition(sparse)
    assert 1 < len(np.unique(dense)) < len(pts)     # neither all merged nor all apart
