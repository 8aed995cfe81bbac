"""
Improved artificial potential field (paper section 4.1, eqs. 17-18), in 3-D.

Three changes to the traditional field (:mod:`potentials`), each derived from a potential
so the force is always -grad U:

1. Constant-magnitude attraction inside d0 of the target.  Eq. 17 as printed makes U_att
   constant there (zero force); the text asks for the attraction to be *held constant*.
   The potential that does that and joins eq. 11 continuously (value and slope) at d0 is
   the cone  U_att = k_att d0 |q - q_t| - 1/2 k_att d0^2,  whose force has magnitude
   k_att d0 pointing at the target.

2. Near-goal repulsion fade (Ge & Cui 2000).  With Table 2's gains the constant pull is
   k_att d0 = 45 while an obstacle 0.3 m from the goal pushes with about 130, so (1) alone
   cannot bring the robot onto such a goal.  The repulsion is scaled by
   f(rho_g) = min(1, (rho_g / d0)^n), rho_g = |q - q_goal|:  U = U_att + f U_rep.  f is 1
   outside d0 (the paper's field there), 0 at the goal, so the goal is the global minimum
   of U whatever the obstacles beside it; the force gains a term -U_rep grad f that
   points at the goal.

3. Virtual goals against local minima.  A counteraction (the resultant vanishing, or no
   progress over a time window because the robot oscillates) places four virtual goals at
   the corners of a square centred on the goal and oriented along the robot-goal line;
   eq. 18 picks the corner whose attraction is farthest from opposing the repulsion
   (|theta - 180 deg| largest).  Virtual goals are dropped once the robot is within d0 of
   the goal, or within ``virtual_goal_tolerance`` of the virtual goal.
"""

from dataclasses import dataclass
from typing import List, Optional

import numpy as np

from .parameters import APF_SPECS, OFFLINE_SPECS, spec_defaults
from .potentials import (attractive_potential, FieldForces, repulsive_force,
                         repulsive_potential)


@dataclass(frozen=True)
@spec_defaults(APF_SPECS + OFFLINE_SPECS, 'apf.')
class ApfParams:
    """Gains and thresholds of both fields; see :data:`parameters.APF_SPECS`."""

    k_att: float
    k_rep: float
    rho0: float
    d0: float
    repulsion_fade_exponent: float
    step: float
    max_iterations: int
    counteraction_force_ratio: float
    progress_window_s: float
    progress_distance: float
    stall_iterations: int
    progress_epsilon: float
    virtual_goal_offset: float
    virtual_goal_tolerance: float
    max_virtual_goals: int
    obstacle_merge_distance: float


# ------------------------------------------------------------------------- the field
def improved_attraction(q: np.ndarray, target: np.ndarray, k_att: float,
                        d0: float) -> np.ndarray:
    """Attraction toward ``target``: eq. 15 outside d0, magnitude k_att*d0 inside; (3,)."""
    diff = np.asarray(target, float) - q
    dist = float(np.linalg.norm(diff))
    if dist >= d0:
        return k_att * diff
    if dist < 1e-12:
        return np.zeros(3)
    return k_att * d0 * diff / dist


def improved_attractive_potential(q: np.ndarray, target: np.ndarray, k_att: float,
                                  d0: float) -> float:
    """Quadratic outside d0, the matching cone inside (continuous value and slope)."""
    dist = float(np.linalg.norm(np.asarray(q, float) - target))
    if dist >= d0:
        return attractive_potential(q, target, k_att)
    return k_att * d0 * dist - 0.5 * k_att * d0 * d0


def fade(q: np.ndarray, goal: np.ndarray, d0: float, n: float):
    """
    Repulsion fade factor f = min(1, (rho_g/d0)^n) and its gradient.

    :return: (f, grad_f (3,)).
    """
    diff = np.asarray(q, float) - goal
    rho_g = float(np.linalg.norm(diff))
    if n <= 0.0 or d0 <= 0.0 or rho_g >= d0:
        return 1.0, np.zeros(3)
    f = (rho_g / d0) ** n
    if rho_g < 1e-12:
        return 0.0, np.zeros(3)
    grad = n * rho_g ** (n - 1.0) / d0 ** n * diff / rho_g
    return f, grad


def improved_forces(q: np.ndarray, target: np.ndarray, goal: np.ndarray,
                    nearest: np.ndarray, p: ApfParams, radius: float = 0.0) -> FieldForces:
    """
    Attraction toward ``target`` (the goal or a virtual goal) and faded repulsion.

    :param q: (3,) robot position, metres.
    :param target: (3,) current target (real or virtual goal).
    :param goal: (3,) the real goal (the fade is relative to it).
    :param nearest: (n, 3) each obstacle's nearest point to ``q``.
    """
    att = improved_attraction(q, target, p.k_att, p.d0)
    rep = repulsive_force(q, nearest, p.k_rep, p.rho0, radius)
    f, grad_f = fade(q, goal, p.d0, p.repulsion_fade_exponent)
    if f < 1.0:
        u_rep = repulsive_potential(q, nearest, p.k_rep, p.rho0, radius)
        rep = f * rep - u_rep * grad_f
    return FieldForces(att, rep)


