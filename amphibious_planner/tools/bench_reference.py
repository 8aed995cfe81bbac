"""
The reference dynamic window: the same algorithm written the straightforward way.

A Python loop over candidates; each rollout integrated step by step; each rollout's
clearance computed against *every* obstacle point (a (T, M) distance matrix per
candidate, as PythonRobotics' ``dwa_control`` does).  Same window, same candidates, same
terms, same normalisation and admissibility as :func:`core.dynamic_window.plan_window`
with ``exact_clearance`` — so on the same inputs it must choose the same command, and the
benchmark times both.  It lives here, not in core: it is a yardstick, not a planner.
"""

import math

import numpy as np

from ..core.critics import HEADING_SURGE_FLOOR, reference_speed
from ..core.dynamic_window import DwaParams, dynamic_window, RobotState, sample_window
from ..core.dynamics import DynamicLimits


def _ramp(current, target, up, down, t):
    delta = target - current
    rate = up if abs(target) >= abs(current) else down
    if target * current < 0:
        rate = down
    return current + math.copysign(min(abs(delta), rate * t), delta) if delta else current


def reference_plan(state: RobotState, limits: DynamicLimits, points: np.ndarray,
                   target: np.ndarray, params: DwaParams, dt: float, radius: float,
                   planar: bool, arrive_radius: float = 0.0):
    """
    Choose a command the textbook way.

    :param points: (M, 3) obstacle points (the same ones the fast planner uses).
    :return: (command (3,), index, scores (K,)).
    """
    window = dynamic_window(state, limits, dt, planar)
    cands = sample_window(window, params, planar)
    steps = max(1, int(round(params.horizon_s / params.rollout_dt)))
    rdt = params.rollout_dt
    here = (float(np.sqrt(((points - state.position) ** 2).sum(axis=1)).min()) - radius
            if len(points) else math.inf)
    escape = here < params.safety_margin
    margin = here - 1e-3 if escape else params.safety_margin
    v_ref = reference_speed(state, target, limits, planar)
    heading, dist, vel, admissible, end_clearance = [], [], [], [], []
    for v_c, w_c, vz_c in cands:
        x, y, z = (float(c) for c in state.position)
        yaw = state.yaw
        traj = []
        yaws = []
        for k in range(1, steps + 1):
            t = k * rdt
            v = _ramp(state.v, v_c, limits.max_accel, limits.max_decel, t)
            w = _ramp(state.w, w_c, limits.max_yaw_accel, limits.max_yaw_accel, t)
            vz = _ramp(state.vz, vz_c, limits.max_heave_accel, limits.max_heave_accel, t)
            x += v * rdt * math.cos(yaw)
            y += v * rdt * math.sin(yaw)
            z += vz * rdt
            yaw += w * rdt
            traj.append((x, y, z))
            yaws.append(yaw)
        traj = np.array(traj)
        if len(points):
            d = np.sqrt(((traj[:, None, :] - points[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
        else:
            d = np.full(steps, math.inf)
        clearance = np.minimum(d - radius, params.clearance_cap)
        hit = np.flatnonzero(clearance < margin)
        speed = math.hypot(v_c, vz_c)
        free = speed * hit[0] * rdt if len(hit) else math.inf
        stop = v_c * v_c / (2.0 * max(limits.max_decel, 1e-9))
        if vz_c != 0.0:
            stop += vz_c * vz_c / (2.0 * max(limits.max_heave_accel, 1e-9))
        ok = stop <= free
        if escape:
            moved = float(np.linalg.norm(traj[-1] - state.position))
            ok = ok and (clearance[-1] > here + 1e-3 or moved < 1e-3)
        admissible.append(ok)
        end_clearance.append(float(clearance[-1]))
        # heading
        end = traj[-1]
        to_t = target - end
        if planar:
            to_t = to_t[:2]
            direction = np.array([math.cos(yaws[-1]), math.sin(yaws[-1])])
        else:
            # credited with at least HEADING_SURGE_FLOOR forward: the nose's yaw counts
            ahead = max(v_c, HEADING_SURGE_FLOOR)
            direction = np.array([math.cos(yaws[-1]) * ahead, math.sin(yaws[-1]) * ahead,
                                  vz_c])
        n_t, n_d = float(np.linalg.norm(to_t)), float(np.linalg.norm(direction))
        cos = float(direction @ to_t) / max(n_t * n_d, 1e-12)
        h = 1.0 - math.acos(max(-1.0, min(1.0, cos))) / math.pi
        rel = traj - target
        if planar:
            rel = rel[:, :2]
        if n_t < 1e-9 or float((rel ** 2).sum(axis=1).min()) <= arrive_radius ** 2:
            h = 1.0
        heading.append(h)
        dist.append(max(float(clearance.min()), 0.0))
        top = max(limits.max_speed, 1e-9)
        vel.append(min(1.0, max(0.0, 1.0 - abs(v_c - v_ref) / top)))
    heading, dist, vel = map(np.array, (heading, dist, vel))
    admissible = np.array(admissible)

    def norm(term):
        total = float(term[admissible].sum()) if admissible.any() else 0.0
        return term / total if total > 1e-12 else np.zeros_like(term)
    scores = (params.heading_weight * norm(heading) + params.distance_weight * norm(dist)
              + params.velocity_weight * norm(vel))
    if escape:
        scores = np.array(end_clearance) + 1e-3 * scores
    scores = np.where(admissible, scores, -np.inf)
    if not admissible.any():
        return None, -1, scores
    i = int(np.argmax(scores))
    return cands[i].copy(), i, scores
