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
6. the evaluation G = a*heading + b*dist + c*velocity (eq. 23), each term a separate
   function over all candidates and normalised over the admissible set (Fox 1997).

Eq. 19 as printed has a slip in its y line ("v y_{t-dt} + dt cos beta"); the model used
is the unicycle with heave that eq. 19 describes: x += v dt cos(theta), y += v dt sin(theta),
z += v_z dt, theta += omega dt.  Eq. 22's bound on omega, omega <= sqrt(2 dist
omega_b), mixes metres into an angular rate; rotating in place cannot bring a disc robot
into contact, so only the translational braking bound is imposed (documented in README).
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .clearance import rollout_clearance
from .dynamics import DynamicLimits
from .obstacles import ObstacleSet


@dataclass(frozen=True)
class DwaParams:
    """Sampling, horizon and evaluation weights; see :data:`parameters.DWA_SPECS`."""

    v_samples: int = 20
    w_samples: int = 21
    v_samples_3d: int = 10
    w_samples_3d: int = 11
    vz_samples: int = 5
    horizon_s: float = 3.0
    rollout_dt: float = 0.1
    heading_weight: float = 0.2
    distance_weight: float = 0.1
    velocity_weight: float = 0.1
    clearance_cap: float = 1.0
    lookahead: float = 1.0
    grid_resolution_2d: float = 0.025
    grid_resolution_3d: float = 0.05
    safety_margin: float = 0.05
    exact_clearance: bool = False


