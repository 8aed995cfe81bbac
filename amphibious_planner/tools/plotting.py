"""
Matplotlib figures of runs (offline tools only; core never imports matplotlib).

``plot_run``: top view with obstacles, water and the path coloured by medium; height
profile for 3-D worlds; distance to every obstacle over the run with the safety line.
"""

from typing import Optional, Sequence

import matplotlib
from matplotlib.collections import LineCollection
from matplotlib.patches import Circle, Polygon
import numpy as np

from ..sim.world import World

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402,I100,I202 - after selecting the backend

MEDIUM_COLOURS = {'land': '#a0522d', 'water': '#1f77b4', 'unknown': '#7f7f7f'}


def draw_world_top(ax, world: World, t_end: Optional[float] = None) -> None:
    """
    Water polygon, obstacles (their horizontal footprint) and start/goal, top view.

    Moving obstacles are drawn where they start; with ``t_end`` their track up to then
    (dotted) and where they are at ``t_end`` (a dashed outline).
    """
    if world.water is not None:
        ax.add_patch(Polygon(world.water.polygon, closed=True, facecolor='#cfe8ff',
                             edgecolor='#6baed6', lw=1.0, zorder=0, label='water'))
    for i, s in enumerate(world.spheres):
        ax.add_patch(Circle(s[:2], s[3], facecolor='#555555', alpha=0.55, zorder=2))
        ax.annotate(str(i + 1), s[:2], ha='center', va='center', fontsize=7, color='w',
                    zorder=3)
    off = len(world.spheres)
    for i, c in enumerate(world.cylinders):
        ax.add_patch(Circle(c[:2], c[2], facecolor='#333333', alpha=0.7, zorder=2))
        ax.annotate(str(off + i + 1), c[:2], ha='center', va='center', fontsize=7,
                    color='w', zorder=3)
    if len(world.points):
        ax.plot(world.points[:, 0], world.points[:, 1], 'k.', ms=3, zorder=2)
    if t_end is not None and world.moving:
        _draw_tracks(ax, world, t_end)
    ax.plot(*world.start[:2], marker='o', color='g', ms=8, zorder=5, label='start')
    ax.plot(*world.goal[:2], marker='*', color='r', ms=13, zorder=5, label='goal')
    ax.add_patch(Circle(world.goal[:2], world.goal_tolerance, fill=False, ec='r', lw=0.8,
                        zorder=5))


def _draw_tracks(ax, world: World, t_end: float) -> None:
    """Draw the moving obstacles' tracks over [0, t_end] and their outlines at ``t_end``."""
    later = world.at(t_end)
    t = np.linspace(0.0, t_end, 400)
    ns, nc = len(world.spheres), len(world.cylinders)
    for i, m in enumerate(world.motions):
        if m is None:
            continue
        track = m.position(t)
        ax.plot(track[:, 0], track[:, 1], ':', color='#555555', lw=1.0, zorder=1)
        if i < ns + nc:
            c, r = (later.spheres[i, :2], later.spheres[i, 3]) if i < ns else \
                (later.cylinders[i - ns, :2], later.cylinders[i - ns, 2])
            ax.add_patch(Circle(c, r, fill=False, ec='#333333', ls='--', lw=0.9, zorder=2))
        else:
            pts = later.points[world.point_groups == i - ns - nc]
            ax.plot(pts[:, 0], pts[:, 1], '.', color='#999999', ms=3, zorder=2)
    ax.plot([], [], ':', color='#555555', label='moving obstacle (track)')


def coloured_path(ax, xy: np.ndarray, media: Sequence[str], lw: float = 2.0) -> None:
    """Draw a 2-D path whose segments are coloured by the medium at their start."""
    if len(xy) < 2:
        return
    segs = np.stack([xy[:-1], xy[1:]], axis=1)
    cols = [MEDIUM_COLOURS.get(m, '#7f7f7f') for m in list(media)[:len(segs)]]
    cols += [cols[-1] if cols else '#7f7f7f'] * (len(segs) - len(cols))
    ax.add_collection(LineCollection(segs, colors=cols, linewidths=lw, zorder=4))


