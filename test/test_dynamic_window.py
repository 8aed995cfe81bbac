"""Dynamic window properties: V_m ∩ V_a ∩ V_d, braking safety, exact clearance flags."""

from amphibious_planner.core.clearance import rollout_clearance
from amphibious_planner.core.critics import reference_speed
from amphibious_planner.core.dynamic_window import (_profiles, _yaws, DwaParams,
                                                    dynamic_window, plan_window, RobotState,
                                                    rollout_axes, rollout_reach, sample_axes,
                                                    sample_window)
from amphibious_planner.core.dynamics import DynamicLimits
from amphibious_planner.core.frames import wrap_angle
from amphibious_planner.core.obstacles import ObstacleSet
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest


def rollout(state, commands, horizon_s, dt, limits=None):
    """Eq. 19 candidate by candidate: the reference rollout_axes must agree with."""
    steps = max(1, int(round(horizon_s / dt)))
    v, w, vz = _profiles(state, commands[:, 0], commands[:, 1], commands[:, 2], steps, dt,
                         limits)
    yaw, heading = _yaws(state, w, dt)
    pos = np.empty((len(commands), steps, 3))
    pos[:, :, 0] = state.position[0] + np.cumsum(v * dt * np.cos(heading), axis=1)
    pos[:, :, 1] = state.position[1] + np.cumsum(v * dt * np.sin(heading), axis=1)
    pos[:, :, 2] = state.position[2] + np.cumsum(vz * dt, axis=1)
    return pos, yaw


DT = 0.1
FAST = DwaParams(v_samples=7, w_samples=7, v_samples_3d=5, w_samples_3d=5, vz_samples=3,
                 horizon_s=2.0)

limits_st = st.builds(
    DynamicLimits,
    max_speed=st.floats(0.05, 1.0), min_speed=st.floats(-0.2, 0.0),
    max_yaw_rate=st.floats(0.05, 1.5), max_accel=st.floats(0.02, 2.0),
    max_decel=st.floats(0.02, 2.0), max_yaw_accel=st.floats(0.02, 3.0),
    max_heave_speed=st.floats(0.0, 0.3), max_heave_accel=st.floats(0.02, 1.0))


def state_st(limits_scale=1.5):
    return st.builds(RobotState, position=st.just(np.zeros(3)),
                     yaw=st.floats(-np.pi, np.pi), v=st.floats(-0.3, limits_scale),
                     w=st.floats(-2.0, 2.0), vz=st.floats(-0.4, 0.4))


def brute_clearance(points, obstacles, radius):
    d = np.linalg.norm(points[:, None, :] - obstacles[None, :, :], axis=2)
    return d.min(axis=1) - radius


@given(state_st(), limits_st, st.booleans())
@settings(max_examples=400, deadline=None)
def test_every_candidate_is_in_vm_and_va(state, limits, planar):
    win = dynamic_window(state, limits, DT, planar)
    cands = sample_window(win, DwaParams(), planar)
    v, w, vz = cands[:, 0], cands[:, 1], cands[:, 2]
    eps = 1e-9
    # V_m: always inside the active limits
    assert np.all(v >= limits.min_speed - eps) and np.all(v <= limits.max_speed + eps)
    assert np.all(np.abs(w) <= limits.max_yaw_rate + eps)
    assert np.all(np.abs(vz) <= (0.0 if planar else limits.max_heave_speed) + eps)
    # V_a: reachable in one period, unless the current velocity is outside V_m (then the
    # window collapses onto the nearest limit, which wins)
    if limits.min_speed <= state.v <= limits.max_speed:
        assert np.all(v >= state.v - limits.max_decel * DT - eps)
        assert np.all(v <= state.v + limits.max_accel * DT + eps)
    if abs(state.w) <= limits.max_yaw_rate:
        assert np.all(np.abs(w - state.w) <= limits.max_yaw_accel * DT + eps)
    if not planar and abs(state.vz) <= limits.max_heave_speed:
        assert np.all(np.abs(vz - state.vz) <= limits.max_heave_accel * DT + eps)


def scene(seed, planar, n=120):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-2.5, 2.5, (n, 3))
    if planar:
        pts[:, 2] = 0.0
    keep = np.linalg.norm(pts, axis=1) > 0.45       # the robot starts free
    return pts[keep]


