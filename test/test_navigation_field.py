"""Wavefront guidance: paths through gaps, out of traps, memory, hysteresis, under water."""

from amphibious_planner.core.config import medium_limits, planner_config
from amphibious_planner.core.dynamic_window import RobotState
from amphibious_planner.core.hybrid import HybridPlanner
from amphibious_planner.core.navigation_field import (carrot, cell_means, grid_clearance,
                                                      GuideParams, NavigationField,
                                                      ObstacleMemory)
from amphibious_planner.sim.loop import simulate, SimulationSettings
from amphibious_planner.sim.perception import sample_cylinder, SimulatedSensor
from amphibious_planner.tools.bench_worlds import generate
import numpy as np
import pytest

R = 0.3
P = GuideParams()


def wall(a, b, step=0.05):
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = int(np.ceil(np.linalg.norm(b - a) / step)) + 1
    return np.linspace(a, b, n)


def test_free_space_path_is_straight_and_to_go_is_the_distance():
    path = NavigationField().path(np.zeros((0, 2)), np.zeros(2), np.array([2.0, 1.0]),
                                  R, 1.0, P)
    assert path is not None and not path.blocked_start
    assert path.length_to_go == pytest.approx(np.hypot(2.0, 1.0), rel=0.1)
    # the grid path runs diagonally first; the carrot cuts the corner onto the true bearing
    a = carrot(path, np.array([2.0, 1.0]), 1.0)
    assert np.linalg.norm(a) == pytest.approx(1.0, abs=1e-6)
    assert abs(np.arctan2(a[1], a[0]) - np.arctan2(1.0, 2.0)) < np.radians(3.0)


def test_target_beyond_the_grid_adds_the_straight_line_from_the_border():
    path = NavigationField().path(np.zeros((0, 2)), np.zeros(2), np.array([20.0, 0.0]),
                                  R, 1.0, P)
    assert np.max(np.abs(path.points[-1])) == pytest.approx(P.radius, abs=P.resolution)
    assert path.length_to_go == pytest.approx(20.0, rel=0.02)


def test_path_goes_through_a_gap_the_robot_fits_in():
    gap = 2 * R + 0.25                               # 0.125 m either side
    pts = np.vstack([wall([2.0, gap / 2], [2.0, 3.5]), wall([2.0, -gap / 2], [2.0, -3.5])])
    path = NavigationField().path(pts, np.array([0.0, 0.3]), np.array([4.0, 0.0]), R, 1.0, P)
    crossing = path.points[np.argmin(np.abs(path.points[:, 0] - 2.0))]
    assert abs(crossing[1]) < gap / 2 - R + 0.05
    assert path.length_to_go < 5.0


def test_path_leaves_a_u_trap_through_its_opening():
    # U open toward -x, robot inside, goal beyond the closed end
    pts = np.vstack([wall([2.0, -1.5], [2.0, 1.5]), wall([0.0, 1.5], [2.0, 1.5]),
                     wall([0.0, -1.5], [2.0, -1.5])])
    start, goal = np.array([1.2, 0.0]), np.array([3.8, 0.0])
    path = NavigationField().path(pts, start, goal, R, 1.0, P)
    assert path.points[:, 0].min() < 0.0              # it goes out of the open end first
    assert path.length_to_go > 2.0 * np.linalg.norm(goal - start)
    a = carrot(path, goal, 1.0)
    assert np.linalg.norm(a - start) == pytest.approx(1.0, abs=0.15)


def test_hysteresis_keeps_the_route_when_the_alternatives_are_equal():
    pts = wall([2.0, -1.0], [2.0, 1.0])              # symmetric wall across the way
    goal = np.array([4.0, 0.0])

    def side(path):
        return np.sign(path.points[np.argmin(np.abs(path.points[:, 0] - 2.0)), 1])
    # without history the nearer side wins
    assert side(NavigationField().path(pts, np.array([0.0, 0.2]), goal, R, 1.0, P)) == 1
    assert side(NavigationField().path(pts, np.array([0.0, -0.2]), goal, R, 1.0, P)) == -1
    # with history a small drift to the other side does not flip the route
    field = NavigationField()
    assert side(field.path(pts, np.array([0.0, 0.2]), goal, R, 1.0, P)) == 1
    assert side(field.path(pts, np.array([0.0, -0.2]), goal, R, 1.0, P)) == 1
    field.forget()
    assert side(field.path(pts, np.array([0.0, -0.2]), goal, R, 1.0, P)) == -1


