"""
``paper``: reproduce section 5 of Yang et al. (2021) and write a report folder.

    paper [--out DIR] [--params FILE] [--dynamics FILE] [--detector FILE]

(a) Figures 7-11 / Tables 3-4: five cases, traditional vs improved APF (point robot,
    Table 2 parameters): reached, path length, iterations, wall time.
(b) Figures 12-15: the hybrid method in a 3-D land -> water world with 10 obstacles,
    medium transition over 0 and over 20 steps, two layouts (group 2 with a trap): 3-D
    path and distance to each obstacle with the safety line.

Writes ``DIR/report.md`` (tables, interpretation notes) and ``DIR/*.png``.
"""

import os
import sys
from typing import List, Optional

import matplotlib
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401 - registers the 3-D projection
import numpy as np

from .common import add_config_arguments, ArgumentParser, fail, load_configs, UsageError
from .plotting import draw_world_top, MEDIUM_COLOURS
from ..resources import world_path
from ..sim.loop import simulate, SimulationSettings
from ..sim.world import load_world

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402,I100,I202 - after selecting the backend

CASES = [
    ('paper_case1', 'Figure 7', 'plain diagonal (0,0) -> (10,10)', 'both reach'),
    ('paper_case2', 'Figure 8', 'goal beside an obstacle', 'goal unreachable'),
    ('paper_case3', 'Figure 9', 'goal between two obstacles', 'goal unreachable'),
    ('paper_case4', 'Figure 10', 'wall across the start-goal line', 'local minimum'),
    ('paper_case5', 'Figure 11', 'symmetric pair of obstacles', 'local minimum'),
]
#: The paper's Tables 3 and 4: (traditional, improved) as (execution time s, path m).
PAPER_TABLES = {
    'paper_case1': ((0.8230, 14.1421), (0.7910, 14.1421)),
    'paper_case2': ((0.7760, 11.0143), (0.6930, 9.7637)),
    'paper_case3': ((0.7990, 17.8513), (0.5430, 8.9057)),
    'paper_case4': ((0.7830, 2.6717), (0.8030, 4.1231)),
    'paper_case5': ((0.7770, 1.3853), (0.7940, 4.4283)),
}
GROUPS = [('paper_3d_group1', 'group 1', ('Figure 12', 'Figure 13')),
          ('paper_3d_group2', 'group 2 (local-minimum trap)', ('Figure 14', 'Figure 15'))]

