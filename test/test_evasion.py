"""On land, a robot standing in a moving object's way heads out of it before it comes."""

import math

from amphibious_planner.core.dynamic_window import DwaParams, plan_window, RobotState
from amphibious_planner.core.dynamics import DynamicLimits
from amphibious_planner.core.evasion import AwayCritic, closest_approach, Evader
from amphibious_planner.core.obstacles import ObstacleSet
from amphibious_planner.core.tracking import Movers
import numpy as np
import pytest

LAND = DynamicLimits.for_medium('land')
RADIUS, MARGIN, LEAD = 0.3, 0.05, 25.0
HERE = np.zeros(3)
AHEAD = np.array([4.0, 0.0, 0.0])           # where the robot heads otherwise


def post(centre, velocity, radius=0.2):
    return Movers(np.array([[*centre, 0.0]], float), np.array([[*velocity, 0.0]], float),
                  np.array([radius]))


def posts_points(movers, extra=()):
    """Return the obstacle set of the movers' surface points (and ``extra``)."""
    ang = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
    pts = [np.stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang), np.zeros_like(ang)], 1)
           for c, r in zip(movers.centres, movers.radii)]
    pts += [np.asarray(e, float).reshape(-1, 3) for e in extra]
    return ObstacleSet(np.concatenate(pts), 0.05, 0.15)


def bearing_of(target, yaw=0.0):
    rel = target[:2] - HERE[:2]
    return math.degrees(math.atan2(rel[1], rel[0]) - yaw)


def way_out(movers, yaw=0.0, extra=(), lead=LEAD):
    return Evader().target(HERE, yaw, movers, RADIUS, MARGIN, LAND,
                           posts_points(movers, extra), AHEAD, lead)


def lane_offset(target, movers):
    """How far beside the mover's way the robot gets going 1 m toward ``target``."""
    u = movers.velocities[0, :2] / np.linalg.norm(movers.velocities[0, :2])
    step = (target[:2] - HERE[:2]) / np.linalg.norm(target[:2] - HERE[:2])
    rel = HERE[:2] + step - movers.centres[0, :2]
    return abs(rel[0] * u[1] - rel[1] * u[0])


def test_a_post_coming_head_on_sends_the_robot_aside_not_on_toward_it():
    movers = post([2.0, 0.0], [-0.08, 0.0])
    target = way_out(movers)
    assert target is not None
    assert 30.0 <= abs(bearing_of(target)) <= 150.0        # aside: a quarter turn or so
    assert lane_offset(target, movers) > 0.6               # and out of its way


def test_a_post_coming_from_behind_sends_the_robot_on_ahead_without_a_turn():
    movers = post([-1.2, -1.2], [0.06, 0.06])             # behind on the right, closing
    target = way_out(movers)
    assert target is not None
    assert abs(bearing_of(target)) <= 45.0


def test_a_wall_on_one_side_sends_the_robot_to_the_other():
    movers = post([2.0, 0.0], [-0.08, 0.0])
    wall = np.stack([np.linspace(-1.0, 3.0, 41), np.full(41, 0.6), np.zeros(41)], 1)
    target = way_out(movers, extra=[wall])
    assert target is not None and bearing_of(target) < -30.0     # right, away from the wall
    mirrored = wall * [1.0, -1.0, 1.0]
    assert bearing_of(way_out(movers, extra=[mirrored])) > 30.0


@pytest.mark.parametrize('centre, velocity', [
    ([2.0, 0.0], [0.08, 0.0]),          # going away
    ([2.0, 3.0], [-0.08, 0.0]),         # passing 3 m beside
    ([6.0, 0.0], [-0.08, 0.0]),         # coming, but 70 s off
])
def test_nothing_coming_leaves_the_heading_target_alone(centre, velocity):
    assert way_out(post(centre, velocity)) is None


def test_off_is_off():
    assert way_out(post([2.0, 0.0], [-0.08, 0.0]), lead=0.0) is None


def test_the_side_chosen_is_kept_while_it_stays_clear():
    movers = post([2.0, 0.0], [-0.08, 0.0])
    evader = Evader()
    obstacles = posts_points(movers)
    first = evader.target(HERE, 0.0, movers, RADIUS, MARGIN, LAND, obstacles, AHEAD, LEAD)
    side = np.sign(bearing_of(first))
    # the heading target moves to the other side a little: the robot does not swap sides
    other = np.array([4.0, -0.3 * side, 0.0])            # 4 degrees
    again = evader.target(HERE, 0.0, movers, RADIUS, MARGIN, LAND, obstacles, other, LEAD)
    assert np.sign(bearing_of(again)) == side


def test_the_closest_approach_is_within_the_lead():
    movers = Movers(np.array([[2.0, 0.5, 0.0], [2.0, 0.9, 0.0]]),
                    np.array([[-0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]]), np.array([0.2, 0.2]))
    np.testing.assert_allclose(closest_approach(HERE[:2], movers, 30.0), [0.5, 0.9])
    # the closest 20 s off: at 10 s they are still 1 m away along their way
    np.testing.assert_allclose(closest_approach(HERE[:2], movers, 10.0),
                               [math.hypot(1.0, 0.5), math.hypot(1.0, 0.9)])
    going = Movers(movers.centres, -movers.velocities, movers.radii)
    np.testing.assert_allclose(closest_approach(HERE[:2], going, 30.0),
                               np.linalg.norm(movers.centres[:, :2], axis=1))


def test_the_away_critic_scores_the_way_made_along_the_bearing_out():
    state = RobotState(np.zeros(3), 0.0, 0.05, 0.0)
    res = plan_window(state, LAND, ObstacleSet(np.empty((0, 3))), np.array([0.0, 2.0, 0.0]),
                      DwaParams(), 0.1, RADIUS, True)
    traj = type('T', (), {'positions': res.positions, 'start': state})
    score = AwayCritic(state.position, np.array([0.0, 2.0, 0.0])).score(traj, None, {})
    along = res.positions[:, -1, 1]
    np.testing.assert_allclose(score, np.maximum(along, 0.0))
    assert (score[along < 0.0] == 0.0).all() and score.max() > 0.0


def test_a_fish_standing_in_a_posts_way_gets_out_of_it(params):
    # moving_land_387 of the bench's moving family (robot profile): the fish, waiting out
    # one post, stands where another comes through; without evasion it turns on the spot
    # toward it and is touched at 82 s
    from amphibious_planner.sim.loop import simulate, SimulationSettings
    from amphibious_planner.tools.bench_worlds import family_world
    world = family_world('moving', 387)
    settings = SimulationSettings(profile='robot', max_time_s=100.0)
    on = simulate(world, 'hybrid', params['planner'], params['dynamics'], params['detector'],
                  settings)
    assert on.contacts == 0 and not on.collided, on.summary()
    assert 'evading_moving_object' in on.statuses
    off = simulate(world, 'hybrid', dict(params['planner'], **{'tracking.evade_s': 0.0}),
                   params['dynamics'], params['detector'], settings)
    assert off.collided, off.summary()
    assert 'evading_moving_object' not in off.statuses