def test_robot_inside_an_inflated_obstacle_still_gets_a_way_out():
    pts = wall([0.2, -1.0], [0.2, 1.0])
    path = NavigationField().path(pts, np.zeros(2), np.array([-3.0, 0.0]), R, 1.0, P)
    assert path.blocked_start
    assert path.points[-1][0] < -1.0


def test_memory_remembers_forgets_and_stays_bounded():
    mem = ObstacleMemory()
    a = mem.update(np.array([[1.0, 0.0]]), 0.0, np.zeros(2), 0.1, 10.0, 4.0)
    assert len(a) == 1 and mem.learned == 1
    b = mem.update(np.zeros((0, 2)), 5.0, np.zeros(2), 0.1, 10.0, 4.0)
    np.testing.assert_allclose(b, [[1.0, 0.0]])      # out of view, still remembered
    assert mem.learned == 0
    c = mem.update(np.zeros((0, 2)), 10.5, np.zeros(2), 0.1, 10.0, 4.0)
    assert len(c) == 0                               # older than memory_s
    mem.update(np.array([[1.0, 0.0], [-2.0, -3.0]]), 11.0, np.zeros(2), 0.1, 10.0, 4.0)
    d = mem.update(np.zeros((0, 2)), 11.5, np.array([20.0, 0.0]), 0.1, 10.0, 4.0)
    assert len(d) == 0                               # far behind the robot: dropped
    mem.update(np.array([[1.0, 0.0]]), 12.0, np.zeros(2), 0.1, 10.0, 4.0)
    e = mem.update(np.zeros((0, 2)), 3.0, np.zeros(2), 0.1, 10.0, 4.0)
    assert len(e) == 0                               # the clock went back: forget


def test_memory_cells_keep_negative_coordinates():
    mem = ObstacleMemory()
    pts = np.array([[-3.2, -0.7], [2.1, -4.4], [-0.05, 0.05]])
    out = mem.update(pts, 0.0, np.zeros(2), 0.1, 10.0, 8.0)
    for p in pts:                                    # one point per cell: kept as seen
        assert np.min(np.linalg.norm(out - p, axis=1)) <= 1e-9


def test_grid_clearance_is_the_best_quarter_cell_exactly_where_it_decides_touching():
    rng = np.random.default_rng(4)
    pts = rng.uniform(-3.0, 3.0, (300, 2))
    n, res, margin = 61, 0.1, 0.05
    origin = np.array([-3.0, -3.0])
    c = grid_clearance(pts, origin, n, res, R, margin)
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing='ij')
    centres = origin + res * np.stack([ii.ravel(), jj.ravel()], axis=1)
    quarters = centres[:, None, :] + res * np.array([[-.25, -.25], [-.25, .25], [.25, -.25],
                                                     [.25, .25]])[None]
    d = np.linalg.norm(quarters[:, :, None, :] - pts[None, None, :, :], axis=3).min(axis=2)
    best = (d.max(axis=1) - R).reshape(n, n)
    h = 0.5 * np.sqrt(2.0) * res
    assert np.all(np.abs(c - best) <= 1.5 * h + 1e-9)   # the grid value, everywhere
    assert (np.abs(best - margin) <= 0.02).sum() > 50  # many cells are close calls
    assert np.array_equal(c < margin, best < margin)   # all decided as the exact values
    exact = np.abs(c - best) <= 1e-9
    assert exact[np.abs(c - margin) <= h].all()     # close calls carry the exact value