@given(st.integers(0, 10_000), st.booleans(), st.floats(0.0, 1.0), st.floats(-np.pi, np.pi))
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_admissible_candidates_can_brake_before_first_collision(seed, planar, speed, yaw):
    limits = DynamicLimits.for_medium('land' if planar else 'water')
    pts = scene(seed, planar)
    obs = ObstacleSet(pts, 0.05, 0.15)
    state = RobotState(np.zeros(3), yaw, speed * limits.max_speed, 0.0, 0.0)
    res = plan_window(state, limits, obs, np.array([3.0, 1.0, -0.5 * (not planar)]), FAST,
                      DT, 0.3, planar)
    margin = FAST.safety_margin
    for k in np.flatnonzero(res.admissible):
        c = brute_clearance(res.positions[k], obs.points, 0.3)
        hit = np.flatnonzero(c < margin)
        speed_k = np.hypot(res.commands[k, 0], res.commands[k, 2])
        free = np.inf if len(hit) == 0 else speed_k * hit[0] * FAST.rollout_dt
        stop = res.commands[k, 0] ** 2 / (2 * limits.max_decel)
        if res.commands[k, 2] != 0:
            stop += res.commands[k, 2] ** 2 / (2 * limits.max_heave_accel)
        assert stop <= free + 1e-9


@given(st.integers(0, 10_000), st.booleans(), st.floats(0.0, 1.0))
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_chosen_command_never_leads_into_obstacle_within_stopping_distance(seed, planar,
                                                                           speed):
    limits = DynamicLimits.for_medium('land' if planar else 'water')
    pts = scene(seed, planar, n=200)
    obs = ObstacleSet(pts, 0.05, 0.15)
    state = RobotState(np.zeros(3), 0.0, speed * limits.max_speed, 0.0, 0.0)
    res = plan_window(state, limits, obs, np.array([3.0, 0.0, 0.0]), FAST, DT, 0.3, planar)
    cmd = res.command
    assert limits.contains(*cmd)
    if res.index < 0:
        assert cmd[0] <= max(state.v, 0.0)           # braking, never speeding up
        return
    path = res.positions[res.index]
    seg = np.linalg.norm(np.diff(np.vstack([state.position, path]), axis=0), axis=1)
    s = np.cumsum(seg)
    stop = cmd[0] ** 2 / (2 * limits.max_decel) + abs(cmd[0]) * DT
    inside = path[s <= stop + 1e-9]
    if len(inside):
        assert brute_clearance(inside, obs.points, 0.3).min() >= 0.0


@given(st.integers(0, 10_000), st.booleans())
@settings(max_examples=100, deadline=None)
def test_rollout_clearance_collision_flags_are_exact(seed, planar):
    rng = np.random.default_rng(seed)
    pts = scene(seed, planar, n=int(rng.integers(5, 300)))
    obs = ObstacleSet(pts, 0.05, 0.15)
    limits = DynamicLimits.for_medium('land' if planar else 'water')
    state = RobotState(np.zeros(3), float(rng.uniform(-3, 3)), 0.1, 0.0, 0.0)
    cands = sample_window(dynamic_window(state, limits, DT, planar), FAST, planar)
    pos, _ = rollout(state, cands, 3.0, 0.1, limits)
    res = 0.025 if planar else 0.05
    rc = rollout_clearance(pos, obs, 0.3, res, 0.05, 1.0, planar)
    exact = brute_clearance(pos.reshape(-1, 3), obs.points, 0.3).reshape(pos.shape[:2])
    np.testing.assert_array_equal(rc.collision, exact < 0.05)
    # scoring clearance: within half a cell diagonal of exact (capped)
    tol = 0.5 * res * np.sqrt(2 if planar else 3) + 1e-9
    assert np.all(np.abs(rc.clearance - np.minimum(exact, 1.0)) <= tol)


def test_rollout_follows_eq19_unicycle():
    state = RobotState(np.array([1.0, 2.0, -0.5]), 0.3)
    pos, yaw = rollout(state, np.array([[0.2, 0.0, -0.1]]), 1.0, 0.1)
    np.testing.assert_allclose(pos[0, -1], [1 + 0.2 * np.cos(0.3), 2 + 0.2 * np.sin(0.3),
                                            -0.6])
    pos, yaw = rollout(state, np.array([[0.0, 0.5, 0.0]]), 1.0, 0.1)
    np.testing.assert_allclose(pos[0, -1], state.position)
    assert yaw[0, -1] == pytest.approx(0.8)