NOTES = """\
## How the paper was read

- **Eq. 16** has its bracket reversed; the repulsion used is -grad U_rep,
  k_rep (1/rho - 1/rho0) (q - q0) / (|q - q0| rho^2), with rho the clearance (distance
  minus robot radius).  Tests check every force against finite differences of its
  potential, in 3-D.
- **Eq. 17** as printed makes U_att constant inside d0 (zero force).  The text asks for
  the attraction to be held constant; the cone U = k_att d0 |q - q_g| - k_att d0^2 / 2 does
  that (force magnitude k_att d0 = 45 with Table 2) and joins eq. 11 with equal value and
  slope at d0.
- **Goal beside an obstacle**: with Table 2's gains k_att d0 = 45 cannot beat a push of
  about 130 at 0.3 m, so the repulsion is multiplied by (rho_g / d0)^2 inside d0 (Ge & Cui
  2000).  Outside d0 the field is the paper's; at the goal the repulsion vanishes, so the
  goal is the minimum of the field.
- **Counteraction** ("the resultant force is 0") is detected when |F| < 5 % of |F_att| or
  when the distance to the current goal has not improved by 5 cm within 20 iterations
  (oscillation; a sampled field rarely gives exactly 0).  The traditional field has no
  escape, so that same test ends its run ("halts and vibrates", section 5.1).
- **Virtual goals** (Figure 5): the four corners of a square of half side 3 m centred on
  the goal, with sides along the robot-goal line, at the goal's depth; eq. 18 picks the
  corner with the largest |theta - 180 deg|; ties go to the nearer corner; corners inside
  a known obstacle and corners already used are skipped.  A virtual goal is released
  within 0.5 m of it and dropped inside d0 of the goal.
- **Step**: Table 2's dt = 0.1 is taken as a 0.1 m step per iteration along the
  resultant force, 200 iterations at most; within one step of the goal the last step lands
  on it (so case 1 is exactly 14.1421 m, as in Table 3).
- **Obstacles** are sensed as surface points (5 cm sampling, 3 m range) and each obstacle
  repels from its nearest point; this is what makes a wall sampled at 1 cm push like one
  sampled at 10 cm.
- **Eq. 19** has a slip in its y line; the model is the unicycle with heave.  **Eq. 22**'s
  bound on omega mixes metres into a rate and is not imposed; the translational braking
  bound v^2 / (2 b) <= free path is.  Table 2's alpha, beta, gamma are the heading, velocity
  and distance weights of eq. 23 (0.2, 0.1, 0.1), each term normalised over the window
  (Fox et al. 1997).
- **Accelerations** are not in the paper: a = v_max^2 / lambda (one fin-wave period to
  build up a gait; docs/paper.md, "Accelerations").
- **Section 5.2**: "transformation with 20 time steps" is the dynamics blend from the land
  to the water limits over 20 control periods (0.1 s each); "without time step" switches
  at once.
- **Paper's execution times** were measured in MATLAB 2019a on an i7-9750H; ours are the
  wall time of the Python loop here, including simulated perception.  Only the ratios and
  the reached / not-reached outcomes are comparable.
"""


def build_parser() -> ArgumentParser:
    """Build the command-line interface."""
    p = ArgumentParser(prog='paper', description='Reproduce section 5 of the paper.')
    p.add_argument('--out', default='report', help='report folder (default: ./report)')
    add_config_arguments(p)
    return p


