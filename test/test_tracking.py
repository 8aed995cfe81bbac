"""Moving obstacles: tracks, their velocities, and a robot that yields to what crosses its way."""

from amphibious_planner.core.config import planner_config
from amphibious_planner.core.tracking import ObjectTracker
from amphibious_planner.sim.loop import simulate, SimulationSettings
from amphibious_planner.sim.perception import sample_cylinder, sample_sphere, SimulatedSensor
from amphibious_planner.sim.world import parse_world
import numpy as np
import pytest

CROSSING = """
name: crossing
start: {position: [0.0, 0.0, 0.0], yaw: 0.0}
goal:  {position: [8.0, 0.0, 0.0]}
robot: {radius: 0.3}
bounds: {min: [-2, -4, -1], max: [10, 4, 1]}
obstacles:
  - {type: cylinder, center: [4, -3], radius: 0.3, motion: {velocity: [0, 0.08]}}
"""


def tracking_on(params):
    return dict(params['planner'], **{'tracking.enabled': True, 'tracking.on_land': True})


def tracker(params):
    return ObjectTracker(planner_config(tracking_on(params)).tracking)


def ring(centre_xy, radius=0.15):
    return sample_cylinder(np.asarray(centre_xy, float), radius, 0.0, 0.0, 0.05)


def test_a_moving_objects_velocity_is_within_2_cm_per_s_after_2_s(params):
    tr = tracker(params)
    v = np.array([0.06, -0.05])
    for k in range(21):                                 # 2 s at 10 Hz
        t = 0.1 * k
        movers = tr.track(ring(np.array([1.0, 1.0]) + v * t), 0.05, 0.15, True, 0.0, t)
    assert len(movers) == 1
    assert np.linalg.norm(movers.velocities[0, :2] - v) <= 0.02
    np.testing.assert_allclose(movers.centres[0, :2], [1.0 + 0.06 * 2.0, 1.0 - 0.05 * 2.0],
                               atol=0.03)


def test_a_mover_that_bounces_back_is_followed_within_1_5_s_and_stays_a_mover(params):
    # a post bouncing off a wall: its y velocity reverses.  A filter as smooth as a
    # walker's speed needs takes 2.5 s to follow (1.5 s on it has 0.02 of the new
    # 0.08 m/s); the manoeuvre test opens it, and the track stays a mover throughout
    rng = np.random.default_rng(1)
    tr = tracker(params)
    c, v = np.array([1.0, 1.0]), np.array([0.03, -0.08])
    for k in range(76):
        t = 0.1 * k
        if k == 60:
            v = np.array([0.03, 0.08])
        if k:
            c = c + 0.1 * v
        pts = ring(c)
        movers = tr.track(pts + rng.normal(0.0, 0.01, pts.shape), 0.05, 0.15, True, 0.0, t)
        if k >= 20:
            assert len(movers) == 1, t
    np.testing.assert_allclose(movers.velocities[0, :2], v, atol=0.02)
    np.testing.assert_allclose(movers.centres[0, :2], c, atol=0.03)


def test_two_objects_passing_each_other_keep_their_tracks(params):
    tr = tracker(params)
    seen = []
    for k in range(60):
        t = 0.1 * k
        a = np.array([-0.3 + 0.1 * t, -0.3])               # +x at 0.1 m/s
        b = np.array([0.3 - 0.1 * t, 0.3])                 # -x, passing it 0.3 m apart
        tr.track(np.vstack([ring(a), ring(b)]), 0.05, 0.15, True, 0.0, t)
        seen.append({round(float(tk.position[1]), 1): (tk.ident, float(tk.velocity[0]))
                     for tk in tr.tracks})
    assert len(tr.tracks) == 2
    ids = {y: ident for y, (ident, _) in seen[-1].items()}
    # the track below (y = -0.3) went +x all along, the one above -x; neither swapped
    for frame in seen[15:]:
        assert {y: ident for y, (ident, _) in frame.items()} == ids
        assert frame[-0.3][1] > 0.05 and frame[0.3][1] < -0.05


