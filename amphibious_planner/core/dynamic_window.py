"""
Dynamic window (paper section 4.2; Fox, Burgard & Thrun 1997), vectorised over candidates.

Flow of one call to :func:`plan_window`:

1. the window V_m ∩ V_a (eqs. 20-21): speeds reachable within one control period under
   the active acceleration limits, inside the medium's velocity limits;
2. a grid of (v, omega, v_z) candidates across it (v_z only under water);
3. rollouts with the motion model of eq. 19, all candidates at once, (K, T, 3);
4. exact collision flags and clearances of every rollout point (:mod:`clearance`);
5. V_d (eq. 22): a candidate is admissible only if it can brake to a stop within the
   free path before its first collision, v^2/(2 b) <= dist(v, omega);
6. the evaluation G = a*heading + b*dist + c*velocity (eq. 23) by the critics of
   :mod:`critics`, each term normalised over the admissible set (Fox 1997); inside the
   safety margin the escape critics instead.

Eq. 19 as printed has a slip in its y line ("v y_{t-dt} + dt cos beta"); the model used
is the unicycle with heave that eq. 19 describes: x += v dt cos(theta), y += v dt sin(theta),
z += v_z dt, theta += omega dt.  Eq. 22's bound on omega, omega <= sqrt(2 dist
omega_b), mixes metres into an angular rate; rotating in place cannot bring a disc robot
into contact, so only the translational braking bound is imposed (docs/paper.md).
"""

from dataclasses import dataclass, replace
import math
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from .clearance import rollout_clearance
from .critics import (Critic, escape_critics, ESCAPE_STEP, moved_distance,
                      standard_critics, Trajectories)
from .dynamics import DynamicLimits
from .frames import wrap_angle
from .obstacles import ObstacleSet
from .parameters import DWA_SPECS, OFFLINE_SPECS, spec_defaults


@dataclass(frozen=True)
@spec_defaults(DWA_SPECS + OFFLINE_SPECS, 'dwa.')
class DwaParams:
    """Sampling, horizon and evaluation weights; see :data:`parameters.DWA_SPECS`."""

    v_samples: int
    w_samples: int
    v_samples_3d: int
    w_samples_3d: int
    vz_samples: int
    horizon_s: float
    rollout_dt: float
    heading_weight: float
    distance_weight: float
    velocity_weight: float
    clearance_cap: float
    lookahead: float
    grid_resolution_2d: float
    grid_resolution_3d: float
    safety_margin: float
    exact_clearance: bool
    remember_obstacles: bool
    window_from_command: bool
    drift_time_constant: float
    drift_max_speed: float


@dataclass(frozen=True)
class RobotState:
    """
    Pose and body-frame velocity: position (3,) m, yaw rad, v m/s, w rad/s, vz m/s.

    ``sway`` is the body's lateral speed, m/s (odometry's ``linear.y``): a fish cannot
    command it, so under water it measures the current (:mod:`drift`).
    """

    position: np.ndarray
    yaw: float
    v: float = 0.0
    w: float = 0.0
    vz: float = 0.0
    sway: float = 0.0


@dataclass(frozen=True)
class Window:
    """The velocity window V_m ∩ V_a: closed intervals per command axis."""

    v: tuple
    w: tuple
    vz: tuple


@dataclass(frozen=True)
class WindowResult:
    """
    Everything one dynamic-window evaluation produced (for commands, debugging, markers).

    ``command`` is (3,) [v, omega, v_z]; ``index`` the chosen candidate or -1 when no
    candidate was admissible (then ``command`` brakes).  Arrays are per candidate (K,);
    ``terms`` holds each critic's raw scores by its name, ``critics`` names the set that
    scored (``eq23`` or ``escape``: :mod:`critics`).
    """

    command: np.ndarray
    index: int
    window: Window
    commands: np.ndarray
    positions: np.ndarray
    yaws: np.ndarray
    admissible: np.ndarray
    scores: np.ndarray
    terms: Dict[str, np.ndarray]
    free_distance: np.ndarray
    critics: str


