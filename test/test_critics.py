"""The evaluation G as critics: sets sum in order, critics reject, escape mode is a set."""

from amphibious_planner.core.critics import (ClearanceCritic, Critic, CriticSet,
                                             ESCAPE_TIE_BREAK, HeadingCritic, normalise,
                                             Trajectories, VelocityCritic)
from amphibious_planner.core.dynamic_window import DwaParams, plan_window, RobotState
from amphibious_planner.core.dynamics import DynamicLimits
from amphibious_planner.core.obstacles import ObstacleSet
import numpy as np
import pytest

DT = 0.1
LAND = DynamicLimits.for_medium('land')
POST = np.array([[1.5, 0.6, 0.0]])


class TurnLeft(Critic):
    """Prefers turning left (a term the planner does not have)."""

    name = 'turn_left'

    def score(self, traj, admissible, terms):
        return np.maximum(traj.commands[:, 1], 0.0)


class NoFasterThan(Critic):
    """Rejects every candidate faster than ``top``."""

    name = 'no_faster_than'

    def __init__(self, top):
        self.top = top

    def admit(self, traj):
        return traj.commands[:, 0] <= self.top

    def score(self, traj, admissible, terms):
        return np.zeros(len(traj.commands))


def _plan(extra=(), position=(0.0, 0.0, 0.0), yaw=0.0, points=POST):
    state = RobotState(np.array(position, float), yaw, 0.1)
    return plan_window(state, LAND, ObstacleSet(points, 0.05, 0.15), np.array([4.0, 0.0, 0.0]),
                       DwaParams(), DT, 0.3, True, extra_critics=extra)


def test_the_set_is_eq23_its_terms_normalised_and_weighted_in_order():
    res = _plan()
    p = DwaParams()
    ok = res.admissible
    assert res.critics == 'eq23' and set(res.terms) == {'heading', 'clearance', 'velocity'}
    g = (p.heading_weight * normalise(res.terms['heading'], ok)
         + p.distance_weight * normalise(res.terms['clearance'], ok)
         + p.velocity_weight * normalise(res.terms['velocity'], ok))
    assert np.array_equal(res.scores[ok], g[ok]) and np.isneginf(res.scores[~ok]).all()
    assert res.index == int(np.argmax(np.where(ok, g, -np.inf)))


def test_a_critic_added_to_the_set_changes_the_choice():
    straight = _plan()
    left = _plan(((1.0, TurnLeft()),))
    assert abs(straight.command[1]) < 1e-9
    assert left.command[1] == pytest.approx(left.window.w[1]) and left.window.w[1] > 0.0
    assert 'turn_left' in left.terms


def test_a_critic_that_rejects_makes_candidates_inadmissible():
    free = _plan()
    assert free.command[0] > 0.095
    res = _plan(((1.0, NoFasterThan(0.095)),))
    assert res.index >= 0 and res.command[0] <= 0.095
    assert not res.admissible[res.commands[:, 0] > 0.095].any()


def test_escape_mode_is_its_own_set_end_clearance_first():
    # 1 cm inside the 5 cm margin of a wall behind the robot
    wall = np.stack([np.full(81, -0.34), np.linspace(-2, 2, 81), np.zeros(81)], axis=1)
    res = _plan(points=wall)
    assert res.critics == 'escape'
    assert {'escape_clearance', 'heading', 'clearance', 'velocity'} <= set(res.terms)
    ok = res.admissible
    end = res.terms['escape_clearance']
    # eq. 23 only breaks ties: it cannot outweigh the end clearance by more than its weight
    assert end[res.index] >= end[ok].max() - ESCAPE_TIE_BREAK * sum(
        (DwaParams().heading_weight, DwaParams().distance_weight, DwaParams().velocity_weight))
    assert res.command[0] > 0.0


def test_a_set_weights_another_set_and_normalises_only_what_asks():
    k = 5
    traj = Trajectories(np.stack([np.linspace(0, 0.1, k), np.zeros(k), np.zeros(k)], axis=1),
                        np.zeros((k, 3, 3)), np.zeros((k, 3)), np.tile([[0.2, 0.1, 0.3]], (k, 1)),
                        RobotState(np.zeros(3), 0.0), np.array([1.0, 0.0, 0.0]), LAND, True)
    ok = np.ones(k, dtype=bool)
    inner = CriticSet('inner', ((2.0, VelocityCritic()), (3.0, ClearanceCritic())))
    outer = CriticSet('outer', ((0.5, inner), (1.0, HeadingCritic())))
    terms = {}
    total = outer.score(traj, ok, terms)
    vel = VelocityCritic().score(traj, ok, {})
    clear = ClearanceCritic().score(traj, ok, {})
    head = HeadingCritic().score(traj, ok, {})
    expect = 0.5 * (2.0 * normalise(vel, ok) + 3.0 * normalise(clear, ok)) + \
        1.0 * normalise(head, ok)
    np.testing.assert_allclose(total, expect, rtol=1e-12)
    assert set(terms) == {'velocity', 'clearance', 'heading'}
    with pytest.raises(NotImplementedError):
        Critic().score(traj, ok, {})
