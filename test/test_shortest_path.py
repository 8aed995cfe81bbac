"""The benchmark's reference shortest path (grid Dijkstra over the inflated world)."""

import math

from amphibious_planner.sim.world import parse_world
from amphibious_planner.tools.shortest_path import shortest_path_length
import pytest
import yaml


def world(obstacles, goal=(6.0, 3.0)):
    doc = {'name': 'sp', 'start': {'position': [0.0, 0.0, 0.0], 'yaw': 0.0},
           'goal': {'position': [goal[0], goal[1], 0.0], 'tolerance': 0.2},
           'robot': {'radius': 0.3}, 'obstacles': obstacles}
    return parse_world(yaml.safe_dump(doc), source='sp.yaml')


def test_free_space_is_within_three_percent_of_the_straight_line_at_any_bearing():
    for goal in ((6.0, 3.0), (6.0, 0.0), (4.0, 4.0), (2.0, 5.0)):
        straight = math.hypot(*goal) - 0.2                  # to the tolerance circle
        got = shortest_path_length(world([{'type': 'cylinder', 'center': [-5.0, -5.0],
                                           'radius': 0.1}], goal))
        assert straight - 0.06 <= got <= 1.03 * straight + 0.06, (goal, got, straight)


def test_a_wall_with_no_gap_the_robot_fits_forces_the_way_around():
    pts = [[3.0, y / 20.0, 0.0] for y in range(-60, 61)]    # wall x = 3, y in [-3, 3]
    got = shortest_path_length(world([{'type': 'points', 'points': pts}], (6.0, 0.0)))
    around = 2 * math.hypot(3.0, 3.3) - 0.2
    assert got == pytest.approx(around, rel=0.05)