# ----------------------------------------------------------------------------- window
def _interval(current: float, lo_lim: float, hi_lim: float, dec: float, acc: float,
              dt: float) -> tuple:
    """
    Intersect [current - dec*dt, current + acc*dt] with [lo_lim, hi_lim].

    When they do not meet (the limits just shrank below the current speed) the limits
    win: the interval collapses onto the limit nearest to the reachable range, so a
    command never leaves the active limits.
    """
    lo = max(lo_lim, current - dec * dt)
    hi = min(hi_lim, current + acc * dt)
    if lo > hi:
        edge = hi_lim if current - dec * dt > hi_lim else lo_lim
        return (edge, edge)
    return (lo, hi)


def dynamic_window(state: RobotState, limits: DynamicLimits, dt: float,
                   planar: bool, command: Optional[np.ndarray] = None) -> Window:
    """
    V_m ∩ V_a (eqs. 20-21) for one control period ``dt``.

    Surge decelerates at ``max_decel`` and accelerates at ``max_accel``; yaw rate and
    heave change at most by their acceleration times ``dt`` either way.  On land
    (``planar``) the heave interval is [0, 0].

    :param command: the last command sent, (3,), or None.  Given, each interval spans
        what both the measured velocity and that command reach in ``dt``: a robot whose
        low-level controller lags its setpoint (a fin that sticks at a slow turn on the
        ground) is not held at the slow rates it measures, which a window around the
        measurement alone would ask for again and again.
    """
    def axis(current, lo, hi, dec, acc, k):
        iv = _interval(current, lo, hi, dec, acc, dt)
        if command is None:
            return iv
        other = _interval(float(command[k]), lo, hi, dec, acc, dt)
        return (min(iv[0], other[0]), max(iv[1], other[1]))

    v = axis(state.v, limits.min_speed, limits.max_speed, limits.max_decel,
             limits.max_accel, 0)
    w = axis(state.w, -limits.max_yaw_rate, limits.max_yaw_rate, limits.max_yaw_accel,
             limits.max_yaw_accel, 1)
    if planar or limits.max_heave_speed <= 0.0:
        vz = (0.0, 0.0)
    else:
        vz = axis(state.vz, -limits.max_heave_speed, limits.max_heave_speed,
                  limits.max_heave_accel, limits.max_heave_accel, 2)
    return Window(v, w, vz)


def sample_axes(window: Window, params: DwaParams, planar: bool) -> tuple:
    """
    Sample each command axis across the window, both ends included.

    :return: (vs, ws, vzs), 1-D arrays; the candidates are their grid.
    """
    def axis(iv, n):
        return np.array([iv[0]]) if iv[1] - iv[0] < 1e-12 else np.linspace(iv[0], iv[1], n)

    if planar:
        return (axis(window.v, params.v_samples), axis(window.w, params.w_samples),
                np.array([0.0]))
    return (axis(window.v, params.v_samples_3d), axis(window.w, params.w_samples_3d),
            axis(window.vz, params.vz_samples))


def sample_window(window: Window, params: DwaParams, planar: bool) -> np.ndarray:
    """
    Sample a grid of candidates across the window, both ends of every axis included.

    :return: (K, 3) [v, omega, v_z], v slowest and v_z fastest varying.
    """
    return _grid(sample_axes(window, params, planar))


def _grid(axes: tuple) -> np.ndarray:
    """Every combination of the axes' values, (K, 3), the last axis fastest varying."""
    vs, ws, vzs = axes
    out = np.empty((len(vs), len(ws), len(vzs), 3))
    out[..., 0] = np.asarray(vs, float)[:, None, None]
    out[..., 1] = np.asarray(ws, float)[None, :, None]
    out[..., 2] = vzs
    return out.reshape(-1, 3)


# ----------------------------------------------------------------------------- rollouts
def _ramp(current: float, target: np.ndarray, up: float, down: float,
          t: np.ndarray) -> np.ndarray:
    """Velocity profile from ``current`` to each target at the given rates; (K, T)."""
    delta = target[:, None] - current
    rate = np.where(np.abs(target[:, None]) >= abs(current), up, down)
    rate = np.where(np.sign(target[:, None]) * np.sign(current) < 0, down, rate)
    return current + np.sign(delta) * np.minimum(np.abs(delta), rate * t[None, :])


