"""Free-space clearing: beams that see through a remembered point make the memory forget it."""

from amphibious_planner.core.config import medium_limits, planner_config
from amphibious_planner.core.free_space import scan_free_ends, seen_through
from amphibious_planner.core.hybrid import HybridPlanner
from amphibious_planner.sim.world import parse_world
import numpy as np
import pytest


def fan(ranges, angles, origin=np.zeros(3)):
    """Beam ends of a planar fan from ``origin`` (z of the origin)."""
    r = np.asarray(ranges, float)
    a = np.asarray(angles, float)
    return origin + np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(a)], axis=1)


ANGLES = np.radians(np.linspace(-135.0, 135.0, 720))


def test_a_point_a_beam_passes_is_seen_through_one_it_returns_from_or_hides_is_not():
    ranges = np.full(720, 6.0)
    ahead = np.argmin(np.abs(ANGLES))
    ranges[ahead - 3:ahead + 4] = 3.0                   # something 3 m straight ahead
    ends = fan(ranges, ANGLES)
    pts = np.array([[2.0, 0.0, 0.0],       # in front of that return: free
                    [3.02, 0.0, 0.0],      # at the return: the obstacle itself
                    [4.0, 0.0, 0.0],       # behind it: hidden, says nothing
                    [0.0, 2.0, 0.0],       # to the left, the beam returns at 6 m: free
                    [-2.0, 0.0, 0.0],      # behind the sensor (outside 270 deg): unseen
                    [0.0, 7.0, 0.0]])      # beyond every beam's end
    got = seen_through(pts, np.zeros(3), ends, cell=0.05, margin=0.15)
    assert got.tolist() == [True, False, False, True, False, False]


def test_a_beam_with_no_return_sees_free_space_to_its_range():
    ranges = np.full(720, np.inf)
    ranges[:10] = np.nan                                # nothing known there
    ends = scan_free_ends(ranges, ANGLES[0], ANGLES[1] - ANGLES[0], 10.0)
    assert len(ends) == 710
    np.testing.assert_allclose(np.linalg.norm(ends, axis=1), 10.0)
    pts = np.array([[5.0, 0.0, 0.0], [12.0, 0.0, 0.0]])
    assert seen_through(pts, np.zeros(3), ends, 0.05, 0.15).tolist() == [True, False]


def test_on_land_a_tilted_scan_clears_only_where_it_runs_through_the_slab():
    # the scan pitched up 10 deg (on a slope) leaves a 0.5 m slab around the robot's
    # height after 0.5 / tan(10 deg) = 2.8 m: beyond that it passes over what is there
    ranges = np.full(720, 8.0)
    a = ANGLES
    pitch = np.radians(10.0)
    ends = np.stack([8.0 * np.cos(pitch) * np.cos(a), 8.0 * np.cos(pitch) * np.sin(a),
                     8.0 * np.sin(pitch) * np.ones_like(a)], axis=1)
    flat = np.array([[2.0, 0.0], [4.0, 0.0]])
    got = seen_through(flat, np.zeros(3), ends, 0.05, 0.15, band=0.5, height=0.0)
    assert got.tolist() == [True, False]
    # level, both
    level = fan(ranges, a)
    assert seen_through(flat, np.zeros(3), level, 0.05, 0.15, band=0.5, height=0.0).all()


def test_a_sonar_grid_clears_between_its_beams_but_not_what_it_returns_from():
    az = np.radians(np.linspace(-60.0, 60.0, 128))
    el = np.radians(np.linspace(-15.0, 15.0, 16))
    a, e = np.meshgrid(az, el, indexing='ij')
    d = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], -1).reshape(-1, 3)
    ends = 7.0 * d
    # points between beam rows (1 deg off any elevation row) at 4 m: seen through
    between = 4.0 * np.array([[np.cos(np.radians(1.0)), 0.0, np.sin(np.radians(1.0))],
                              [np.cos(np.radians(30.0)), np.sin(np.radians(30.0)), 0.0]])
    assert seen_through(between, np.zeros(3), ends, 0.05, 0.15).all()
    # above the fan (20 deg up) nothing was seen
    above = 4.0 * np.array([[np.cos(np.radians(20.0)), 0.0, np.sin(np.radians(20.0))]])
    assert not seen_through(above, np.zeros(3), ends, 0.05, 0.15).any()


