"""Forces equal -grad U (finite differences) for both fields, in 3-D; eq. 16 sign."""

from amphibious_planner.core.improved_field import (ApfParams, fade, improved_attraction,
                                                    improved_forces, improved_potential)
from amphibious_planner.core.potentials import (repulsive_force, traditional_forces,
                                                traditional_potential)
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

RNG = np.random.default_rng(7)
OBSTACLES = np.array([[1.0, 0.5, 0.2], [-0.6, 1.2, -0.4], [0.3, -0.9, 0.8]])
GOAL = np.array([2.5, 2.0, -1.0])
P = ApfParams()


def grad_fd(fun, q, h=1e-6):
    """Central differences of a scalar function; (3,)."""
    g = np.zeros(3)
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        g[i] = (fun(q + e) - fun(q - e)) / (2 * h)
    return g


def random_points(n, lo=-2.0, hi=3.0):
    pts = []
    while len(pts) < n:
        q = RNG.uniform(lo, hi, 3)
        d = np.linalg.norm(OBSTACLES - q, axis=1)
        g = np.linalg.norm(q - GOAL)
        # stay off the kinks: the influence edge rho0, the d0 sphere and the obstacles
        if (d.min() > 0.25 and np.all(np.abs(d - P.rho0) > 0.02)
                and np.all(np.abs(d - 0.1 - P.rho0) > 0.02) and abs(g - P.d0) > 0.02):
            pts.append(q)
    return pts


@pytest.mark.parametrize('radius', [0.0, 0.1])
def test_traditional_force_is_minus_gradient(radius):
    for q in random_points(200):
        f = traditional_forces(q, GOAL, OBSTACLES, P.k_att, P.k_rep, P.rho0, radius).total
        g = grad_fd(lambda x: traditional_potential(x, GOAL, OBSTACLES, P.k_att, P.k_rep,
                                                    P.rho0, radius), q)
        np.testing.assert_allclose(f, -g, rtol=1e-5, atol=1e-4)


@pytest.mark.parametrize('n', [0.0, 1.0, 2.0, 3.0])
def test_improved_force_is_minus_gradient(n):
    p = ApfParams(repulsion_fade_exponent=n)
    checked_inside = 0
    for q in random_points(300, lo=-1.0, hi=3.0):
        for target in (GOAL, GOAL + np.array([3.0, -3.0, 0.0])):
            f = improved_forces(q, target, GOAL, OBSTACLES, p, 0.1).total
            g = grad_fd(lambda x: improved_potential(x, target, GOAL, OBSTACLES, p, 0.1), q)
            np.testing.assert_allclose(f, -g, rtol=1e-5, atol=1e-4)
        checked_inside += np.linalg.norm(q - GOAL) < p.d0
    assert checked_inside > 50      # the cone attraction and the fade were exercised


def test_repulsion_points_away_from_obstacle_eq16_sign():
    q = np.array([0.5, 0.0, 0.0])
    f = repulsive_force(q, np.zeros((1, 3)), 5.0, 1.0)
    assert f[0] > 0 and abs(f[1]) < 1e-12 and abs(f[2]) < 1e-12
    # k_rep (1/rho - 1/rho0) / rho^2 = 5 * (2 - 1) / 0.25
    assert f[0] == pytest.approx(20.0)
    assert np.allclose(repulsive_force(np.array([1.5, 0, 0]), np.zeros((1, 3)), 5.0, 1.0), 0)


@given(st.floats(0.01, 2.99), st.floats(-np.pi, np.pi), st.floats(-1.0, 1.0))
@settings(max_examples=200, deadline=None)
def test_attraction_is_constant_magnitude_inside_d0(r, a, z):
    d = np.array([np.cos(a), np.sin(a), z])
    d /= np.linalg.norm(d)
    q = GOAL + r * d
    f = improved_attraction(q, GOAL, P.k_att, P.d0)
    assert np.linalg.norm(f) == pytest.approx(P.k_att * P.d0)
    assert np.dot(f, -d) == pytest.approx(P.k_att * P.d0)


def test_attraction_matches_eq15_outside_d0_and_is_continuous():
    q = GOAL + np.array([4.0, 0.0, 0.0])
    np.testing.assert_allclose(improved_attraction(q, GOAL, 15.0, 3.0), -15.0 * (q - GOAL))
    inner = improved_attraction(GOAL + np.array([3.0 - 1e-9, 0, 0]), GOAL, 15.0, 3.0)
    outer = improved_attraction(GOAL + np.array([3.0 + 1e-9, 0, 0]), GOAL, 15.0, 3.0)
    np.testing.assert_allclose(inner, outer, atol=1e-6)


def test_fade_vanishes_at_goal_and_is_one_outside_d0():
    assert fade(GOAL, GOAL, 3.0, 2.0)[0] == 0.0
    assert fade(GOAL + [3.5, 0, 0], GOAL, 3.0, 2.0)[0] == 1.0
    assert fade(GOAL + [1.5, 0, 0], GOAL, 3.0, 2.0)[0] == pytest.approx(0.25)


def test_goal_beside_obstacle_is_minimum_of_improved_field_not_traditional():
    # the goal beside an obstacle: obstacle 0.3 m from the goal; the constant pull 45 < push
    # 130.
    goal = np.zeros(3)
    obstacle = np.array([[0.3, 0.0, 0.0]])
    p = ApfParams()
    q = np.array([-0.05, 0.0, 0.0])        # just short of the goal, obstacle beyond it
    trad = traditional_forces(q, goal, obstacle, p.k_att, p.k_rep, p.rho0)
    assert trad.total[0] < 0               # traditional: pushed away from the goal
    assert np.linalg.norm(improved_attraction(q, goal, p.k_att, p.d0)) == pytest.approx(45)
    imp_no_fade = improved_forces(q, goal, goal, obstacle,
                                  ApfParams(repulsion_fade_exponent=0.0))
    assert imp_no_fade.total[0] < 0        # the paper's fix alone is not enough
    imp = improved_forces(q, goal, goal, obstacle, p)
    assert imp.total[0] > 0                # with the fade the robot is pulled onto it
