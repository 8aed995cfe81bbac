"""
RViz markers of one planner cycle.

Candidate rollouts coloured by score, the chosen one, the wavefront route, the heading
target and virtual goal, the APF force arrows, and the medium with the planner status.
"""

from typing import List

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Vector3
import numpy as np
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from .conversions import score_colour
from ..core.hybrid import PlanResult

NS = 'amphibious_planner'
_LIFETIME = Duration(sec=1, nanosec=0)


def _marker(header: Header, mid: int, kind: int, ns: str) -> Marker:
    m = Marker()
    m.header = header
    m.ns = ns
    m.id = mid
    m.type = kind
    m.action = Marker.ADD
    m.pose.orientation.w = 1.0
    m.lifetime = _LIFETIME
    return m


def _p(v) -> Point:
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def plan_markers(result: PlanResult, position: np.ndarray, stamp: Time, frame: str,
                 max_rollouts: int = 150) -> MarkerArray:
    """Build the MarkerArray of one cycle (at most ``max_rollouts`` candidates drawn)."""
    header = Header(stamp=stamp, frame_id=frame)
    out: List[Marker] = []
    if result.window is not None and len(result.window.commands):
        out += _window_markers(header, result.window, position, max_rollouts)
    out.append(_route_marker(header, result.guide_path, position))
    out += _target_markers(header, result)
    if result.forces is not None:
        out += _force_markers(header, result.forces, position)
    out.append(_mover_marker(header, result.movers))
    text = _marker(header, 30, Marker.TEXT_VIEW_FACING, NS + '/status')
    text.pose.position = _p(position + np.array([0.0, 0.0, 0.6]))
    text.scale.z = 0.2
    text.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
    text.text = f'{result.medium}: {result.status}'
    out.append(text)
    return MarkerArray(markers=out)


def _window_markers(header: Header, w, position: np.ndarray,
                    max_rollouts: int) -> List[Marker]:
    """Draw the candidates coloured by score, and the chosen rollout."""
    k = len(w.commands)
    pick = np.unique(np.linspace(0, k - 1, min(k, max_rollouts)).astype(int))
    finite = w.scores[np.isfinite(w.scores)]
    lo, hi = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
    lines = _marker(header, 0, Marker.LINE_LIST, NS + '/candidates')
    lines.scale.x = 0.008
    for i in pick:
        c = score_colour(float(w.scores[i]), lo, hi)
        pts = np.vstack([position[None], w.positions[i]])
        for a, b in zip(pts[:-1:3], pts[3::3]):
            lines.points += [_p(a), _p(b)]
            lines.colors += [c, c]
    chosen = _marker(header, 1, Marker.LINE_STRIP, NS + '/chosen')
    chosen.scale.x = 0.03
    chosen.color = ColorRGBA(r=0.1, g=0.4, b=1.0, a=1.0)
    if w.index >= 0:
        chosen.points = [_p(position)] + [_p(p) for p in w.positions[w.index]]
    else:
        chosen.action = Marker.DELETE
    return [lines, chosen]


#: Seconds of motion a moving object's velocity line shows.
MOVER_ARROW_S = 3.0


def _mover_marker(header: Header, movers) -> Marker:
    """Draw each moving object's outline and where its velocity takes it in 3 s (one marker)."""
    m = _marker(header, 40, Marker.LINE_LIST, NS + '/moving_objects')
    m.scale.x = 0.02
    m.color = ColorRGBA(r=1.0, g=0.3, b=0.0, a=1.0)
    ring = np.linspace(0.0, 2.0 * np.pi, 17)
    for c, v, r in zip(movers.centres, movers.velocities, movers.radii):
        pts = c[None, :] + r * np.stack([np.cos(ring), np.sin(ring), np.zeros_like(ring)], 1)
        for a, b in zip(pts[:-1], pts[1:]):
            m.points += [_p(a), _p(b)]
        m.points += [_p(c), _p(c + MOVER_ARROW_S * v)]
    return m


def _route_marker(header: Header, path, position: np.ndarray) -> Marker:
    """Draw the wavefront route at the robot's height (it plans in that slice)."""
    route = _marker(header, 2, Marker.LINE_STRIP, NS + '/route')
    if path is not None and len(path.points) > 1:
        xy = np.vstack([path.points[:-1:2], path.points[-1:]])
        route.points = [Point(x=float(x), y=float(y), z=float(position[2])) for x, y in xy]
        route.scale.x = 0.02
        route.color = ColorRGBA(r=0.2, g=0.9, b=0.3, a=0.8)
    else:
        route.action = Marker.DELETE
    return route


def _target_markers(header: Header, result: PlanResult) -> List[Marker]:
    """Draw the heading target and the virtual goal (deleted when there is none)."""
    out = []
    for mid, (point, colour, ns) in enumerate(((result.heading_target, (1.0, 0.6, 0.0),
                                                'heading_target'),
                                               (result.virtual_goal, (0.9, 0.0, 0.9),
                                                'virtual_goal'))):
        m = _marker(header, 10 + mid, Marker.SPHERE, NS + '/' + ns)
        if point is None:
            m.action = Marker.DELETE
        else:
            m.pose.position = _p(point)
            m.scale = Vector3(x=0.2, y=0.2, z=0.2)
            m.color = ColorRGBA(r=colour[0], g=colour[1], b=colour[2], a=0.9)
        out.append(m)
    return out


def _force_markers(header: Header, f, position: np.ndarray) -> List[Marker]:
    """Draw the APF's attraction, repulsion and resultant as arrows, log-scaled in length."""
    out = []
    vectors = ((f.attraction, (0.0, 0.8, 0.0), 'attraction'),
               (f.repulsion, (0.9, 0.1, 0.1), 'repulsion'),
               (f.total, (0.1, 0.3, 1.0), 'resultant'))
    for mid, (vec, colour, ns) in enumerate(vectors):
        m = _marker(header, 20 + mid, Marker.ARROW, NS + '/force_' + ns)
        n = float(np.linalg.norm(vec))
        # log-scaled length: forces span 1e-3 .. 1e5 N
        length = 0.0 if n < 1e-9 else 0.25 * np.log10(1.0 + n)
        end = position + (vec / n * length if n > 1e-9 else 0.0)
        m.points = [_p(position), _p(end)]
        m.scale = Vector3(x=0.03, y=0.06, z=0.08)
        m.color = ColorRGBA(r=colour[0], g=colour[1], b=colour[2], a=1.0)
        out.append(m)
    return out