def improved_potential(q: np.ndarray, target: np.ndarray, goal: np.ndarray,
                       nearest: np.ndarray, p: ApfParams, radius: float = 0.0) -> float:
    """U = U_att(target) + f(rho_g) U_rep; the potential of :func:`improved_forces`."""
    f, _ = fade(q, goal, p.d0, p.repulsion_fade_exponent)
    return (improved_attractive_potential(q, target, p.k_att, p.d0)
            + f * repulsive_potential(q, nearest, p.k_rep, p.rho0, radius))


# ------------------------------------------------------------------------- eq. 18
def virtual_goal_candidates(q: np.ndarray, goal: np.ndarray, offset: float) -> np.ndarray:
    """
    Return the four corners of a square of half side ``offset`` centred on the goal.

    The square lies in the horizontal plane through the goal, with one pair of sides along
    the horizontal robot-goal direction, near-side corners first.  :return: (4, 3).
    """
    d = goal[:2] - q[:2]
    n = float(np.linalg.norm(d))
    u = d / n if n > 1e-9 else np.array([1.0, 0.0])
    perp = np.array([-u[1], u[0]])
    corners = []
    for a in (-1.0, 1.0):
        for b in (-1.0, 1.0):
            xy = goal[:2] + offset * (a * u + b * perp)
            corners.append([xy[0], xy[1], goal[2]])
    return np.array(corners)


def evaluate_virtual_goals(q: np.ndarray, candidates: np.ndarray,
                           repulsion: np.ndarray) -> np.ndarray:
    """
    Score virtual goals with eq. 18, C_i = |theta_i - 180 deg|; larger is better.

    theta_i is the angle between the attraction toward candidate i and the repulsion at
    ``q``.

    Without repulsion the angle is undefined; every candidate then scores 180 (ties are
    broken by the caller).  :return: (K,) degrees.
    """
    rep_n = float(np.linalg.norm(repulsion))
    att = candidates - q[None, :]
    att_n = np.linalg.norm(att, axis=1)
    if rep_n < 1e-12:
        return np.full(len(candidates), 180.0)
    cos = (att @ repulsion) / np.maximum(att_n * rep_n, 1e-12)
    theta = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return np.abs(theta - 180.0)


# ------------------------------------------------------------------------- counteraction
class ProgressMonitor:
    """
    Detects a lack of progress toward a target (oscillation, a trap).

    No gain of ``epsilon`` in the distance to the target within ``window_s`` of time, or
    (when the caller reports how far the robot has travelled) within ``window_m`` of
    travel.  Measured in travel, a slow robot that turns on the spot for a while is not
    "stalled"; the time window is the backstop for a robot that stopped.
    """

    def __init__(self, window_s: float, epsilon: float, window_m: Optional[float] = None):
        self.window_s = window_s
        self.window_m = window_m
        self.epsilon = epsilon
        self.reset()

    def reset(self) -> None:
        """Start a new window (target changed)."""
        self._t0: Optional[float] = None
        self._s0 = 0.0
        self._best = np.inf

    def stalled(self, distance: float, t: float, travelled: Optional[float] = None,
                rebase: bool = False) -> bool:
        """
        Feed the distance to the target at time ``t``; True when the window saw no gain.

        :param travelled: path length covered so far (cumulative), m, if known.
        :param rebase: the distance grew because of new knowledge (a guide path that met
            a newly seen obstacle), not lack of progress: measure from here.
        """
        s = 0.0 if travelled is None else travelled
        if self._t0 is None or t < self._t0 or s < self._s0 or rebase:
            self._t0, self._s0, self._best = t, s, distance
            return False
        if distance < self._best - self.epsilon:
            self._t0, self._s0, self._best = t, s, distance
            return False
        if travelled is not None and self.window_m is not None and \
                s - self._s0 >= self.window_m:
            return True
        return t - self._t0 >= self.window_s


@dataclass
class TargetDecision:
    """What the virtual-goal logic decided for one step."""

    target: np.ndarray
    virtual: bool
    counteracted: bool
    exhausted: bool
    candidates: Optional[np.ndarray] = None
    scores: Optional[np.ndarray] = None