@given(state_st(), limits_st, st.booleans(), st.booleans())
@settings(max_examples=300, deadline=None)
def test_rollout_per_axis_is_the_same_numbers_as_per_candidate(state, limits, planar, ramp):
    # plan_window rolls out per axis; the decisions must be those of the plain rollout
    win = dynamic_window(state, limits, DT, planar)
    axes = sample_axes(win, FAST, planar)
    lim = limits if ramp else None
    pos, yaw = rollout(state, sample_window(win, FAST, planar), 2.0, 0.1, lim)
    pos_a, yaw_a = rollout_axes(state, axes, 2.0, 0.1, lim)
    assert np.array_equal(pos, pos_a) and np.array_equal(yaw, yaw_a)


@given(state_st(), limits_st, st.booleans())
@settings(max_examples=300, deadline=None)
def test_no_rollout_point_lies_beyond_the_reach_the_heading_critic_skips_by(
        state, limits, planar):
    win = dynamic_window(state, limits, DT, planar)
    axes = sample_axes(win, FAST, planar)
    pos, _ = rollout_axes(state, axes, 2.0, 0.1, limits)
    reach = rollout_reach(state, axes, planar, 2.0)
    off = pos - state.position
    if planar:      # the plan on land is flat (plan_window drops a measured heave)
        off = off[:, :, :2]
    assert np.linalg.norm(off, axis=2).max() <= reach + 1e-9


def test_rollout_ramps_speed_under_acceleration_limit():
    lim = DynamicLimits.for_medium('land')
    state = RobotState(np.zeros(3), 0.0, 0.0)
    pos, _ = rollout(state, np.array([[lim.max_speed, 0.0, 0.0]]), 3.0, 0.1, lim)
    step = np.diff(np.concatenate([[0.0], pos[0, :, 0]])) / 0.1
    assert step[0] == pytest.approx(lim.max_accel * 0.1)
    assert np.all(np.diff(step) >= -1e-12) and step[-1] == pytest.approx(lim.max_speed)


def test_reference_speed_slows_for_turns_and_dives():
    lim = DynamicLimits.for_medium('water')
    ahead = RobotState(np.zeros(3), 0.0)
    assert reference_speed(ahead, np.array([5.0, 0.0, 0.0]), lim, False) == lim.max_speed
    assert reference_speed(ahead, np.array([0.0, 0.5, 0.0]), lim, False) < 0.1
    assert reference_speed(ahead, np.array([0.5, 0.0, -1.5]), lim, False) == \
        pytest.approx(lim.max_heave_speed * 0.5 / 1.5)


def test_escape_mode_lets_robot_leave_the_margin():
    lim = DynamicLimits.for_medium('land')
    wall = np.stack([np.full(81, 0.33), np.linspace(-2, 2, 81), np.zeros(81)], axis=1)
    obs = ObstacleSet(wall, 0.05, 0.15)
    state = RobotState(np.zeros(3), np.pi, 0.0)       # 1 cm inside the 5 cm margin
    res = plan_window(state, lim, obs, np.array([-3.0, 0.0, 0.0]), DwaParams(), DT, 0.3, True)
    assert res.index >= 0 and res.command[0] > 0.0    # drives away from the wall
    state = RobotState(np.zeros(3), 0.0, 0.0)         # facing the wall
    res = plan_window(state, lim, obs, np.array([3.0, 0.0, 0.0]), DwaParams(), DT, 0.3, True)
    assert res.command[0] == pytest.approx(0.0, abs=1e-9)    # may only turn on the spot


def test_escape_mode_turns_toward_the_way_out_not_the_target():
    # Inside the margin, facing the wall with the target beyond it: only turns on the spot
    # are admissible and they all end where the robot is.  Ranking them by the target's
    # bearing held a BARN robot still for 80 s; it must turn away and drive out.
    lim = DynamicLimits.for_medium('land')
    wall = np.stack([np.full(81, 0.34), np.linspace(-2, 2, 81), np.zeros(81)], axis=1)
    obs = ObstacleSet(wall, 0.05, 0.15)
    target = np.array([3.0, 0.3, 0.0])
    pos, yaw, v, w = np.zeros(3), 0.1, 0.0, 0.0
    for _ in range(600):                              # 60 s
        res = plan_window(RobotState(pos, yaw, v, w), lim, obs, target, DwaParams(), DT,
                          0.3, True)
        v, w = float(res.command[0]), float(res.command[1])
        yaw += w * DT
        pos = pos + v * DT * np.array([np.cos(yaw), np.sin(yaw), 0.0])
        if float(obs.distance(pos[None])[0]) - 0.3 >= DwaParams().safety_margin:
            break
    assert float(obs.distance(pos[None])[0]) - 0.3 >= DwaParams().safety_margin