def facing(pts, centre, seen_from):
    """Return the points of a round object a sensor at ``seen_from`` sees: the half facing it."""
    c = np.asarray(centre, float)
    dims = len(c)
    toward = np.asarray(seen_from, float) - c
    return pts[(pts[:, :dims] - c) @ toward > 0.0]


def near_side(centre_xy, radius, seen_from=(0.0, 0.0)):
    """Return the points of a post a lidar at ``seen_from`` sees: the half facing it."""
    return facing(ring(centre_xy, radius), centre_xy, seen_from)


def test_two_posts_side_by_side_in_one_group_are_two_tracks(params):
    # two posts walking together, their near sides 0.26 m apart: one group of the
    # obstacle set's 0.15 m cells, which no single circle fits
    tr = tracker(params)
    v = np.array([0.06, 0.0])
    for k in range(21):
        t = 0.1 * k
        a, b = np.array([2.0, -0.33]) + v * t, np.array([2.0, 0.33]) + v * t
        movers = tr.track(np.vstack([near_side(a, 0.2), near_side(b, 0.2)]), 0.05, 0.15,
                          True, 0.0, t)
    assert len(movers) == 2, tr.tracks
    below, above = sorted(movers.centres[:, :2].tolist(), key=lambda c: c[1])
    np.testing.assert_allclose(below, a, atol=0.03)
    np.testing.assert_allclose(above, b, atol=0.03)
    for vel in movers.velocities:
        assert np.linalg.norm(vel[:2] - v) <= 0.02


def test_a_mover_that_leaves_the_view_coasts_on_and_a_glimpse_does_not(params):
    cfg = planner_config(tracking_on(params)).tracking
    v = np.array([0.06, -0.05])
    for seen_for, coasts in ((2.5, True), (cfg.confirm_s + 0.1, False)):
        tr = tracker(params)
        moving_at = None
        k = 0
        while 0.1 * k <= seen_for + 1e-9:
            t = 0.1 * k
            movers = tr.track(ring(np.array([1.0, 1.0]) + v * t), 0.05, 0.15, True, 0.0, t)
            if len(movers) and moving_at is None:
                moving_at = t
            k += 1
        assert moving_at is not None and moving_at <= seen_for
        # then it is out of view: an empty cloud, 3 s on (past forget_s, within coast_s)
        t = seen_for + 3.0
        movers = tr.track(np.zeros((0, 3)), 0.05, 0.15, True, 0.0, t)
        assert (len(movers) == 1) == coasts, (seen_for, moving_at, movers)
        if coasts:
            np.testing.assert_allclose(movers.centres[0, :2], np.array([1.0, 1.0]) + v * t,
                                       atol=0.05)


def test_a_confirmed_mover_seen_in_part_as_it_leaves_the_view_coasts_on(params):
    # as a sensor's edge sweeps over a mover, less and less of it is seen: its size
    # changes, yet it moves on as it did
    v = np.array([0.06, -0.05])
    tr = tracker(params)
    for k in range(41):
        t = 0.1 * k
        centre = np.array([1.0, 1.0]) + v * t
        pts = ring(centre)
        if t > 2.5:                     # the edge from its middle on, at 0.2 m/s
            pts = pts[pts[:, 0] >= centre[0] + 0.2 * (t - 2.5)]
        movers = tr.track(pts, 0.05, 0.15, True, 0.0, t)
        if abs(t - 2.5) < 1e-9:
            assert len(movers) == 1
    t = 4.0 + 3.0                       # then out of view, 3 s on
    movers = tr.track(np.zeros((0, 3)), 0.05, 0.15, True, 0.0, t)
    assert len(movers) == 1
    # within its radius: the part seen last is off its centre, and so is the velocity
    np.testing.assert_allclose(movers.centres[0, :2], np.array([1.0, 1.0]) + v * t,
                               atol=0.15)