def plot_run(world: World, result, out: str, title: Optional[str] = None) -> None:
    """Write a PNG summarising one :class:`SimulationResult`."""
    planar = world.is_planar
    ncols = 2 if planar else 3
    fig, axes = plt.subplots(1, ncols, figsize=(5.2 * ncols, 4.8))
    ax = axes[0]
    draw_world_top(ax, world, result.sim_time_s)
    pos = result.positions
    coloured_path(ax, pos[:, :2], result.true_media)
    for vg in result.virtual_goal_points:
        ax.plot(vg[0], vg[1], 'mx', ms=9, mew=2, zorder=6)
    if result.virtual_goal_points:
        ax.plot([], [], 'mx', label='virtual goal')
    ax.plot([], [], color=MEDIUM_COLOURS['land'], label='path on land')
    if world.water is not None:
        ax.plot([], [], color=MEDIUM_COLOURS['water'], label='path in water')
    lo, hi = _extent(world, pos)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect('equal')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.legend(loc='best', fontsize=7)
    ax.set_title('top view')

    if not planar:
        ax = axes[1]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])
        ground = world.ground_z(pos)
        ax.fill_between(s, ground, ground.min() - 0.5, color='#d2b48c', alpha=0.6,
                        label='ground / bottom')
        if world.water is not None:
            ax.axhline(world.water.surface_z, color='#6baed6', lw=1, label='water surface')
        coloured_path(ax, np.stack([s, pos[:, 2]], axis=1), result.true_media)
        ax.axhline(world.goal[2], color='r', ls=':', lw=1, label='goal depth')
        ax.set_xlim(0, max(s[-1], 1e-3))
        ax.set_ylim(ground.min() - 0.5, max(0.5, pos[:, 2].max() + 0.3))
        ax.set_xlabel('distance travelled [m]')
        ax.set_ylabel('z [m]')
        ax.legend(loc='best', fontsize=7)
        ax.set_title('height profile')

    ax = axes[-1]
    d = result.obstacle_distances
    if d is not None and d.size:
        steps = np.arange(len(d))
        many = d.shape[1] > 12
        if many:
            # a BARN world has hundreds: the nearest at each step and the few that came
            # closest, not a line each
            closest = np.argsort(np.where(np.isfinite(d), d, np.inf).min(axis=0))
            for j in closest[:6]:
                ax.plot(steps, d[:, j], lw=0.8, color='0.7')
            ax.plot([], [], lw=0.8, color='0.7', label='the 6 obstacles that came closest')
            ax.plot(steps, np.nanmin(d, axis=1), lw=1.5, color='k', label='nearest obstacle')
        else:
            for j in range(d.shape[1]):
                ax.plot(steps, d[:, j], lw=1, label=str(j + 1))
        ax.axhline(world.robot_radius, color='b', lw=1.5, label='safety (robot radius)')
        ax.set_ylim(0, max(3.0, min(float(np.nanmax(d[np.isfinite(d)])), 10.0)))
        ax.legend(loc='upper right', fontsize=6, ncol=1 if many else 2)
    ax.set_xlabel('step')
    ax.set_ylabel('distance to obstacle surface [m]')
    ax.set_title('distance from obstacles')
    s = result.summary()
    fig.suptitle(title or f'{world.name} / {result.method}: {s["status"]} - path '
                 f'{s["path_length_m"]} m, min clearance {s["min_clearance_m"]} m',
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _extent(world: World, pos: np.ndarray):
    pts = [world.start[:2], world.goal[:2], pos[:, :2].min(axis=0), pos[:, :2].max(axis=0)]
    for s in world.spheres:
        pts += [s[:2] - s[3], s[:2] + s[3]]
    for c in world.cylinders:
        pts += [c[:2] - c[2], c[:2] + c[2]]
    a = np.array(pts)
    return a.min(axis=0) - 1.0, a.max(axis=0) + 1.0