def _profiles(state: RobotState, v: np.ndarray, w: np.ndarray, vz: np.ndarray,
              steps: int, dt: float, limits: Optional[DynamicLimits]):
    """Velocity profiles (rows of ``v``, ``w``, ``vz`` targets), each (n, T)."""
    if limits is None:
        return tuple(np.repeat(c[:, None], steps, axis=1) for c in (v, w, vz))
    t = dt * np.arange(1, steps + 1, dtype=float)
    return (_ramp(state.v, v, limits.max_accel, limits.max_decel, t),
            _ramp(state.w, w, limits.max_yaw_accel, limits.max_yaw_accel, t),
            _ramp(state.vz, vz, limits.max_heave_accel, limits.max_heave_accel, t))


def _yaws(state: RobotState, w: np.ndarray, dt: float):
    """Yaw after each step and the heading during it, from yaw-rate profiles (n, T)."""
    yaw = state.yaw + np.cumsum(w * dt, axis=1)
    heading = np.concatenate([np.full((len(w), 1), state.yaw), yaw[:, :-1]], axis=1)
    return yaw, heading


def rollout_axes(state: RobotState, axes: tuple, horizon_s: float, dt: float,
                 limits: Optional[DynamicLimits] = None):
    """
    :func:`rollout` of the grid of ``axes`` (:func:`sample_axes`), computed per axis.

    The surge profile depends on v alone, yaw on omega alone, depth on v_z alone, and x, y
    on (v, omega): each is computed once per distinct value (water, 10 x 11 x 5: 110
    instead of 550 horizontal tracks) and broadcast.  With ``limits`` the velocities ramp
    from the current ones to each candidate at the acceleration / braking limits (as a
    real robot does); without, the candidate is held from the first step (textbook DWA).

    :return: (positions (K, T, 3) metres, yaws (K, T) rad) at t = dt, 2 dt, ..., T dt, the
        candidates in :func:`sample_window`'s order.
    """
    vs, ws, vzs = (np.asarray(a, dtype=float) for a in axes)
    steps = max(1, int(round(horizon_s / dt)))
    v, w, vz = _profiles(state, vs, ws, vzs, steps, dt, limits)
    yaw, heading = _yaws(state, w, dt)
    step = (v * dt)[:, None, :]
    nv, nw, nz = len(vs), len(ws), len(vzs)
    # coordinate-major storage: each coordinate of all rollouts is one contiguous block,
    # which is how rollout_clearance reads them; positions is a (K, T, 3) view of it
    buf = np.empty((3, nv, nw, nz, steps))
    buf[0] = (state.position[0] + np.cumsum(step * np.cos(heading), axis=2))[:, :, None]
    buf[1] = (state.position[1] + np.cumsum(step * np.sin(heading), axis=2))[:, :, None]
    buf[2] = state.position[2] + np.cumsum(vz * dt, axis=1)
    yaws = np.broadcast_to(yaw[None, :, None, :], (nv, nw, nz, steps))
    return (buf.reshape(3, -1, steps).transpose(1, 2, 0), yaws.reshape(-1, steps))


def follow_floor(positions: np.ndarray, floor, offset: float, shared: int = 1) -> None:
    """
    Lift rollouts that would go below the bottom onto it, in place; (K, T, 3) metres.

    A fish that sinks or dives onto the bottom rests on it and, driving on, follows it:
    each step's height is the larger of the rollout's own change from the last step and
    the floor there plus ``offset`` (z'_t = max(z'_{t-1} + dz_t, F_t + offset)), which is
    z_t + max(0, running max over s <= t of (F_s + offset - z_s)).  Unknown floor (-inf)
    lifts nothing.

    :param shared: runs of this many consecutive rollouts have the same horizontal track
        (:func:`rollout_axes`: one per heave sample), so the floor is read once per run.
    """
    z = positions[:, :, 2]
    under = floor.height_at(positions[::shared, :, 0], positions[::shared, :, 1])
    if shared > 1:
        under = np.repeat(under, shared, axis=0)
    lift = under + offset - z
    np.maximum.accumulate(lift, axis=1, out=lift)
    np.maximum(lift, 0.0, out=lift)
    positions[:, :, 2] = z + lift