class VirtualGoalManager:
    """
    Holds the real goal and the virtual goal (if any) of the improved field (Figure 6).

    Goals are kept in 3-D.  On land the planner works in the horizontal plane through the
    robot: :meth:`target_for` and :meth:`decide` take ``planar`` and then put every goal
    at the robot's height, while a virtual goal keeps the real goal's depth, so that one
    chosen on land still leads the right way once the robot is swimming.

    Call :meth:`decide` once per step with the forces computed toward
    :meth:`target_for`.  ``clearance_of`` maps (K, 3) candidate positions (in the planning
    plane) to clearances so that corners inside a known obstacle are never chosen.
    """

    def __init__(self, params: ApfParams, window_s: Optional[float] = None,
                 use_distance: bool = True):
        self.p = params
        self._window_override = window_s
        self.goal: Optional[np.ndarray] = None
        self.virtual_goal: Optional[np.ndarray] = None
        self.used: List[np.ndarray] = []
        self.escapes = 0
        self._monitor = ProgressMonitor(
            params.progress_window_s if window_s is None else window_s,
            params.progress_epsilon, params.progress_distance if use_distance else None)

    def set_goal(self, goal: np.ndarray) -> None:
        """Set a new real goal: forget virtual goals and history."""
        self.goal = np.asarray(goal, float).copy()
        self.virtual_goal = None
        self.used = []
        self.escapes = 0
        self._monitor.reset()

    def reset_progress(self) -> None:
        """Start a new progress window (after a clock jump)."""
        self._monitor.reset()

    def set_params(self, params: ApfParams) -> None:
        """Swap in new parameters (whole-struct), keeping the current targets."""
        self.p = params
        if self._window_override is None:
            self._monitor.window_s = params.progress_window_s
        if self._monitor.window_m is not None:
            self._monitor.window_m = params.progress_distance
        self._monitor.epsilon = params.progress_epsilon

    @property
    def target(self) -> np.ndarray:
        """Return the virtual goal while one is active, else the real goal (3-D)."""
        return self.virtual_goal if self.virtual_goal is not None else self.goal

    def target_for(self, q: np.ndarray, planar: bool) -> np.ndarray:
        """Return the target in the planning frame (at the robot's height when planar)."""
        return _flatten(self.target, q, planar)

    def decide(self, q: np.ndarray, t: float, forces: FieldForces, clearance_of=None,
               planar: bool = False, travelled: Optional[float] = None,
               to_go: Optional[float] = None, rebase: bool = False) -> TargetDecision:
        """
        Update the target from the position, time and the forces toward the target.

        :param q: (3,) robot position.
        :param t: time, s (iterations * dt for the point-robot methods).
        :param planar: plan in the horizontal plane through ``q`` (land).
        :param travelled: cumulative path length, m (enables the travel window).
        :param to_go: remaining path length to the target along a guide (wavefront) path;
            progress is then measured on it, and a vanishing force is no counteraction
            (the guide path does not stop where the force cancels).
        :param rebase: ``to_go`` grew with new knowledge; restart the progress window.
        :return: the decision, with ``target`` in the planning frame.
        """
        p = self.p
        goal = _flatten(self.goal, q, planar)
        rho_g = float(np.linalg.norm(q - goal))
        if rho_g < p.d0:
            if self.virtual_goal is not None:
                self._release()
            return TargetDecision(goal, False, False, False)

        target = self.target_for(q, planar)
        dist_t = float(np.linalg.norm(q - target))
        if self.virtual_goal is not None and dist_t < p.virtual_goal_tolerance:
            self._release()
            return TargetDecision(goal, False, False, False)

        f_att = float(np.linalg.norm(forces.attraction))
        vanished = to_go is None and \
            float(np.linalg.norm(forces.total)) < p.counteraction_force_ratio * f_att
        stalled = self._monitor.stalled(dist_t if to_go is None else to_go, t, travelled,
                                        rebase)
        if not (vanished or stalled):
            return TargetDecision(target, self.virtual_goal is not None, False, False)

        if self.escapes >= p.max_virtual_goals:
            return TargetDecision(target, self.virtual_goal is not None, True, True)
        cand = virtual_goal_candidates(q, goal, p.virtual_goal_offset)
        scores = evaluate_virtual_goals(q, cand, forces.repulsion)
        usable = np.ones(len(cand), dtype=bool)
        for u in self.used:
            gap = np.linalg.norm(cand[:, :2] - u[None, :2], axis=1)
            usable &= gap > 2.0 * p.virtual_goal_tolerance
        if clearance_of is not None:
            usable &= np.asarray(clearance_of(cand)) > 0.0
        if not usable.any():
            self.used = []            # every corner tried: start the round again
            usable[:] = True
        # Highest eq. 18 score; ties (symmetric scenes) go to the nearest corner.
        order = np.lexsort((np.linalg.norm(cand - q, axis=1), -np.round(scores, 6)))
        pick = next(i for i in order if usable[i])
        self.virtual_goal = np.array([cand[pick, 0], cand[pick, 1], self.goal[2]])
        self.used.append(cand[pick].copy())
        self.escapes += 1
        self._monitor.reset()
        return TargetDecision(cand[pick].copy(), True, True, False, cand, scores)

    def _release(self) -> None:
        self.virtual_goal = None
        self._monitor.reset()


def _flatten(point: np.ndarray, q: np.ndarray, planar: bool) -> np.ndarray:
    """``point`` at the robot's height when planning in the plane, else unchanged."""
    if not planar:
        return point
    return np.array([point[0], point[1], q[2]])