@dataclass(frozen=True)
class RobotState:
    """Pose and body-frame velocity: position (3,) m, yaw rad, v m/s, w rad/s, vz m/s."""

    position: np.ndarray
    yaw: float
    v: float = 0.0
    w: float = 0.0
    vz: float = 0.0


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
    candidate was admissible (then ``command`` brakes).  Arrays are per candidate (K,).
    """

    command: np.ndarray
    index: int
    window: Window
    commands: np.ndarray
    positions: np.ndarray
    yaws: np.ndarray
    admissible: np.ndarray
    scores: np.ndarray
    heading: np.ndarray
    clearance: np.ndarray
    velocity: np.ndarray
    free_distance: np.ndarray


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
                   planar: bool) -> Window:
    """
    V_m ∩ V_a (eqs. 20-21) for one control period ``dt``.

    Surge decelerates at ``max_decel`` and accelerates at ``max_accel``; yaw rate and
    heave change at most by their acceleration times ``dt`` either way.  On land
    (``planar``) the heave interval is [0, 0].
    """
    v = _interval(state.v, limits.min_speed, limits.max_speed, limits.max_decel,
                  limits.max_accel, dt)
    w = _interval(state.w, -limits.max_yaw_rate, limits.max_yaw_rate, limits.max_yaw_accel,
                  limits.max_yaw_accel, dt)
    if planar or limits.max_heave_speed <= 0.0:
        vz = (0.0, 0.0)
    else:
        vz = _interval(state.vz, -limits.max_heave_speed, limits.max_heave_speed,
                       limits.max_heave_accel, limits.max_heave_accel, dt)
    return Window(v, w, vz)


def sample_window(window: Window, params: DwaParams, planar: bool) -> np.ndarray:
    """
    Sample a grid of candidates across the window, both ends of every axis included.

    :return: (K, 3) [v, omega, v_z].
    """
    def axis(iv, n):
        return np.array([iv[0]]) if iv[1] - iv[0] < 1e-12 else np.linspace(iv[0], iv[1], n)

    if planar:
        vs = axis(window.v, params.v_samples)
        ws = axis(window.w, params.w_samples)
        vzs = np.array([0.0])
    else:
        vs = axis(window.v, params.v_samples_3d)
        ws = axis(window.w, params.w_samples_3d)
        vzs = axis(window.vz, params.vz_samples)
    grid = np.stack(np.meshgrid(vs, ws, vzs, indexing='ij'), axis=-1)
    return grid.reshape(-1, 3)


# ----------------------------------------------------------------------------- rollouts
def _ramp(current: float, target: np.ndarray, up: float, down: float,
          t: np.ndarray) -> np.ndarray:
    """Velocity profile from ``current`` to each target at the given rates; (K, T)."""
    delta = target[:, None] - current
    rate = np.where(np.abs(target[:, None]) >= abs(current), up, down)
    rate = np.where(np.sign(target[:, None]) * np.sign(current) < 0, down, rate)
    return current + np.sign(delta) * np.minimum(np.abs(delta), rate * t[None, :])


def rollout(state: RobotState, commands: np.ndarray, horizon_s: float, dt: float,
            limits: Optional[DynamicLimits] = None):
    """
    Eq. 19 for every candidate over the horizon.

    With ``limits`` the velocities ramp from the current ones to each candidate at the
    acceleration / braking limits (as a real robot does, and as the fish model does);
    without, the candidate is held from the first step (textbook DWA).

    :param commands: (K, 3) [v, omega, v_z].
    :return: (positions (K, T, 3) metres, yaws (K, T) rad) at t = dt, 2 dt, ..., T dt.
    """
    steps = max(1, int(round(horizon_s / dt)))
    t = dt * np.arange(1, steps + 1, dtype=float)
    k = len(commands)
    if limits is None:
        v = np.repeat(commands[:, 0:1], steps, axis=1)
        w = np.repeat(commands[:, 1:2], steps, axis=1)
        vz = np.repeat(commands[:, 2:3], steps, axis=1)
    else:
        v = _ramp(state.v, commands[:, 0], limits.max_accel, limits.max_decel, t)
        w = _ramp(state.w, commands[:, 1], limits.max_yaw_accel, limits.max_yaw_accel, t)
        vz = _ramp(state.vz, commands[:, 2], limits.max_heave_accel,
                   limits.max_heave_accel, t)
    yaw = state.yaw + np.cumsum(w * dt, axis=1)                  # after each step
    heading = np.concatenate([np.full((k, 1), state.yaw), yaw[:, :-1]], axis=1)
    pos = np.empty((k, steps, 3))
    pos[:, :, 0] = state.position[0] + np.cumsum(v * dt * np.cos(heading), axis=1)
    pos[:, :, 1] = state.position[1] + np.cumsum(v * dt * np.sin(heading), axis=1)
    pos[:, :, 2] = state.position[2] + np.cumsum(vz * dt, axis=1)
    return pos, yaw


# ----------------------------------------------------------------------------- terms
def heading_term(positions: np.ndarray, yaws: np.ndarray, commands: np.ndarray,
                 target: np.ndarray, planar: bool, arrive_radius: float) -> np.ndarray:
    """
    Score heading(v, omega): 1 - angle/pi, the angle between the motion and the target.

    The angle is between the final direction of motion and the bearing from the
    rollout's end to the heading target.  A rollout that passes within
    ``arrive_radius`` of the target scores 1 (it arrives; no bearing is needed).

    :return: (K,) in [0, 1].
    """
    end = positions[:, -1, :]
    to_t = target[None, :] - end
    cy, sy = np.cos(yaws[:, -1]), np.sin(yaws[:, -1])
    if planar:
        to_t = to_t[:, :2]
        d = np.stack([cy, sy], axis=1)
    else:
        v = commands[:, 0]
        vz = commands[:, 2]
        moving = np.hypot(v, vz) > 1e-9
        d = np.where(moving[:, None], np.stack([cy * v, sy * v, vz], axis=1),
                     np.stack([cy, sy, np.zeros_like(cy)], axis=1))
    n_t = np.linalg.norm(to_t, axis=1)
    n_d = np.linalg.norm(d, axis=1)
    cos = np.einsum('ij,ij->i', d, to_t) / np.maximum(n_t * n_d, 1e-12)
    score = 1.0 - np.arccos(np.clip(cos, -1.0, 1.0)) / np.pi
    diff = positions - target[None, None, :]
    if planar:
        diff = diff[:, :, :2]
    arrived = np.min(np.einsum('ktj,ktj->kt', diff, diff), axis=1) <= arrive_radius ** 2
    return np.where(arrived | (n_t < 1e-9), 1.0, score)


def clearance_term(clearance: np.ndarray) -> np.ndarray:
    """Score dist(v, omega): the smallest clearance along each rollout, >= 0; (K,) metres."""
    return np.maximum(clearance.min(axis=1), 0.0)


def reference_speed(state: RobotState, target: np.ndarray, limits: DynamicLimits,
                    planar: bool) -> float:
    """
    Return the fastest surge from which the robot can still make it onto the target.

    Two geometric limits (without them a DWA that rewards top speed orbits the goal):
    turning, a circle of radius v/omega_max must fit the turn, R <= d / (2 sin phi), phi
    the bearing error; and, under water, the glide slope, the horizontal distance must
    not run out before the depth error is closed at the maximum heave speed.

    :return: m/s, in [0, max_speed].
    """
    to_t = target - state.position
    d_h = float(np.hypot(to_t[0], to_t[1]))
    bearing = np.arctan2(to_t[1], to_t[0])
    phi = abs((bearing - state.yaw + np.pi) % (2.0 * np.pi) - np.pi)
    v_ref = limits.max_speed
    sin_phi = np.sin(min(phi, 0.5 * np.pi))
    if sin_phi > 1e-6:
        v_ref = min(v_ref, limits.max_yaw_rate * d_h / (2.0 * sin_phi))
    if not planar and limits.max_heave_speed > 0.0 and abs(to_t[2]) > 1e-6:
        v_ref = min(v_ref, limits.max_heave_speed * d_h / abs(to_t[2]))
    return float(max(0.0, v_ref))


def velocity_term(commands: np.ndarray, limits: DynamicLimits,
                  v_ref: float) -> np.ndarray:
    """
    Score velocity(v, omega): closeness of the surge to the reference speed; (K,) in [0, 1].

    With ``v_ref`` = max_speed this is Fox's v / v_max.
    """
    top = max(limits.max_speed, 1e-9)
    return np.clip(1.0 - np.abs(commands[:, 0] - v_ref) / top, 0.0, 1.0)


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


def normalise(term: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Divide a term by its sum over the admissible candidates (Fox 1997)."""
    total = float(term[mask].sum()) if mask.any() else 0.0
    return term / total if total > 1e-12 else np.zeros_like(term)


