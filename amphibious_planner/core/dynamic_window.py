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

from dataclasses import dataclass, replace
import math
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
    remember_obstacles: bool = True
    window_from_command: bool = True
    drift_time_constant: float = 10.0
    drift_max_speed: float = 0.3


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
    v, w, vz = _profiles(state, commands[:, 0], commands[:, 1], commands[:, 2], steps, dt,
                         limits)
    yaw, heading = _yaws(state, w, dt)
    pos = np.empty((len(commands), steps, 3))
    pos[:, :, 0] = state.position[0] + np.cumsum(v * dt * np.cos(heading), axis=1)
    pos[:, :, 1] = state.position[1] + np.cumsum(v * dt * np.sin(heading), axis=1)
    pos[:, :, 2] = state.position[2] + np.cumsum(vz * dt, axis=1)
    return pos, yaw


def rollout_axes(state: RobotState, axes: tuple, horizon_s: float, dt: float,
                 limits: Optional[DynamicLimits] = None):
    """
    :func:`rollout` of the grid of ``axes`` (:func:`sample_axes`), computed per axis.

    The surge profile depends on v alone, yaw on omega alone, depth on v_z alone, and x, y
    on (v, omega): each is computed once per distinct value (water, 10 x 11 x 5: 110
    instead of 550 horizontal tracks) and broadcast.  Element for element the same
    arithmetic as :func:`rollout` on :func:`sample_window`'s candidates, so the same
    numbers, in that order.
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


#: Least forward speed the 3-D heading term credits a candidate with, m/s (see there).
HEADING_SURGE_FLOOR = 0.05


# ----------------------------------------------------------------------------- terms
def heading_term(positions: np.ndarray, yaws: np.ndarray, commands: np.ndarray,
                 target: np.ndarray, planar: bool, arrive_radius: float,
                 drift: Optional[np.ndarray] = None) -> np.ndarray:
    """
    Score heading(v, omega): 1 - angle/pi, the angle between the motion and the target.

    The angle is between the final direction of motion and the bearing from the
    rollout's end to the heading target.  Under water with a ``drift`` (the estimated
    current, (3,) m/s) the direction of motion is over the ground: the candidate's own
    velocity plus the drift, so that a fish crabbing into a cross-current is credited
    with where it goes, not where it points.  A rollout that passes within
    ``arrive_radius`` of the target scores 1 (it arrives; no bearing is needed); with 0
    none does.

    :return: (K,) in [0, 1].
    """
    end = positions[:, -1, :]
    to_t = target[None, :] - end
    cy, sy = np.cos(yaws[:, -1]), np.sin(yaws[:, -1])
    if planar:
        to_t = to_t[:, :2]
        d = np.stack([cy, sy], axis=1)
    else:
        # a fish that barely surges (turning on the spot while it rises or sinks) heads
        # where its nose points: the horizontal part takes at least HEADING_SURGE_FLOOR,
        # or a turn on the spot with a trace of heave would score by the heave alone
        v = np.maximum(commands[:, 0], HEADING_SURGE_FLOOR)
        vz = commands[:, 2]
        d = np.stack([cy * v, sy * v, vz], axis=1)
        if drift is not None:
            d += drift[None, :]
    n_t = np.linalg.norm(to_t, axis=1)
    n_d = np.linalg.norm(d, axis=1)
    cos = np.einsum('ij,ij->i', d, to_t) / np.maximum(n_t * n_d, 1e-12)
    score = 1.0 - np.arccos(np.clip(cos, -1.0, 1.0)) / np.pi
    arrived = n_t < 1e-9
    if arrive_radius > 0.0:
        diff = positions - target[None, None, :]
        if planar:
            diff = diff[:, :, :2]
        arrived |= np.min(np.einsum('ktj,ktj->kt', diff, diff), axis=1) <= arrive_radius ** 2
    return np.where(arrived, 1.0, score)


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
                planar: bool, arrive_radius: float = 0.0, floor=None,
                floor_offset: float = 0.0, drift: Optional[np.ndarray] = None,
                last_command: Optional[np.ndarray] = None) -> WindowResult:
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
    positions, yaws = rollout_axes(state, axes, params.horizon_s, params.rollout_dt, limits)
    if drift is not None and not planar:
        t = params.rollout_dt * np.arange(1, positions.shape[1] + 1, dtype=float)
        for d in range(3):      # per coordinate: each is one block (rollout_axes)
            positions[:, :, d] += drift[d] * t[None, :]
    else:
        drift = None
    if floor is not None and not planar:
        follow_floor(positions, floor, floor_offset, shared=len(axes[2]))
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

    if arrive_radius > 0.0 and _beyond_reach(state, axes, target, planar,
                                             positions.shape[1] * params.rollout_dt,
                                             arrive_radius, drift):
        arrive_radius = 0.0         # no rollout can come that close: skip the (K, T) test
    heading = heading_term(positions, yaws, commands, target, planar, arrive_radius, drift)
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


def _beyond_reach(state: RobotState, axes: tuple, target: np.ndarray, planar: bool,
                  duration: float, radius: float, drift: Optional[np.ndarray] = None) -> bool:
    """
    Tell whether every rollout stays farther than ``radius`` from ``target``.

    A ramped speed lies between the current one and the candidate's, so no rollout point
    is farther from the start than ``duration`` times the largest of them (plus the
    drift's speed).
    """
    v = max(abs(state.v), float(np.abs(axes[0]).max()))
    vz = 0.0 if planar else max(abs(state.vz), float(np.abs(axes[2]).max()))
    carried = 0.0 if drift is None else float(np.linalg.norm(drift))
    d = np.asarray(target, float) - state.position
    gap = float(np.hypot(d[0], d[1]) if planar else np.linalg.norm(d))
    return gap > radius + duration * (math.hypot(v, vz) + carried) + 1e-9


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