def _case_figure(world, trad, imp, fig_name: str, out: str) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.8))
    for ax, res, label in ((axes[0], trad, '(a) traditional APF'),
                           (axes[1], imp, '(b) improved APF')):
        draw_world_top(ax, world)
        for s in world.spheres:     # the obstacle's influence range rho0 (+ radius)
            ax.add_patch(plt.Circle(s[:2], s[3] + 1.0 + world.robot_radius, fill=False,
                                    ls=':', ec='#999999', lw=0.7))
        ax.plot(res.positions[:, 0], res.positions[:, 1], '-', color='#d62728', lw=1.6)
        for vg in res.virtual_goal_points:
            ax.plot(vg[0], vg[1], 'mx', ms=9, mew=2)
        lo = np.minimum(res.positions[:, :2].min(axis=0), world.goal[:2]) - 1.5
        hi = np.maximum(res.positions[:, :2].max(axis=0), world.goal[:2]) + 1.5
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect('equal')
        ax.set_xlabel('x [m]')
        ax.set_ylabel('y [m]')
        s = res.summary()
        ax.set_title(f'{label}: {"reached" if s["reached"] else s["status"]}, '
                     f'{s["path_length_m"]:.2f} m, {s["steps"]} it.', fontsize=9)
    fig.suptitle(f'{fig_name}: {world.name}', fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _hybrid_figure(world, res, title: str, out: str) -> None:
    fig = plt.figure(figsize=(13, 5.5))
    ax = fig.add_subplot(1, 2, 1, projection='3d')
    pos = res.positions
    scene = [pos, world.start[None], world.goal[None], world.spheres[:, :3]]
    if len(world.cylinders):
        scene.append(np.hstack([world.cylinders[:, :2], np.zeros((len(world.cylinders), 1))]))
    lo = np.concatenate(scene).min(axis=0) - 1.0
    hi = np.concatenate(scene).max(axis=0) + 1.0
    if world.water is not None:
        # the shore: where the water polygon meets the plotted area
        gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 40), np.linspace(lo[1], hi[1], 40))
        flat = np.stack([gx.ravel(), gy.ravel()], axis=1)
        ground = world.ground_z(flat).reshape(gx.shape)
        ax.plot_surface(gx, gy, ground, alpha=0.25, color='#d2b48c', lw=0)
        wet = world.in_water_region(flat).reshape(gx.shape)
        surf = np.where(wet, world.water.surface_z, np.nan)
        ax.plot_surface(gx, gy, surf, alpha=0.12, color=MEDIUM_COLOURS['water'], lw=0)
        lo[2] = min(lo[2], float(ground.min()))
    u, v = np.mgrid[0:2 * np.pi:16j, 0:np.pi:10j]
    for i, s in enumerate(world.spheres):
        ax.plot_wireframe(s[0] + s[3] * np.cos(u) * np.sin(v),
                          s[1] + s[3] * np.sin(u) * np.sin(v),
                          s[2] + s[3] * np.cos(v), color='#555555', lw=0.4)
        ax.text(s[0], s[1], s[2] + s[3] + 0.1, str(i + 1), fontsize=7)
    zc = np.linspace(world.ground_z(world.cylinders[:, :2]).min() if len(world.cylinders)
                     else 0.0, 0.8, 2)
    for j, c in enumerate(world.cylinders):
        th, zz = np.meshgrid(np.linspace(0, 2 * np.pi, 16), zc)
        ax.plot_wireframe(c[0] + c[2] * np.cos(th), c[1] + c[2] * np.sin(th), zz,
                          color='#333333', lw=0.4)
        ax.text(c[0], c[1], zc[-1] + 0.1, str(len(world.spheres) + j + 1), fontsize=7)
    media = res.true_media
    for k in range(len(pos) - 1):
        if k % 3 == 0 or k == len(pos) - 2:
            kk = min(k + 3, len(pos) - 1)
            ax.plot(pos[k:kk + 1, 0], pos[k:kk + 1, 1], pos[k:kk + 1, 2],
                    color=MEDIUM_COLOURS.get(media[k], '#7f7f7f'), lw=2)
    ax.scatter(*world.start, color='g', s=40)
    ax.scatter(*world.goal, color='r', marker='*', s=120)
    for vg in res.virtual_goal_points:
        ax.scatter(*vg, color='m', marker='x', s=50)
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_zlabel('z [m]')
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], max(hi[2], 1.0))
    ax.set_box_aspect((hi[0] - lo[0], hi[1] - lo[1], 2.0 * (max(hi[2], 1.0) - lo[2])))
    ax.set_title('(a) path planning in 3-D (brown: land, blue: water)', fontsize=9)
    ax.view_init(elev=32, azim=-115)

    ax2 = fig.add_subplot(1, 2, 2)
    d = res.obstacle_distances
    for j in range(d.shape[1]):
        ax2.plot(np.arange(len(d)), d[:, j], lw=1, label=str(j + 1))
    ax2.axhline(world.robot_radius, color='b', lw=1.8, label='safety (robot radius)')
    switch = [k for k in range(1, len(res.media)) if res.media[k] != res.media[k - 1]
              and res.media[k - 1] != 'unknown']
    for k in switch:
        ax2.axvline(k, color='k', ls='--', lw=0.8)
    ax2.set_ylim(0, 6)
    ax2.set_xlabel('iteration (0.1 s)')
    ax2.set_ylabel('distance to obstacle surface [m]')
    ax2.set_title('(b) distance from obstacles (dashed: medium switch)', fontsize=9)
    ax2.legend(fontsize=6, ncol=2, loc='upper right')
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of the ``paper`` executable."""
    args = build_parser().parse_args(argv)
    try:
        cfg = load_configs(args)
        os.makedirs(args.out, exist_ok=True)
    except (UsageError, OSError) as e:
        fail('paper', e)
    md = ['# Reproduction of Yang et al. (2021), section 5', '',
          'Generated by `paper` from the shipped worlds (`config/worlds/paper_*.yaml`) and '
          'parameters (`config/*.yaml`, paper Table 2).', '',
          '## (a) Traditional vs improved APF (Figures 7-11, Tables 3-4)', '',
          '| case | figure | scene | method | reached | status | path length [m] | '
          'iterations | virtual goals | wall time [s] | paper: path [m] / time [s] |',
          '|---|---|---|---|---|---|---|---|---|---|---|']
    for name, figure, scene, kind in CASES:
        world = load_world(world_path(name))
        runs = {}
        for method in ('traditional_apf', 'improved_apf'):
            runs[method] = simulate(world, method, cfg['planner'], cfg['dynamics'],
                                    cfg['detector'])
        for j, method in enumerate(('traditional_apf', 'improved_apf')):
            s = runs[method].summary()
            t_paper, l_paper = PAPER_TABLES[name][j]
            md.append(f'| {name[-1]} | {figure} | {scene} ({kind}) | '
                      f'{method.replace("_apf", "")} | {"yes" if s["reached"] else "**no**"} '
                      f'| {s["status"]} | {s["path_length_m"]:.4f} | {s["steps"]} | '
                      f'{s["virtual_goals"]} | {s["wall_time_s"]:.3f} | '
                      f'{l_paper:.4f} / {t_paper:.4f} |')
        fig_file = f'{name}.png'
        _case_figure(world, runs['traditional_apf'], runs['improved_apf'], figure,
                     os.path.join(args.out, fig_file))
        md.append('')
        md.append(f'![{figure}]({fig_file})')
        md.append('')
        # keep the table contiguous: figures are appended after it
        md = _move_figures_after_table(md)
    md += ['', '## (b) Hybrid method, land -> water (Figures 12-15)', '',
           '| layout | transition | figure | reached | collided | min clearance [m] | '
           'path length [m] | sim time [s] | medium switches | virtual goals | '
           'mean step [ms] |', '|---|---|---|---|---|---|---|---|---|---|---|']
    figures = []
    for name, label, figs in GROUPS:
        world = load_world(world_path(name))
        for steps, figure in zip((0, 20), figs):
            res = simulate(world, 'hybrid', cfg['planner'], cfg['dynamics'], cfg['detector'],
                           SimulationSettings(transition_steps=steps))
            s = res.summary()
            md.append(f'| {label} | {steps} steps | {figure} | '
                      f'{"yes" if s["reached"] else "**no**"} | {s["collided"]} | '
                      f'{s["min_clearance_m"]:.3f} | {s["path_length_m"]:.2f} | '
                      f'{s["sim_time_s"]:.1f} | {s["medium_switches"]} | '
                      f'{s["virtual_goals"]} | {s["mean_step_ms"]:.2f} |')
            fig_file = f'{name}_{steps}steps.png'
            _hybrid_figure(world, res, f'{figure}: {label}, transition over {steps} steps '
                           f'- {s["status"]}, min clearance {s["min_clearance_m"]:.3f} m',
                           os.path.join(args.out, fig_file))
            figures.append(f'![{figure}]({fig_file})')
    md += [''] + sum(([f, ''] for f in figures), []) + [NOTES]
    with open(os.path.join(args.out, 'report.md'), 'w', encoding='utf-8') as f:
        f.write('\n'.join(md) + '\n')
    print(f'report written to {os.path.join(args.out, "report.md")}')
    return 0


def _move_figures_after_table(md: List[str]) -> List[str]:
    """Keep table rows together: move image lines of section (a) below its table."""
    head = md.index('|---|---|---|---|---|---|---|---|---|---|---|')
    rows = [ln for ln in md[head + 1:] if ln.startswith('| ')]
    images = [ln for ln in md[head + 1:] if ln.startswith('![')]
    return md[:head + 1] + rows + [''] + sum(([i, ''] for i in images), [])


if __name__ == '__main__':
    sys.exit(main())