def cap(centre, radius=0.2, seen_from=(0.0, 0.0, 0.0)):
    """Return the points of a ball a sonar at ``seen_from`` sees: the half facing it."""
    return facing(sample_sphere(np.asarray(centre, float), radius, 0.05), centre, seen_from)


def test_under_water_a_mover_that_left_the_view_near_the_robot_is_predicted_longer(params):
    # seen 2.5 s, then out of the fan; 8 s on (past coast_s, within coast_near_s) it is
    # still predicted where its predicted place is within reach of the robot, not where
    # it is not, and on land (a lidar's wide view) not at all
    cfg = planner_config(tracking_on(params)).tracking
    assert cfg.coast_s < 8.0 < cfg.coast_near_s
    v = np.array([0.06, -0.05, 0.01])
    c0 = np.array([1.0, 1.0, -1.0])
    for robot, planar, kept in (((1.5, 0.5, -1.0), False, True),
                                ((-3.0, 3.0, -1.0), False, False),
                                ((1.5, 0.5, -1.0), True, False)):
        tr = tracker(params)
        centre = np.array(robot)
        for k in range(26):
            t = 0.1 * k
            tr.track(cap(c0 + v * t), 0.05, 0.15, planar, centre, t, reach=10.0)
        t = 2.5 + 8.0
        movers = tr.track(np.zeros((0, 3)), 0.05, 0.15, planar, centre, t, reach=1.0)
        assert (len(movers) == 1) == kept, (robot, planar, movers)
        if kept:
            dims = 2 if planar else 3
            np.testing.assert_allclose(movers.centres[0, :dims], (c0 + v * t)[:dims],
                                       atol=0.1)
            # as wide as where it may be by now: wider than the ball
            assert movers.radii[0] > 0.25


def test_under_water_a_mover_the_fans_edge_sweeps_over_keeps_its_velocity(params):
    # a confirmed mover whose seen part shrinks from one side as the fan's edge sweeps
    # over it: what is fitted to its noisy returns runs with the edge, its track does not
    v = np.array([0.06, -0.05, 0.0])
    c0 = np.array([1.5, 0.5, -1.0])
    rng = np.random.default_rng(3)
    tr = tracker(params)
    for k in range(41):
        t = 0.1 * k
        centre = c0 + v * t
        pts = cap(centre, 0.25)
        if t > 2.5:                     # the edge from its far side on, at 0.3 m/s
            pts = pts[pts[:, 1] >= centre[1] - 0.25 + 0.3 * (t - 2.5)]
        pts = pts + rng.normal(0.0, 0.02, pts.shape)
        movers = tr.track(pts, 0.05, 0.15, False, np.zeros(3), t)
        assert len(movers) == 1 or t < 2.0, t
    np.testing.assert_allclose(movers.velocities[0], v, atol=0.02)
    np.testing.assert_allclose(movers.centres[0], c0 + v * t, atol=0.05)


def test_a_coasting_mover_is_not_taken_over_by_a_speck_beside_its_way(params):
    # out of view for 1.5 s, then a speck 0.35 m beside where it should be: within the
    # way the fastest object goes since it was seen (0.5 m/s), far outside the spread of
    # where this one is predicted
    v = np.array([0.06, -0.05])
    c0 = np.array([1.0, 1.0])
    tr = tracker(params)
    for k in range(26):
        t = 0.1 * k
        movers = tr.track(ring(c0 + v * t), 0.05, 0.15, True, 0.0, t)
    assert len(movers) == 1
    side = np.array([0.05, 0.06]) / np.hypot(0.05, 0.06)
    for k in range(5):
        t = 4.0 + 0.1 * k
        tr.track(ring(c0 + v * t + 0.35 * side, radius=0.06), 0.05, 0.15, True, 0.0, t)
    t = 6.0
    movers = tr.track(np.zeros((0, 3)), 0.05, 0.15, True, 0.0, t)
    assert len(movers) == 1
    np.testing.assert_allclose(movers.velocities[0, :2], v, atol=0.02)
    np.testing.assert_allclose(movers.centres[0, :2], c0 + v * t, atol=0.05)