@pytest.mark.parametrize('offset', [0.0, 0.02, 0.04, 0.05, 0.06, 0.08])
def test_path_takes_the_narrowest_barn_gap_wherever_the_grid_falls(offset):
    # BARN's narrowest gaps: 2 x 0.375 m between cylinder surfaces (r = 0.075), i.e. 7.5 cm
    # each side of a 0.3 m robot; the dynamic window's margin is 5 cm.  The cell edges
    # must not close it, for any position of the gap within a cell.
    y0 = 0.3 + offset
    half = 0.375 + 0.075
    xy = np.vstack([sample_cylinder(np.array([1.5 + offset, y0 + s * half]), 0.075, 0.0,
                                    0.0, 0.05)[:, :2] for s in (-1, 1)]
                   + [wall([1.5 + offset, y0 + s * (half + 0.15)],
                           [1.5 + offset, y0 + s * 3.5]) for s in (-1, 1)])
    pts = cell_means(xy, 0.05, np.zeros(2), 8.0)[1]     # what the planner plans over
    path = NavigationField().path(pts, np.array([0.0, y0]), np.array([4.0, y0]), R, 1.0,
                                  P, margin=0.05)
    assert path.length_to_go < 4.5                   # straight through, no detour
    assert path.clearance_at(path.points).min() >= 0.05


def test_cell_means_keep_where_the_points_are_within_a_cell():
    pts = np.array([[0.01, 0.01], [0.03, 0.04], [0.26, -0.11]])
    keys, means = cell_means(pts, 0.05, np.zeros(2), 1.0)
    assert len(keys) == 2
    np.testing.assert_allclose(sorted(means.tolist()), [[0.02, 0.025], [0.26, -0.11]])
    mem = ObstacleMemory()
    out = mem.update(pts, 0.0, np.zeros(2), 0.05, 10.0, 4.0)
    np.testing.assert_allclose(sorted(out.tolist()), [[0.02, 0.025], [0.26, -0.11]])
    out = mem.update(np.array([[0.04, 0.02]]), 1.0, np.zeros(2), 0.05, 10.0, 4.0)
    np.testing.assert_allclose(sorted(out.tolist()), [[0.04, 0.02], [0.26, -0.11]])
    assert mem.learned == 0                          # the same cell, seen again


def test_cell_means_in_3d_one_mean_per_voxel_and_keys_that_tell_them_apart():
    rng = np.random.default_rng(7)
    pts = rng.uniform(-1.0, 1.0, (2000, 3)) + np.array([-30.0, 12.0, -1.5])
    keys, means = cell_means(pts, 0.1, np.array([-30.0, 12.0, -1.5]), 2.0)
    cells = np.floor(pts / 0.1).astype(np.int64)
    uniq, inverse = np.unique(cells, axis=0, return_inverse=True)
    assert len(keys) == len(np.unique(keys)) == len(uniq)
    expect = np.stack([np.bincount(inverse.ravel(), weights=pts[:, a]) for a in range(3)],
                      axis=1) / np.bincount(inverse.ravel())[:, None]
    np.testing.assert_allclose(np.sort(means, axis=0), np.sort(expect, axis=0))
    # the same cell gets the same key whatever the crop centre
    k2, _ = cell_means(pts[:1], 0.1, np.array([-29.5, 12.4, -1.0]), 2.0)
    assert k2[0] in keys


def test_under_water_the_wavefront_sees_the_slice_at_the_robots_depth(params):
    # A sphere seen 1.5 m below the robot while it swims over it is remembered, but is no
    # obstacle at the robot's depth; once the robot is down there it is.
    cfg = planner_config(params['planner'])
    planner = HybridPlanner(cfg)
    ball = np.array([2.0, 0.0, -2.0])
    dirs = np.random.default_rng(1).normal(size=(400, 3))
    cloud = ball + 0.4 * dirs / np.linalg.norm(dirs, axis=1)[:, None]
    high = planner.guide.points(planner.config, cloud, np.array([0.0, 0.0, -0.5]), 0.0,
                                planar=False)
    assert len(high) == 0
    low = planner.guide.points(planner.config, np.zeros((0, 3)), np.array([0.0, 0.0, -2.0]),
                               1.0, planar=False)
    assert len(low) > 50                             # from memory, sliced at -2 +- 0.4
    assert np.linalg.norm(low - ball[:2], axis=1).max() <= 0.4 + 1e-9
    land = planner.guide.points(planner.config, cloud, np.array([0.0, 0.0, -2.0]), 2.0,
                                planar=True)
    assert len(land) > 0 and len(planner.memory.points[0]) == 2   # a new medium: 2-D