def test_on_land_a_measured_vertical_speed_does_not_stop_the_escape():
    # The MuJoCo fish bobs on its legs: odometry reports a few mm/s of vz on land.  Land
    # limits have no heave acceleration, so rollouts that carried it would sink 1 cm over
    # the horizon; inside the margin no turn on the spot was then one any more and the
    # robot braked for good (barn_062 in the robot profile, 125 s).
    lim = DynamicLimits.for_medium('land')
    wall = np.stack([np.full(81, 0.34), np.linspace(-2, 2, 81), np.zeros(81)], axis=1)
    obs = ObstacleSet(wall, 0.05, 0.15)
    target = np.array([3.0, 0.3, 0.0])
    for vz in (0.0, -0.0033, 0.004):
        res = plan_window(RobotState(np.zeros(3), 0.1, 0.0, 0.0, vz), lim, obs, target,
                          DwaParams(), DT, 0.3, True)
        assert res.index >= 0, vz
        assert np.all(res.positions[:, :, 2] == 0.0)
        assert res.command[0] == pytest.approx(0.0, abs=1e-9) and res.command[1] != 0.0


def test_empty_window_on_shrunk_limits_collapses_to_limit():
    lim = DynamicLimits.for_medium('land')
    state = RobotState(np.zeros(3), 0.0, v=0.23, w=0.31)   # still at water speed
    win = dynamic_window(state, lim, DT, True)
    assert win.v == (lim.max_speed, lim.max_speed)
    assert win.w == (lim.max_yaw_rate, lim.max_yaw_rate)


def _turn_with_stiction(params, steps=300):
    """Turn a robot on the spot toward a target behind it; its fins stick below 0.05 rad/s."""
    lim = DynamicLimits.for_medium('land')
    obs = ObstacleSet(np.array([[9.0, 9.0, 0.0]]), 0.05, 0.15)
    target = np.array([-0.6, 0.05, 0.0])               # behind, close: turn in place
    yaw, w, command = 0.0, 0.0, None
    for _ in range(steps):
        res = plan_window(RobotState(np.zeros(3), yaw, 0.0, w), lim, obs, target, params,
                          DT, 0.3, True, last_command=command)
        command = res.command
        w = float(command[1]) if abs(command[1]) >= 0.05 else 0.0   # static friction
        yaw += w * DT
    return abs(wrap_angle(np.arctan2(0.05, -0.6) - yaw))


def test_a_window_from_the_last_command_turns_a_robot_whose_fins_stick():
    # A window around the measured rate alone asks for 0.008 rad/s again and again: a
    # turn the sticking fins never make.  Spanning the last command too, the setpoint
    # ramps past the stiction and the robot faces the target.
    assert _turn_with_stiction(DwaParams(window_from_command=True)) < 0.3
    assert _turn_with_stiction(DwaParams(window_from_command=False)) > 2.5


@given(state_st(), limits_st, st.booleans(), st.floats(-0.5, 0.5), st.floats(-1.0, 1.0))
@settings(max_examples=300, deadline=None)
def test_a_window_with_the_last_command_spans_both_and_stays_in_the_limits(
        state, limits, planar, cv, cw):
    command = np.array([cv, cw, 0.5 * cv])
    win = dynamic_window(state, limits, DT, planar, command)
    own = dynamic_window(state, limits, DT, planar)
    for a, b in ((win.v, own.v), (win.w, own.w), (win.vz, own.vz)):
        assert a[0] <= b[0] + 1e-12 and a[1] >= b[1] - 1e-12
    assert limits.min_speed - 1e-9 <= win.v[0] <= win.v[1] <= limits.max_speed + 1e-9
    assert -limits.max_yaw_rate - 1e-9 <= win.w[0] <= win.w[1] <= limits.max_yaw_rate + 1e-9
    heave = 0.0 if planar else limits.max_heave_speed
    assert -heave - 1e-9 <= win.vz[0] <= win.vz[1] <= heave + 1e-9
    if limits.min_speed <= cv <= limits.max_speed:
        assert win.v[0] <= cv + 1e-12 <= win.v[1] + 2e-12