# ----------------------------------------------------------------------------- V_d
def free_distance(collision: np.ndarray, commands: np.ndarray, dt: float) -> np.ndarray:
    """
    Path length each rollout covers before its first colliding point (inf if none).

    :return: (K,) metres.
    """
    speed = np.hypot(commands[:, 0], commands[:, 2])
    hit = collision.any(axis=1)
    first = np.argmax(collision, axis=1)
    return np.where(hit, speed * first * dt, np.inf)


def braking_admissible(commands: np.ndarray, free: np.ndarray,
                       limits: DynamicLimits) -> np.ndarray:
    """V_d: the stopping distances of surge and heave fit in the free path; (K,) bool."""
    v = np.abs(commands[:, 0])
    vz = np.abs(commands[:, 2])
    stop = v * v / (2.0 * max(limits.max_decel, 1e-9))
    stop = stop + np.where(vz > 0.0, vz * vz / (2.0 * max(limits.max_heave_accel, 1e-9)), 0.0)
    return stop <= free


# ----------------------------------------------------------------------------- choice
def plan_window(state: RobotState, limits: DynamicLimits, obstacles: ObstacleSet,
                target: np.ndarray, params: DwaParams, dt: float, radius: float,
                planar: bool, arrive_radius: float = 0.0, floor=None,
                floor_offset: float = 0.0, drift: Optional[np.ndarray] = None,
                last_command: Optional[np.ndarray] = None,
                extra_critics: Sequence[Tuple[float, Critic]] = ()) -> WindowResult:
    """
    Choose the command for one control period.

    :param state: current pose and velocity (planning frame).
    :param limits: the active limit set.
    :param obstacles: this cycle's obstacle set (planning frame).
    :param target: (3,) the heading target point.
    :param dt: control period, s (the window is what can be reached in it).
    :param radius: robot radius, m.
    :param planar: True on land.
    :param arrive_radius: rollouts passing this close to ``target`` score full heading.
    :param floor: under water, the seen bottom (:class:`terrain.FloorGrid`) or None:
        rollouts are kept ``floor_offset`` above it (:func:`follow_floor`).
    :param drift: under water, the estimated current (3,) m/s (:mod:`drift`) or None:
        every rollout is carried along by it, and the heading term scores the motion
        over the ground.
    :param last_command: the command of the cycle before, or None: with
        ``dwa.window_from_command`` the window also spans what it reaches
        (:func:`dynamic_window`).
    :param extra_critics: (weight, critic) pairs scored after eq. 23's, in both critic
        sets (:mod:`critics`); a critic that rejects a candidate makes it inadmissible.
    """
    if planar and state.vz != 0.0:
        # The plan on land is flat: a measured vertical speed (the body bobbing on its
        # legs, a bump) is no heave the rollouts may carry.  With no heave acceleration on
        # land it would never ramp out, and 3 s of a few mm/s sink a turn on the spot by
        # a centimetre: escape mode would no longer see it as one.
        state = replace(state, vz=0.0)
    window = dynamic_window(state, limits, dt, planar,
                            last_command if params.window_from_command else None)
    axes = sample_axes(window, params, planar)
    commands = _grid(axes)
    drift = None if planar else drift
    positions, yaws = _rollouts(state, axes, params, limits, drift,
                                None if planar else floor, floor_offset)
    res = params.grid_resolution_2d if planar else params.grid_resolution_3d
    # Inside the margin already (noise, a moving obstacle, a lagging robot): escape mode
    # (critics.EscapeCritic); nothing may get closer than now.
    here = float(obstacles.distance(state.position[None])[0]) - radius
    escape = here < params.safety_margin
    margin = here - ESCAPE_STEP if escape else params.safety_margin
    rc = rollout_clearance(positions, obstacles, radius, res, margin,
                           params.clearance_cap, planar, params.exact_clearance)
    free = free_distance(rc.collision, commands, params.rollout_dt)
    admissible = braking_admissible(commands, free, limits)
    # the reach only serves the heading critic's arrival test (an arrive_radius)
    reach = rollout_reach(state, axes, planar, positions.shape[1] * params.rollout_dt,
                          drift) if arrive_radius > 0.0 else np.inf
    traj = Trajectories(commands, positions, yaws, rc.clearance, state, target, limits,
                        planar, reach, drift)
    critics = escape_critics(params, here, arrive_radius, extra_critics) if escape \
        else standard_critics(params, arrive_radius, extra_critics)
    allowed = critics.admit(traj)
    if allowed is not None:
        admissible &= allowed
    spot = None
    if escape and admissible.any() and (moved_distance(traj)[admissible] < ESCAPE_STEP).all():
        spot = _turn_to_escape(state, yaws, admissible, obstacles, radius)
    terms: Dict[str, np.ndarray] = {}
    scores = np.where(admissible, critics.score(traj, admissible, terms), -np.inf)

    if spot is not None:
        index = spot
        command = commands[index].copy()
    elif admissible.any():
        index = int(np.argmax(scores))
        command = commands[index].copy()
    else:
        index = -1
        command = braking_command(state, window, target, planar)
    return WindowResult(command, index, window, commands, positions, yaws, admissible,
                        scores, terms, free, critics.name)


