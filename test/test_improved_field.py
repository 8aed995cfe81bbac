"""Virtual goals: counteraction detection, eq. 18 choice, removal inside d0."""

from amphibious_planner.core.improved_field import (ApfParams, evaluate_virtual_goals,
                                                    improved_forces, ProgressMonitor,
                                                    virtual_goal_candidates,
                                                    VirtualGoalManager)
from amphibious_planner.core.potentials import FieldForces
import numpy as np


def test_candidates_are_square_corners_around_goal_at_goal_depth():
    goal = np.array([9.0, 0.0, -1.5])
    c = virtual_goal_candidates(np.array([0.0, 0.0, 0.0]), goal, 3.0)
    assert c.shape == (4, 3)
    np.testing.assert_allclose(np.linalg.norm(c[:, :2] - goal[:2], axis=1), 3 * np.sqrt(2))
    assert np.all(c[:, 2] == -1.5)
    assert np.all(c[:2, 0] < goal[0]) and np.all(c[2:, 0] > goal[0])   # near side first


def test_eq18_prefers_attraction_far_from_opposing_repulsion():
    q = np.zeros(3)
    repulsion = np.array([-1.0, 0.0, 0.0])            # pushes back along -x
    cands = np.array([[5.0, 0.0, 0.0],                # straight into the push: 180 deg
                      [0.0, 5.0, 0.0],                # sideways: 90 deg
                      [-5.0, 1.0, 0.0]])              # with the push: about 11 deg
    c = evaluate_virtual_goals(q, cands, repulsion)
    np.testing.assert_allclose(c[0], 0.0, atol=1e-6)
    np.testing.assert_allclose(c[1], 90.0, atol=1e-6)
    assert c[2] > c[1] > c[0]


def test_vanishing_force_adds_a_virtual_goal_and_d0_removes_it():
    p = ApfParams()
    vgm = VirtualGoalManager(p)
    goal = np.array([9.0, 0.0, 0.0])
    vgm.set_goal(goal)
    q = np.array([3.5, 0.0, 0.0])
    att = np.array([82.5, 0.0, 0.0])
    balanced = FieldForces(att, -att)                  # exact local minimum
    d = vgm.decide(q, 0.0, balanced, planar=True)
    assert d.counteracted and d.virtual and vgm.escapes == 1
    assert not np.allclose(d.target, goal)
    # inside d0 the virtual goal is dropped and the real goal is the target again
    near = np.array([7.0, 0.0, 0.0])
    d2 = vgm.decide(near, 0.1, FieldForces(np.ones(3), np.zeros(3)), planar=True)
    assert not d2.virtual and np.allclose(d2.target, goal) and vgm.virtual_goal is None


def test_no_progress_over_window_counts_as_counteraction():
    p = ApfParams(progress_window_s=2.0, progress_epsilon=0.05)
    vgm = VirtualGoalManager(p)
    vgm.set_goal(np.array([10.0, 0.0, 0.0]))
    f = FieldForces(np.array([60.0, 0.0, 0.0]), np.array([-30.0, 5.0, 0.0]))
    decisions = []
    for k in range(40):       # oscillating between two points: force never vanishes
        q = np.array([4.0 + 0.02 * (k % 2), 0.0, 0.0])
        decisions.append(vgm.decide(q, 0.1 * k, f, planar=True))
    first = next(i for i, d in enumerate(decisions) if d.counteracted)
    assert 19 <= first <= 21


def test_exhausted_after_max_virtual_goals():
    p = ApfParams(max_virtual_goals=2)
    vgm = VirtualGoalManager(p)
    vgm.set_goal(np.array([10.0, 0.0, 0.0]))
    zero = FieldForces(np.array([1.0, 0, 0]), np.array([-1.0, 0, 0]))
    q = np.array([2.0, 0.0, 0.0])
    results = [vgm.decide(q, float(k), zero, planar=True) for k in range(3)]
    assert [r.exhausted for r in results] == [False, False, True]


def test_corners_inside_obstacles_are_never_chosen():
    p = ApfParams()
    vgm = VirtualGoalManager(p)
    vgm.set_goal(np.array([9.0, 0.0, 0.0]))
    att = np.array([1.0, 0.0, 0.0])
    blocked = []

    def clearance_of(c):
        out = np.ones(len(c))
        out[c[:, 1] < 0] = -1.0                        # every corner with y < 0 blocked
        blocked.append(c)
        return out
    d = vgm.decide(np.array([3.0, 0.0, 0.0]), 0.0, FieldForces(att, -att), clearance_of,
                   planar=True)
    assert d.virtual and d.target[1] > 0


def test_progress_monitor_resets_on_clock_jump():
    m = ProgressMonitor(1.0, 0.01)
    assert not m.stalled(5.0, 10.0)
    assert not m.stalled(5.0, 10.5)
    assert not m.stalled(5.0, 2.0)                     # time went back: new window
    assert not m.stalled(5.0, 2.5)
    assert m.stalled(5.0, 3.1)


def test_improved_forces_toward_virtual_goal_keep_fade_relative_to_real_goal():
    p = ApfParams()
    goal = np.array([0.0, 0.0, 0.0])
    vg = np.array([3.0, 3.0, 0.0])
    obstacle = np.array([[0.5, 0.0, 0.0]])
    q = np.array([0.1, 0.0, 0.0])
    f_goal = improved_forces(q, goal, goal, obstacle, p)
    f_vg = improved_forces(q, vg, goal, obstacle, p)
    np.testing.assert_allclose(f_goal.repulsion, f_vg.repulsion)
    assert np.dot(f_vg.attraction, vg - q) > 0


def test_travel_window_flags_circling_but_not_turning_on_the_spot():
    m = ProgressMonitor(window_s=60.0, epsilon=0.05, window_m=3.0)
    # turning on the spot for 30 s: no travel, no gain -> not stalled (time window is 60 s)
    assert not any(m.stalled(5.0, 0.1 * k, travelled=0.0) for k in range(300))
    m.reset()
    # circling: 0.1 m per step on a loop whose goal distance never improves
    flags = [m.stalled(5.0 + 0.02 * np.sin(k / 5.0), 0.5 * k, travelled=0.1 * k)
             for k in range(60)]
    first = flags.index(True)
    assert 29 <= first <= 31                            # after 3 m of travel
