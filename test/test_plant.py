"""The MuJoCo plant: contacts, buoyancy, current, fin bounds, the world compiled to MJCF."""

import math

from amphibious_planner.sim.kinematic import KinematicPlant
from amphibious_planner.sim.mjcf import FishBody, MjcfError, world_to_mjcf
from amphibious_planner.sim.mujoco_plant import FinDrive, MujocoPlant
from amphibious_planner.sim.world import load_world, parse_world
from conftest import world_file
import numpy as np
import pytest
import yaml


def water_world(current=(0.0, 0.0, 0.0), z=-2.0, depth=10.0, obstacles=()):
    return parse_world(yaml.safe_dump({
        'start': {'position': [0.0, 0.0, z]}, 'goal': {'position': [5.0, 0.0, z]},
        'obstacles': list(obstacles),
        'water': {'polygon': [[-30, -30], [30, -30], [30, 30], [-30, 30]], 'depth': depth,
                  'current': [float(c) for c in current]}}))


def land_world(obstacles=()):
    return parse_world(yaml.safe_dump({
        'start': {'position': [0.0, 0.0, 0.0]}, 'goal': {'position': [8.0, 0.0, 0.0]},
        'obstacles': list(obstacles)}))


def drive(plant, command, seconds, dt=0.1):
    truth = plant.truth()
    for _ in range(int(round(seconds / dt))):
        truth = plant.step(np.asarray(command, float), dt)
    return truth


def test_terrain_of_the_mjcf_follows_the_world_bottom():
    import mujoco
    world = load_world(world_file('amphibious_demo'))
    plant = MujocoPlant(world)
    xs, ys = np.meshgrid(np.linspace(-2, 20, 23), np.linspace(-9, 9, 10))
    groups = np.array([0, 0, 1, 0, 0, 0], dtype=np.uint8)       # terrain only
    for x, y in zip(xs.ravel(), ys.ravel()):
        geom = np.zeros(1, dtype=np.int32)
        d = mujoco.mj_ray(plant.model, plant.data, np.array([x, y, 5.0]),
                          np.array([0.0, 0.0, -1.0]), groups, 1, -1, geom)
        assert 5.0 - d == pytest.approx(world.ground_z(np.array([[x, y]]))[0], abs=1e-6)


def test_a_drive_into_a_cylinder_touches_it_and_one_5_cm_beside_does_not():
    half_width = FishBody().half_width
    for offset, touches in ((0.0, True), (0.2 + half_width + 0.05, False)):
        plant = MujocoPlant(land_world([{'type': 'cylinder', 'center': [1.5, offset],
                                         'radius': 0.2}]))
        truth = drive(plant, [0.13, 0.0, 0.0], 25.0)
        assert truth.position[0] > 1.4 or touches
        assert (truth.contacts > 0) is touches
        if touches:
            assert 0.0 < truth.max_penetration_m < 0.02


def test_idle_fish_sinks_at_the_documented_rate_in_still_water():
    plant = MujocoPlant(water_world())
    truth = drive(plant, [0.0, 0.0, 0.0], 30.0)
    documented = plant.body.sink_rate()
    assert -truth.velocity[2] == pytest.approx(documented, rel=0.2)
    assert np.abs(truth.velocity[:2]).max() < 1e-3
    assert truth.contacts == 0


def test_idle_fish_drifts_with_the_current_at_its_speed():
    current = np.array([0.05, 0.02, 0.0])
    plant = MujocoPlant(water_world(current))
    truth = drive(plant, [0.0, 0.0, 0.0], 60.0)
    assert truth.position[2] > plant.world.ground_z(truth.position[None])[0] + 0.2, \
        'the fish reached the bottom, where friction holds it'
    assert np.linalg.norm(truth.velocity[:2] - current[:2]) <= 0.1 * np.linalg.norm(current)


@pytest.mark.parametrize('medium, speed, rate', [('land', 0.13, 0.12), ('water', 0.23, 0.31)])
def test_the_fins_reach_table_1_speeds(medium, speed, rate):
    plant = MujocoPlant(land_world() if medium == 'land' else water_world())
    truth = drive(plant, [speed, 0.0, 1e-3 if medium == 'water' else 0.0], 10.0)
    assert truth.body_velocity[0] == pytest.approx(speed, abs=0.005)
    truth = drive(plant, [0.0, rate, 1e-3 if medium == 'water' else 0.0], 10.0)
    assert truth.yaw_rate == pytest.approx(rate, abs=0.005)
    assert truth.contacts == 0


def test_physics_not_the_planner_limits_bounds_the_speed():
    # asked for more than the fins give, the fish goes as fast as physics lets it
    plant = MujocoPlant(land_world())
    truth = drive(plant, [1.0, 0.0, 0.0], 10.0)
    assert 0.13 < truth.body_velocity[0] <= FinDrive().wave_speed
    plant = MujocoPlant(water_world())
    truth = drive(plant, [1.0, 0.0, 1e-3], 20.0)
    assert 0.23 < truth.body_velocity[0] < 0.35


def test_a_crawling_fish_walks_down_the_shore_into_the_water():
    world = parse_world(yaml.safe_dump({
        'start': {'position': [0.0, 0.0, 0.0]}, 'goal': {'position': [10.0, 0.0, -1.5]},
        'water': {'polygon': [[3, -20], [40, -20], [40, 20], [3, 20]], 'depth': 3.0}}))
    plant = MujocoPlant(world)
    truth = drive(plant, [0.13, 0.0, 0.0], 40.0)
    assert truth.medium == 'water' and truth.position[0] > 4.0
    assert truth.position[2] < -0.2           # deep enough for the pressure sensor
    assert truth.contacts == 0


def test_the_kinematic_plant_counts_disc_contacts():
    world = land_world([{'type': 'cylinder', 'center': [1.0, 0.0], 'radius': 0.2}])
    from amphibious_planner.core.config import medium_limits
    from amphibious_planner.core.parameters import DYNAMICS_SPECS, defaults
    plant = KinematicPlant(world, medium_limits(defaults(DYNAMICS_SPECS)))
    truth = drive(plant, [0.13, 0.0, 0.0], 10.0)
    assert truth.contacts == 1 and truth.max_penetration_m > 0.0


def test_worlds_the_mujoco_plant_cannot_build_are_one_line_errors():
    world = parse_world(yaml.safe_dump({
        'start': {'position': [0.0, 0.0, 0.0]}, 'goal': {'position': [4.5, 0.0, -0.5]},
        'water': {'polygon': [[3, -5], [10, -5], [6, 0], [10, 5], [3, 5]]}}))   # not convex
    with pytest.raises(MjcfError, match='convex'):
        MujocoPlant(world)
    assert 'convex' in str(pytest.raises(MjcfError, world_to_mjcf, world, FishBody(), 0.01)
                           .value)


def test_body_constants_are_consistent():
    b = FishBody()
    assert b.mass == 10.0
    assert b.volume * 1000.0 == pytest.approx(b.mass - b.excess_mass)
    assert 4.0 / 3.0 * math.pi * b.half_length * b.half_width * b.half_height == \
        pytest.approx(b.volume)


def test_the_plants_true_medium_is_the_worlds():
    world = load_world(world_file('amphibious_demo'))
    plant = MujocoPlant(world)
    rng = np.random.default_rng(3)
    pts = rng.uniform(world.bounds[0], world.bounds[1], (4000, 3))
    pts[:200, 2] = world.water.surface_z          # on the surface: land, as the world says
    assert [plant._medium(p) for p in pts] == list(world.medium_at(pts))
