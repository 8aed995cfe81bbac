"""The evaluation G as critics: sets sum in order, critics reject, escape mode is a set."""

from amphibious_planner.core.critics import (ClearanceCritic, Critic, CriticSet,
                                             ESCAPE_TIE_BREAK, HeadingCritic, MAX_HOLD_S,
                                             normalise, PredictedClearanceCritic,
                                             Trajectories, VelocityCritic)
from amphibious_planner.core.dynamic_window import DwaParams, plan_window, RobotState
from amphibious_planner.core.dynamics import DynamicLimits
from amphibious_planner.core.obstacles import ObstacleSet
from amphibious_planner.core.tracking import Movers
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


@pytest.mark.parametrize('planar', [True, False])
def test_predicted_clearance_is_each_point_against_each_mover_at_its_time(planar):
    # 8 movers and a window's worth of rollouts: more than one pass of movers in each
    # medium (the passes' size follows the rollouts' array), checked point by point
    rng = np.random.default_rng(3 if planar else 4)
    dims = 2 if planar else 3
    k, steps, n = (420, 30, 8) if planar else (550, 30, 8)
    start = np.array([0.4, -0.2, 0.0 if planar else -1.0])
    pos = start + np.cumsum(rng.normal(0.0, 0.03, (k, steps, 3)), axis=1)
    if planar:
        pos[..., 2] = 0.0
    centres = start + rng.uniform(-1.5, 1.5, (n, 3))
    velocities = rng.uniform(-0.2, 0.2, (n, 3))
    velocities[0] = 0.001                       # a slow one: its hold is long
    if planar:
        centres[:, 2] = velocities[:, 2] = 0.0
    radii = rng.uniform(0.05, 0.3, n)
    movers = Movers(centres, velocities, radii)
    traj = Trajectories(np.zeros((k, 3)), pos, np.zeros((k, steps)), np.ones((k, steps)),
                        RobotState(start, 0.0, 0.1), np.zeros(3), LAND, planar)
    critic = PredictedClearanceCritic(movers, 0.3, 0.05, 1.0, DT, hold_s=5.0,
                                      hold_distance=1.0)
    along, held = critic.clearance(traj)
    t = DT * np.arange(1, steps + 1)
    want = np.full(k, np.inf)
    want_held = np.full(k, np.inf)
    for j in range(n):
        at = centres[j, :dims] + velocities[j, :dims] * t[:, None]           # (T, D)
        d = np.linalg.norm(pos[:, :, :dims] - at[None], axis=2).min(axis=1)
        want = np.minimum(want, d - radii[j] - 0.3)
        speed = np.linalg.norm(velocities[j, :dims])
        hold = min(max(5.0, 1.0 / speed), MAX_HOLD_S)
        later = DT * steps + np.linspace(0.0, hold, 2001)         # 1 mm apart at most
        way = centres[j, :dims] + velocities[j, :dims] * later[:, None]
        gap = np.linalg.norm(pos[:, -1, None, :dims] - way[None], axis=2).min(axis=1)
        want_held = np.minimum(want_held, gap - radii[j] - 0.3)
    assert np.abs(along - want).max() < 1e-5          # float32 relative to the start
    assert np.all(held <= want_held + 1e-12) and np.abs(held - want_held).max() < 1e-3