@pytest.mark.parametrize('slice_m,reaches', [(0.4, True), (0.0, False)])
def test_under_water_guidance_leaves_the_minimum_the_3d_force_circles_in(
        params, slice_m, reaches):
    # underwater_forest_3: among spheres at the fish's depth the bare 3-D force
    # (water_slice 0, the paper's planner) is held in a local minimum until the run is
    # stuck; the wavefront in the depth slice finds the way through.
    world = generate('underwater_forest', 3)
    planner = dict(params['planner'])
    planner['guide.water_slice'] = slice_m
    res = simulate(world, 'hybrid', planner, params['dynamics'], params['detector'],
                   SimulationSettings(max_time_s=200.0, stuck_time_s=60.0))
    assert (res.reached and not res.collided) == reaches, res.status
    assert res.min_clearance_m > 0.0


@pytest.mark.parametrize('family,seed', [('u_trap', 2), ('narrow_gap', 5),
                                         ('cluttered_forest', 3)])
def test_hybrid_with_guidance_crosses_trap_worlds(params, family, seed):
    world = generate(family, seed)
    res = simulate(world, 'hybrid', params['planner'], params['dynamics'],
                   params['detector'], SimulationSettings(max_time_s=250.0))
    assert res.reached and not res.collided, res.status
    assert res.min_clearance_m > 0.0


def test_periodic_replan_waits_for_finish_cycle_and_decides_the_same(params):
    # The node calls finish_cycle() once the command is out, so odometry -> cmd_vel never
    # waits for a periodic wavefront; simulate() does not call it and gets the same
    # replan at the start of the next plan().  The commands must be identical.
    world = generate('cluttered_forest', 3)
    cfg = planner_config(params['planner'])
    limits = medium_limits(params['dynamics'])['land']
    sensor = SimulatedSensor(world)
    planners = [HybridPlanner(cfg), HybridPlanner(cfg)]
    inside = {'plan': False, 'replans': 0}
    plan_path = planners[0].guide.field.path

    def counted(*a, **k):
        inside['replans'] += inside['plan']
        return plan_path(*a, **k)
    planners[0].guide.field.path = counted
    for p in planners:
        p.set_goal(world.goal)
    pos, yaw, v, w = world.start.astype(float), float(world.start_yaw), 0.0, 0.0
    periodic = 0
    for k in range(300):
        state = RobotState(pos.copy(), yaw, v, w)
        cloud = sensor.sense(pos)
        inside['plan'] = True
        a = planners[0].plan(state, cloud, 'land', limits, 0.1 * k)
        inside['plan'] = False
        periodic += planners[0].guide.pending is not None
        planners[0].finish_cycle()
        b = planners[1].plan(state, cloud, 'land', limits, 0.1 * k)
        np.testing.assert_array_equal(a.command, b.command)
        v, w = float(a.command[0]), float(a.command[1])
        yaw += w * 0.1
        pos = pos + v * 0.1 * np.array([np.cos(yaw), np.sin(yaw), 0.0])
    assert periodic >= 40                             # every 5th cycle, put off
    assert inside['replans'] < periodic / 2           # only the urgent ones in the cycle


def test_in_the_open_the_carrot_looks_ahead_not_at_the_next_cell():
    # 0.9 m from everything, the robot off the lattice: the straight lines to the path's
    # far points pass a few cm "closer" than the path on the distance transform's grid,
    # within its error; the aim must still be a lookahead ahead, not the next cell beside
    # the robot (which it would turn on the spot to face)
    posts = np.vstack([sample_cylinder(np.array(c), 0.3, 0.0, 0.0, 0.05)[:, :2]
                       for c in ((3.62, 0.61), (6.7, -2.57), (3.0, 1.46), (0.42, -0.67))])
    start, goal = np.array([2.063, 0.226]), np.array([5.176, -0.21])
    path = NavigationField().path(posts, start, goal, R, 1.0, P)
    assert path is not None and path.clearance_at(start[None])[0] > 0.9
    a = carrot(path, goal, 1.0)
    assert np.linalg.norm(a - start) == pytest.approx(1.0, abs=1e-6)
    # the line to it keeps to the clearance of the path within the grid's error
    line = start + np.linspace(0.0, 1.0, 50)[:, None] * (a - start)
    assert path.clearance_at(line).min() > 0.5