def _rollouts(state: RobotState, axes: tuple, params: DwaParams, limits: DynamicLimits,
              drift: Optional[np.ndarray], floor, floor_offset: float):
    """Roll the candidates out (:func:`rollout_axes`), carried by ``drift``, above ``floor``."""
    positions, yaws = rollout_axes(state, axes, params.horizon_s, params.rollout_dt, limits)
    if drift is not None:
        t = params.rollout_dt * np.arange(1, positions.shape[1] + 1, dtype=float)
        for d in range(3):      # per coordinate: each is one block (rollout_axes)
            positions[:, :, d] += drift[d] * t[None, :]
    if floor is not None:
        follow_floor(positions, floor, floor_offset, shared=len(axes[2]))
    return positions, yaws


def rollout_reach(state: RobotState, axes: tuple, planar: bool, duration: float,
                  drift: Optional[np.ndarray] = None) -> float:
    """
    Return a bound on how far any rollout point lies from the start, m.

    A ramped speed lies between the current one and the candidate's, so no rollout point
    is farther from the start than ``duration`` times the largest of them (plus the
    drift's speed).
    """
    v = max(abs(state.v), float(np.abs(axes[0]).max()))
    vz = 0.0 if planar else max(abs(state.vz), float(np.abs(axes[2]).max()))
    carried = 0.0 if drift is None else float(np.linalg.norm(drift))
    return duration * (math.hypot(v, vz) + carried)


def _turn_to_escape(state: RobotState, yaws: np.ndarray, admissible: np.ndarray,
                    obstacles: ObstacleSet, radius: float) -> int:
    """
    Pick the admissible turn on the spot that faces the way out fastest.

    Inside the margin with every forward candidate getting closer, only turns are left,
    and they all end where the robot is: the scores cannot tell them apart and a turn
    toward the heading target (often the way in) would hold the robot there for good.
    The way out is the bearing, of 16 around the robot, with the most clearance 0.1 m
    out (planar: a robot that cannot back up gets there by turning first).
    """
    ang = np.linspace(-np.pi, np.pi, 16, endpoint=False)
    probe = np.repeat(np.asarray(state.position, float)[None, :], len(ang), axis=0)
    probe[:, 0] += 0.1 * np.cos(ang)
    probe[:, 1] += 0.1 * np.sin(ang)
    out = float(ang[int(np.argmax(obstacles.distance(probe)))])
    err = np.abs(wrap_angle(out - yaws[:, -1]))
    return int(np.argmin(np.where(admissible, err, np.inf)))


def braking_command(state: RobotState, window: Window, target: np.ndarray,
                    planar: bool) -> np.ndarray:
    """
    Brake as hard as the window allows and turn toward the target on the spot.

    Used when no candidate is admissible (a disc robot cannot collide by rotating).
    """
    v = window.v[0] if window.v[0] >= 0.0 else min(0.0, window.v[1])
    bearing = np.arctan2(target[1] - state.position[1], target[0] - state.position[0])
    err = wrap_angle(bearing - state.yaw)
    w = window.w[1] if err > 0.0 else window.w[0]
    vz = 0.0 if planar else float(np.clip(0.0, window.vz[0], window.vz[1]))
    return np.array([v, float(w), vz])