@pytest.fixture
def moving_away():
    # a post 2 m ahead that leaves to the side at 1.5 m/s; a fence of posts at 5 m behind it
    fence = ', '.join(f'[5.0, {y:.2f}, 0.0]' for y in np.arange(-2.0, 2.01, 0.1))
    return parse_world(f"""
name: leaves
start: {{position: [0.0, 0.0, 0.0], yaw: 0.0}}
goal:  {{position: [8.0, 0.0, 0.0]}}
bounds: {{min: [-3, -5, -1], max: [9, 5, 1]}}
obstacles:
  - {{type: cylinder, center: [2.0, 0.0], radius: 0.25,
     motion: {{waypoints: [[2.0, 3.5]], speed: 1.5, loop: false}}}}
  - {{type: points, points: [{fence}]}}
""", source='leaves.yaml')


def remembered_near(planner, xy, radius):
    pts = planner.memory.points
    return int(np.sum(np.linalg.norm(pts[:, :2] - np.asarray(xy)[None, :], axis=1) <= radius))


@pytest.mark.parametrize('clearing', [True, False])
def test_an_obstacle_that_moves_away_leaves_no_wall_one_out_of_view_is_kept(
        params, moving_away, clearing):
    from amphibious_planner.sim.profiles import RobotRig
    cfg = planner_config(dict(params['planner'], **{'guide.clear_free_space': clearing}))
    limits = medium_limits(params['dynamics'])['land']
    rig = RobotRig(moving_away, seed=0)
    planner = HybridPlanner(cfg)
    planner.set_goal(moving_away.goal)
    cloud = rig.observe(planner, 'land', 0.0)
    planner.plan(rig.state(), cloud, 'land', limits, 0.0)       # the wavefront remembers
    assert remembered_near(planner, (1.8, 0.0), 0.3) > 0
    fence = remembered_near(planner, (5.0, -1.5), 0.4)
    # something seen earlier behind the robot, now outside the lidar's 270 degrees
    behind = np.array([[-1.5, y, 0.0] for y in np.linspace(-0.2, 0.2, 5)])
    planner.memory.update(np.vstack([planner.memory.points, behind[:, :2]]), 0.0,
                          np.zeros(2), cfg.voxel_size, cfg.guide.memory_s, cfg.guide.radius)
    kept = remembered_near(planner, (-1.5, 0.0), 0.3)
    assert kept == 5
    for _ in range(30):                                 # 3 s: the post is gone
        rig.advance(np.zeros(3), 0.1)
    rig.observe(planner, 'land', 3.0)                   # one scan sees through where it was
    where_it_was = remembered_near(planner, (1.8, 0.0), 0.3)
    assert remembered_near(planner, (-1.5, 0.0), 0.3) == kept
    assert fence > 0 and remembered_near(planner, (5.0, -1.5), 0.4) == fence   # seen again
    if clearing:
        assert where_it_was == 0 and planner.cleared_cells > 0
    else:
        assert where_it_was > 0 and planner.cleared_cells == 0


def test_beams_without_a_return_clear_only_when_asked_and_only_on_land(params):
    lidar = np.array([0.0, 0.0, 0.3])
    no_returns = fan(np.full(720, 10.0), ANGLES, lidar)     # every beam: +inf, to 10 m
    for flag in (False, True):
        cfg = planner_config(dict(params['planner'], **{'guide.clear_with_no_return': flag}))
        p = HybridPlanner(cfg)
        p.memory.update(np.array([[2.0, 0.0], [2.0, 0.05]]), 0.0, np.zeros(2),
                        cfg.voxel_size, cfg.guide.memory_s, cfg.guide.radius)
        assert p.clear_seen_through(np.zeros((0, 3)), lidar, np.zeros(3), 'water',
                                    no_returns) == 0
        cleared = p.clear_seen_through(np.zeros((0, 3)), lidar, np.zeros(3), 'land',
                                       no_returns)
        assert cleared == (2 if flag else 0) and len(p.memory) == (0 if flag else 2)