def test_in_a_tight_bend_the_aim_is_no_nearer_than_the_robot_radius_along_the_path():
    # Near the walls the line test sees only the next cell: a bearing toward a point 8 cm
    # away, inside the robot's own radius, swings with every centimetre it moves (in the
    # robot profile barn_281 turned on the spot for 60 s chasing it)
    gap, cx = 0.878, 0.329                            # a corridor along +x, then up +y
    pts = np.vstack([wall([-2, -gap / 2], [cx + gap, -gap / 2]),
                     wall([cx + gap, -gap / 2], [cx + gap, 3]),
                     wall([-2, gap / 2], [cx, gap / 2]), wall([cx, gap / 2], [cx, 3])])
    start, goal = np.array([0.228, -0.035]), np.array([cx + gap / 2, 3.0])
    path = NavigationField().path(pts, start, goal, R, 1.0, P)
    assert path is not None and not path.blocked_start
    near = carrot(path, goal, 1.0)
    assert np.linalg.norm(near - start) < 0.1         # what the line test alone gives
    aim = carrot(path, goal, 1.0, R)
    assert np.linalg.norm(aim - start) > 0.25
    # on the path: within half a (diagonal) step of one of its points, and clear
    assert np.min(np.linalg.norm(path.points - aim, axis=1)) <= \
        0.5 * np.sqrt(2.0) * P.resolution + 1e-9
    assert path.clearance_at(aim[None])[0] > 0.0
    # in the open nothing changes: the aim was a lookahead away already
    free = NavigationField().path(np.zeros((0, 2)), np.zeros(2), np.array([2.0, 1.0]), R,
                                  1.0, P)
    np.testing.assert_array_equal(carrot(free, np.array([2.0, 1.0]), 1.0, R),
                                  carrot(free, np.array([2.0, 1.0]), 1.0))


def test_the_carrot_tested_in_batches_picks_the_aim_all_lines_at_once_give(monkeypatch):
    # the farthest visible aim decides; batching the line tests must not change which
    from amphibious_planner.core import navigation_field as nf
    rng = np.random.default_rng(3)
    field = NavigationField()
    for _ in range(40):
        centres = rng.uniform(-3.0, 3.0, size=(12, 2))
        posts = np.vstack([sample_cylinder(np.r_[c, 0.0], rng.uniform(0.1, 0.4), 0.0, 0.0,
                                           0.05)[:, :2] for c in centres])
        start = rng.uniform(-3.0, 3.0, 2)
        goal = rng.uniform(-4.0, 4.0, 2)
        path = field.path(posts, start, goal, R, 1.0, P)
        if path is None:
            continue
        monkeypatch.setattr(nf, 'CARROT_BATCH', nf.CARROT_BATCH)
        batched = carrot(path, goal, 1.0, R)
        monkeypatch.setattr(nf, 'CARROT_BATCH', 10_000)
        at_once = carrot(path, goal, 1.0, R)
        np.testing.assert_array_equal(batched, at_once)


@pytest.mark.parametrize('glide', [0.2, 100.0])
def test_under_water_the_aim_dives_no_steeper_than_the_glide_slope(params, glide):
    # a goal 2.8 m down, 6 m ahead: the straight line dives at 0.47; the sonar sees 15 deg
    # (0.27) below the horizon, so the aim descends at most guide.max_glide_slope
    cfg = planner_config(dict(params['planner'], **{'guide.max_glide_slope': glide}))
    planner = HybridPlanner(cfg)
    planner.set_goal(np.array([6.0, 0.0, -3.0]))
    limits = medium_limits(params['dynamics'])['water']
    q = np.array([0.0, 0.0, -0.2])
    res = planner.plan(RobotState(q, 0.0, 0.2), np.zeros((0, 3)), 'water', limits, 0.0)
    aim = res.heading_target
    ahead = np.linalg.norm(aim[:2] - q[:2])
    assert ahead > 0.5 and np.linalg.norm(aim[:2] - res.target[:2]) > 1.0   # a carrot
    slope = (q[2] - aim[2]) / ahead
    if glide < 1.0:
        assert slope == pytest.approx(glide, abs=1e-9)
    else:
        assert slope == pytest.approx(2.8 / 6.0, abs=0.02)             # the straight line
    assert np.all(np.isfinite(res.command))
