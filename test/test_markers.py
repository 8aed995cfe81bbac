"""RViz markers of a planner cycle: what is drawn, where, and what is deleted."""

from amphibious_planner.core.config import medium_limits, planner_config
from amphibious_planner.core.dynamic_window import RobotState
from amphibious_planner.core.hybrid import HybridPlanner
from amphibious_planner.nodes.markers import plan_markers
from amphibious_planner.sim.perception import SimulatedSensor
from amphibious_planner.tools.bench_worlds import generate
from builtin_interfaces.msg import Time
import numpy as np
import pytest
from visualization_msgs.msg import Marker


def one_cycle(params, family, seed, medium):
    world = generate(family, seed)
    cfg = planner_config(params['planner'])
    planner = HybridPlanner(cfg)
    planner.set_goal(world.goal)
    q = world.start.astype(float)
    res = planner.plan(RobotState(q, float(world.start_yaw), 0.05), SimulatedSensor(world)
                       .sense(q), medium, medium_limits(params['dynamics'])[medium], 0.0)
    return res, plan_markers(res, q, Time(sec=3), 'odom'), q


def by_ns(array):
    return {m.ns.split('/', 1)[1]: m for m in array.markers}


@pytest.mark.parametrize('family,seed,medium', [('u_trap', 2, 'land'),
                                                ('underwater_forest', 1, 'water')])
def test_markers_draw_the_cycle_in_the_odometry_frame(params, family, seed, medium):
    res, array, q = one_cycle(params, family, seed, medium)
    m = by_ns(array)
    assert {'candidates', 'chosen', 'route', 'heading_target', 'virtual_goal',
            'force_attraction', 'force_repulsion', 'force_resultant', 'status'} <= set(m)
    for marker in array.markers:
        assert marker.header.frame_id == 'odom' and marker.header.stamp.sec == 3
        pts = [(p.x, p.y, p.z) for p in marker.points]
        assert np.isfinite(np.array(pts, float)).all()
    assert len(m['candidates'].points) % 2 == 0 and len(m['candidates'].points) == \
        len(m['candidates'].colors)
    route = m['route']
    assert route.action == Marker.ADD and len(route.points) >= 2
    ends = np.array([[route.points[i].x, route.points[i].y] for i in (0, -1)])
    np.testing.assert_allclose(ends, [q[:2], res.guide_path.points[-1]], atol=1e-9)
    assert {p.z for p in route.points} == {float(q[2])}   # at the robot's height
    assert m['virtual_goal'].action == Marker.DELETE      # none at the first cycle
    assert m['status'].text == f'{medium}: {res.status}'


def test_without_a_route_the_route_marker_is_deleted(params):
    world = generate('u_trap', 2)
    values = dict(params['planner'])
    values['guide.enabled'] = False
    planner = HybridPlanner(planner_config(values))
    planner.set_goal(world.goal)
    q = world.start.astype(float)
    res = planner.plan(RobotState(q, 0.0, 0.0), SimulatedSensor(world).sense(q), 'land',
                       medium_limits(params['dynamics'])['land'], 0.0)
    assert res.guide_path is None
    assert by_ns(plan_markers(res, q, Time(), 'odom'))['route'].action == Marker.DELETE


def test_moving_objects_are_drawn_with_where_they_go(params):
    from dataclasses import replace
    from amphibious_planner.core.tracking import Movers
    res, array, q = one_cycle(params, 'u_trap', 2, 'land')
    assert len(by_ns(array)['moving_objects'].points) == 0          # none: an empty list
    movers = Movers(np.array([[2.0, 1.0, 0.0]]), np.array([[0.0, 0.1, 0.0]]), np.array([0.3]))
    m = by_ns(plan_markers(replace(res, movers=movers), q, Time(sec=3), 'odom'))
    pts = np.array([(p.x, p.y, p.z) for p in m['moving_objects'].points])
    assert len(pts) == 2 * 16 + 2
    np.testing.assert_allclose(np.linalg.norm(pts[:32, :2] - [2.0, 1.0], axis=1), 0.3)
    np.testing.assert_allclose(pts[-1], [2.0, 1.3, 0.0])           # 3 s at 0.1 m/s