# ----------------------------------------------------------------------------- choice
def plan_window(state: RobotState, limits: DynamicLimits, obstacles: ObstacleSet,
                target: np.ndarray, params: DwaParams, dt: float, radius: float,
                planar: bool, arrive_radius: float = 0.0) -> WindowResult:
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
    """
    window = dynamic_window(state, limits, dt, planar)
    commands = sample_window(window, params, planar)
    positions, yaws = rollout(state, commands, params.horizon_s, params.rollout_dt, limits)
    res = params.grid_resolution_2d if planar else params.grid_resolution_3d
    # Inside the margin already (noise, a moving obstacle, a lagging robot): "escape
    # mode".  Nothing may get closer than now, and a candidate must end farther away than
    # now or be a turn on the spot; otherwise the threshold would ratchet down with every
    # millimetre the real robot drifts from its rollout.
    here = float(obstacles.distance(state.position[None])[0]) - radius
    escape = here < params.safety_margin
    margin = here - 1e-3 if escape else params.safety_margin
    rc = rollout_clearance(positions, obstacles, radius, res, margin,
                           params.clearance_cap, planar, params.exact_clearance)
    free = free_distance(rc.collision, commands, params.rollout_dt)
    admissible = braking_admissible(commands, free, limits)
    spot = None
    if escape:
        moved = np.linalg.norm(positions[:, -1, :] - state.position[None, :], axis=1)
        admissible &= (rc.clearance[:, -1] > here + 1e-3) | (moved < 1e-3)
        if admissible.any() and (moved[admissible] < 1e-3).all():
            spot = _turn_to_escape(state, yaws, admissible, obstacles, radius)

    heading = heading_term(positions, yaws, commands, target, planar, arrive_radius)
    dist = clearance_term(rc.clearance)
    vel = velocity_term(commands, limits, reference_speed(state, target, limits, planar))
    scores = (params.heading_weight * normalise(heading, admissible)
              + params.distance_weight * normalise(dist, admissible)
              + params.velocity_weight * normalise(vel, admissible))
    if escape:
        # Get out first: an unmodelled disturbance (current, buoyancy, a lagging robot)
        # smaller than the robot's authority cannot then hold it inside the margin.
        scores = rc.clearance[:, -1] + 1e-3 * scores
    scores = np.where(admissible, scores, -np.inf)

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
                        scores, heading, dist, vel, free)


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
    err = np.abs((out - yaws[:, -1] + np.pi) % (2.0 * np.pi) - np.pi)
    return int(np.argmin(np.where(admissible, err, np.inf)))


def braking_command(state: RobotState, window: Window, target: np.ndarray,
                    planar: bool) -> np.ndarray:
    """
    Brake as hard as the window allows and turn toward the target on the spot.

    Used when no candidate is admissible (a disc robot cannot collide by rotating).
    """
    v = window.v[0] if window.v[0] >= 0.0 else min(0.0, window.v[1])
    bearing = np.arctan2(target[1] - state.position[1], target[0] - state.position[0])
    err = (bearing - state.yaw + np.pi) % (2.0 * np.pi) - np.pi
    w = window.w[1] if err > 0.0 else window.w[0]
    vz = 0.0 if planar else float(np.clip(0.0, window.vz[0], window.vz[1]))
    return np.array([v, float(w), vz])
