"""The azimuth-culled caster gives ``mj_multiRay``'s ranges, ray by ray."""

import math

from amphibious_planner.sim import sensors
from amphibious_planner.sim.mjcf import GROUP_OBSTACLE, GROUP_TERRAIN
from amphibious_planner.sim.mujoco_plant import MujocoPlant
from amphibious_planner.sim.ray_casting import StaticScene
from amphibious_planner.sim.sensors import Lidar, LidarSpec
from amphibious_planner.sim.world import parse_world
from amphibious_planner.tools.barn_generator import generated_barn_world
from amphibious_planner.tools.bench_worlds import generate
import mujoco
import numpy as np
import pytest
import yaml

GROUPS = (GROUP_OBSTACLE, GROUP_TERRAIN)


def mj_ranges(plant, origin, dirs, cutoff):
    groups = np.zeros(6, dtype=np.uint8)
    groups[list(GROUPS)] = 1
    geom = np.zeros(len(dirs), dtype=np.int32)
    dist = np.zeros(len(dirs))
    mujoco.mj_multiRay(plant.model, plant.data, origin, np.ascontiguousarray(dirs).ravel(),
                       groups, 1, plant.fish, geom, dist, None, len(dirs), cutoff)
    return dist


def rays(rng, n, vertical_share=0.2):
    d = rng.normal(size=(n, 3))
    d[:, 2] *= vertical_share
    d[:8] = [[0, 0, 1], [0, 0, -1], [-1, 1e-17, 0], [-1, -1e-17, 0],    # straight up and
             [-1, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0]]               # down, across +-pi
    return d / np.linalg.norm(d, axis=1)[:, None]


def origins(world, rng, n):
    lo, hi = world.bounds
    out = lo + rng.random((n, 3)) * (hi - lo)
    z_lo = -world.water.depth - 0.5 if world.water is not None else 0.0
    out[:, 2] = rng.uniform(z_lo, 0.8, n)           # some below the bottom: inside a box
    return out


WORLDS = {
    'barn': lambda: generated_barn_world(3, 0),
    'underwater_forest': lambda: generate('underwater_forest', 1),
    'shore_crossing': lambda: generate('shore_crossing', 2),
    'cluttered_forest': lambda: generate('cluttered_forest', 3),
}


@pytest.mark.parametrize('name', sorted(WORLDS))
def test_every_range_equals_mj_multiray(name):
    world = WORLDS[name]()
    plant = MujocoPlant(world)
    scene = StaticScene(plant.model, plant.data, GROUPS, plant.fish)
    rng = np.random.default_rng(7)
    compared = hits = 0
    for origin in origins(world, rng, 25):
        dirs = rays(rng, 1500)
        for cutoff in (8.0, 50.0):
            expected = mj_ranges(plant, origin, dirs, cutoff)
            got = scene.cast(origin, dirs, cutoff)
            within = ((expected >= 0.0) & (expected < cutoff)) | ((got >= 0.0) & (got < cutoff))
            np.testing.assert_allclose(got[within], expected[within], atol=1e-9, rtol=0.0)
            compared += len(dirs)
            hits += int(within.sum())
    assert hits > 0.3 * compared / 2         # most rays hit something: the test compares


def test_a_ray_from_inside_a_post_and_from_above_it():
    world = parse_world(yaml.safe_dump({
        'start': {'position': [0.0, 0.0, 0.0]}, 'goal': {'position': [8.0, 0.0, 0.0]},
        'obstacles': [{'type': 'sphere', 'center': [2.0, 0.0, 0.5], 'radius': 0.5}]}))
    plant = MujocoPlant(world)
    scene = StaticScene(plant.model, plant.data, GROUPS, plant.fish)
    down = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, -1.0] / np.sqrt(2.0)])
    # straight down from above the sphere: its top, 1 m below; slanting, the ground
    np.testing.assert_allclose(scene.cast([2.0, 0.0, 2.0], down), [1.0, 2.0 * math.sqrt(2)])
    # from the sphere's centre: its surface, whichever way
    np.testing.assert_allclose(scene.cast([2.0, 0.0, 0.5], [[1.0, 0.0, 0.0]]), [0.5])


def test_the_lidar_reads_the_same_through_either_caster(monkeypatch):
    world = generated_barn_world(5, 0)
    plant = MujocoPlant(world)
    spec = LidarSpec(noise_std=0.0)
    truth = plant.truth()
    monkeypatch.setattr(sensors, 'OWN_CASTER_PAIRS', 0)
    own = Lidar(plant, spec)
    monkeypatch.setattr(sensors, 'OWN_CASTER_PAIRS', math.inf)
    multi = Lidar(plant, spec)
    assert own._rays._scene is not None and multi._rays._scene is None
    a, b = own.scan(truth), multi.scan(truth)
    assert np.isfinite(a).sum() > 100
    np.testing.assert_allclose(a, b, atol=1e-9, rtol=0.0)


def test_a_scene_it_cannot_model_is_refused():
    world = generate('cluttered_forest', 0)
    plant = MujocoPlant(world)
    with pytest.raises(ValueError, match='moving body'):
        StaticScene(plant.model, plant.data, GROUPS + (0, 3), -1)