def test_a_static_object_coming_into_view_never_moves(params):
    # the ideal sensor's 3 m range: as the robot drives along a short wall, more of it
    # enters the range and the mean of what is seen runs along it (a flat face: no circle
    # to fit); its points stay where they were
    wall = ', '.join(f'[{x:.2f}, 0.8, 0.0]' for x in np.arange(3.0, 4.21, 0.05))
    world = parse_world(CROSSING.replace(
        '{type: cylinder, center: [4, -3], radius: 0.3, motion: {velocity: [0, 0.08]}}',
        f'{{type: points, points: [{wall}]}}'), source='wall.yaml')
    sensor = SimulatedSensor(world, 3.0, 0.05)
    tr = tracker(params)
    fastest = 0.0
    for k in range(250):
        t = 0.1 * k
        q = np.array([0.013 * k, 0.0, 0.0])
        cloud = sensor.sense(q, t)
        movers = tr.track(cloud, 0.05, 0.15, True, 0.0, t)
        assert len(movers) == 0, (t, tr.tracks[0].velocity)
        fastest = max([fastest] + [float(np.linalg.norm(tk.velocity)) for tk in tr.tracks
                                   if t - tk.born >= 1.0])
    # its centroid did run: the filter alone would have called it moving
    assert fastest > 2.0 * planner_config(params['planner']).tracking.min_speed


def test_a_post_seen_from_one_side_is_placed_at_its_centre():
    from amphibious_planner.core.tracking import round_fit
    a = np.radians(np.linspace(-60.0, 60.0, 40))
    arc = np.stack([2.0 - 0.3 * np.cos(a), 1.0 + 0.3 * np.sin(a)], axis=1)   # the near side
    centre, radius = round_fit(arc, 1.5)
    np.testing.assert_allclose(centre, [2.0, 1.0], atol=1e-6)
    assert radius == pytest.approx(0.3)
    flat = np.stack([np.linspace(0.0, 1.0, 20), np.zeros(20)], axis=1)
    centre, radius = round_fit(flat, 1.5)                           # no circle: the mean
    np.testing.assert_allclose(centre, [0.5, 0.0])
    assert radius == pytest.approx(0.5)


@pytest.mark.parametrize('profile', ['ideal', 'robot'])
def test_the_robot_yields_to_a_cylinder_crossing_its_way(params, profile):
    world = parse_world(CROSSING, source='crossing.yaml')
    on = simulate(world, 'hybrid', tracking_on(params), params['dynamics'],
                  params['detector'], SimulationSettings(profile=profile))
    assert on.reached and not on.collided and on.contacts == 0, on.summary()
    assert on.min_clearance_m > 0.0
    # it let the cylinder pass: where the fish crosses the cylinder's track (x = 4) it is
    # on the side the cylinder comes from, behind it
    k = int(np.argmax(on.positions[:, 0] >= 4.0))
    motion, t = world.motions[0], 0.1 * k
    cylinder_y = motion.position(t)[1]
    heading = np.sign(motion.position(t + 0.05)[1] - motion.position(t - 0.05)[1])
    assert on.positions[k, 0] >= 4.0
    assert np.sign(on.positions[k, 1] - cylinder_y) == -heading, (t, on.positions[k], cylinder_y)
    if profile == 'ideal':
        off = simulate(world, 'hybrid', dict(params['planner'], **{'tracking.enabled': False}),
                       params['dynamics'], params['detector'], SimulationSettings(profile=profile))
        assert off.collided or not off.reached, off.summary()
