"""
``bench step``: the hybrid planner step timed, and against the textbook dynamic window.

The step (APF + dynamic window at the shipped sampling) is timed on land (2-D) and under
water (3-D), for obstacle clouds of 100 .. 100 000 points and 100 /
400 / 2 000 rollouts over a 3 s horizon: median, p90, p99, max.  The same dynamic window
written the straightforward way (:mod:`bench_reference`) is timed on the raw cloud, as
textbook code gets it, where that takes less than a few seconds (speed-up = its median over
the fast window's on the same states); on identical inputs (the reduced points) it must
choose the same command as the fast window with exact clearance.  Peak memory of one step at
100 000 points is measured with tracemalloc.  Everything runs in this one process on one
core (numpy and the KD-tree are single-threaded here).

Moving obstacles (``moving``): 8 objects crossing around the robot within 1.4 m of it, in a
scene of 1 000 static points farther out; the planner with ``tracking.enabled`` (the 8
tracked, taken out of the static cloud and tested at each rollout point's time) against the
same planner without tracking on the same clouds, cycle by cycle in turn, after 3 s in
which the tracks are confirmed; each cloud taken as the node takes it (its obstacle set and
tracks built on arrival, then the control cycle), both parts timed.
"""

from dataclasses import replace
import os
import resource
import time
import tracemalloc
from typing import Dict, List, Optional

import numpy as np

from .bench_reference import reference_plan
from .common import progress, shipped_section, write_csv
from ..core.config import medium_limits, planner_config
from ..core.dynamic_window import plan_window, RobotState
from ..core.hybrid import HybridPlanner
from ..core.obstacles import flatten_to_plane

POINTS = (100, 1_000, 10_000, 100_000)
SAMPLING = {  # rollouts -> (v, w, vz) samples
    'land': {100: (10, 10, 1), 400: (20, 20, 1), 2000: (40, 50, 1)},
    'water': {100: (5, 5, 4), 400: (10, 10, 4), 2000: (20, 20, 5)},
}
REFERENCE_BUDGET = 1.5e8
#: Timed planner cycles per repetition (0.5 s of control at 10 Hz).
CYCLES_PER_REP = 5        # K x T x M distance evaluations per reference step


def make_scene(n_points: int, medium: str, seed: int) -> np.ndarray:
    """
    Sample a cloud of ``n_points`` on 12 obstacle surfaces around a robot at the origin.

    On land vertical cylinders (sampled 0.6 m high), under water spheres.  The same
    obstacles at every size: only the sampling density changes.
    """
    rng = np.random.default_rng(seed)
    centres = []
    while len(centres) < 12:
        c = rng.uniform(-3.0, 3.0, 3)
        c[2] = 0.0 if medium == 'land' else rng.uniform(-1.0, 1.0)
        if np.linalg.norm(c[:2]) > 1.2:
            centres.append(c)
    radii = rng.uniform(0.15, 0.5, 12)
    per = np.full(12, n_points // 12)
    per[: n_points - per.sum()] += 1
    parts = []
    for c, r, n in zip(centres, radii, per):
        if medium == 'land':
            a = rng.uniform(0, 2 * np.pi, n)
            z = rng.uniform(-0.3, 0.3, n)
            parts.append(np.stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a), z], axis=1))
        else:
            u = rng.normal(size=(n, 3))
            parts.append(c + r * u / np.linalg.norm(u, axis=1, keepdims=True))
    return np.concatenate(parts)


#: The moving configuration: objects, their ring's radius (m), speeds (m/s) per medium.
MOVERS = 8
MOVER_RING_M = 1.2
MOVER_SPEED = {'land': 0.08, 'water': 0.15}
#: Cycles before the timed ones (tracks are confirmed after ``tracking.confirm_s``), and timed.
MOVING_WARM_CYCLES, MOVING_TIMED_CYCLES = 30, 50


def mover_scene(medium: str, seed: int):
    """
    Return (static cloud (N, 3), cloud of the movers at time t: a function of t).

    The static part is :func:`make_scene` spread out to 2.2 m and more from the robot;
    the movers are posts of 0.2 m radius (land) or balls (water) on a ring of
    :data:`MOVER_RING_M`, each crossing the robot's surroundings along the ring's tangent.
    """
    rng = np.random.default_rng(seed)
    static = 1.8 * make_scene(1_000, medium, seed)
    ang = np.linspace(0.0, 2.0 * np.pi, MOVERS, endpoint=False) + rng.uniform(0, 0.5)
    z = np.zeros(MOVERS) if medium == 'land' else rng.uniform(-0.5, 0.5, MOVERS)
    c0 = np.stack([MOVER_RING_M * np.cos(ang), MOVER_RING_M * np.sin(ang), z], axis=1)
    v = MOVER_SPEED[medium] * np.stack([-np.sin(ang), np.cos(ang), np.zeros(MOVERS)], axis=1)
    radius = 0.2
    if medium == 'land':
        a = np.linspace(0.0, 2.0 * np.pi, 40, endpoint=False)
        shape = np.concatenate([np.stack([radius * np.cos(a), radius * np.sin(a),
                                          np.full(40, h)], axis=1) for h in (-0.1, 0.1)])
    else:
        u = rng.normal(size=(80, 3))
        shape = radius * u / np.linalg.norm(u, axis=1, keepdims=True)

    def movers(t: float) -> np.ndarray:
        return ((c0 + v * t)[:, None, :] + shape[None, :, :]).reshape(-1, 3)
    return static, movers


def run_moving(reps: int, quiet: bool) -> List[Dict]:
    """
    Time the moving configuration (module docstring): a row per medium.

    Each cloud is taken as the planner node takes it: the obstacle set (and with tracking
    the tracks) built when it arrives (``ingest``, :meth:`HybridPlanner.prepare_obstacles`),
    then the control cycle (``cycle``, the node's ``cycle_ms``); ``total`` is both.
    """
    values = shipped_section('planner')
    limits = medium_limits(shipped_section('dynamics_server'))
    rows = []
    for mi, medium in enumerate(('land', 'water')):
        progress(mi, 2, f'{medium} {MOVERS} moving objects', quiet)
        times = {(enabled, part): [] for enabled in (True, False)
                 for part in ('ingest', 'cycle', 'total')}
        tracked = []
        for r in range(reps):
            static, movers = mover_scene(medium, seed=200 + r)
            planners = {}
            for enabled in (True, False):
                cfg = planner_config(dict(values, **{'tracking.enabled': enabled,
                                                     'tracking.on_land': enabled}))
                planners[enabled] = HybridPlanner(cfg)
                planners[enabled].set_goal(np.array([6.0 * np.cos(r), 6.0 * np.sin(r),
                                                     0.0 if medium == 'land' else -0.5]))
            state = RobotState(np.zeros(3), float(r), 0.05)
            period = planners[True].config.control_period
            for c in range(MOVING_WARM_CYCLES + MOVING_TIMED_CYCLES):
                t = c * period
                cloud = np.concatenate([static, movers(t)])
                for enabled in ((True, False) if c % 2 else (False, True)):
                    planner = planners[enabled]
                    t0 = time.perf_counter()
                    planner.prepare_obstacles(cloud, state.position, medium, limits[medium], t)
                    t1 = time.perf_counter()
                    result = planner.plan(state, cloud, medium, limits[medium], t)
                    t2 = time.perf_counter()
                    if c >= MOVING_WARM_CYCLES:
                        for part, ms in (('ingest', t1 - t0), ('cycle', t2 - t1),
                                         ('total', t2 - t0)):
                            times[enabled, part].append(1e3 * ms)
                        if enabled:
                            tracked.append(len(result.movers))
        row = {'medium': medium, 'movers': MOVERS,
               'tracked_mean': round(float(np.mean(tracked)), 2),
               'cycles': len(tracked)}
        for part in ('cycle', 'ingest', 'total'):
            on, off = np.median(times[True, part]), np.median(times[False, part])
            row[f'{part}_median_ms'] = round(float(on), 3)
            row[f'untracked_{part}_median_ms'] = round(float(off), 3)
            row[f'extra_{part}_ms'] = round(float(on - off), 3)
        rows.append(row)
    progress(2, 2, 'done', quiet)
    return rows


def _stats(ms: List[float]) -> Dict[str, float]:
    a = np.array(ms)
    return {'median_ms': round(float(np.median(a)), 3),
            'p90_ms': round(float(np.percentile(a, 90)), 3),
            'p99_ms': round(float(np.percentile(a, 99)), 3),
            'max_ms': round(float(a.max()), 3)}


def run_step(quick: bool, reps: Optional[int], quiet: bool) -> Dict:
    """Run the step suite; return its JSON-ready result."""
    values = shipped_section('planner')
    base = planner_config(values)
    limits = medium_limits(shipped_section('dynamics_server'))
    points = (100, 1_000, 10_000) if quick else POINTS
    rollouts = (100, 400, 2000)
    reps = reps or (6 if quick else 40)
    configs = [(m, n, k) for m in ('land', 'water') for n in points for k in rollouts]
    rows = []
    for ci, (medium, n, k) in enumerate(configs):
        progress(ci, len(configs), f'{medium} {n} pts {k} rollouts', quiet)
        v_s, w_s, vz_s = SAMPLING[medium][k]
        dwa = replace(base.dwa, v_samples=v_s, w_samples=w_s, v_samples_3d=v_s,
                      w_samples_3d=w_s, vz_samples=vz_s)
        cfg = replace(base, dwa=dwa)
        lim = limits[medium]
        planar = medium == 'land'
        rng = np.random.default_rng(1000 + ci)
        cloud = make_scene(n, medium, seed=ci)
        times, dwa_times, exact_times, ref_times, same = [], [], [], [], []
        horizon_steps = int(round(dwa.horizon_s / dwa.rollout_dt))
        ref_ok = k * horizon_steps * n <= REFERENCE_BUDGET
        n_ref = (1 if quick else 3) if ref_ok else 0
        for r in range(reps):
            state = RobotState(np.zeros(3), float(rng.uniform(-np.pi, np.pi)),
                               float(rng.uniform(0, lim.max_speed)),
                               float(rng.uniform(-lim.max_yaw_rate, lim.max_yaw_rate)),
                               0.0 if planar else float(rng.uniform(-lim.max_heave_speed,
                                                                    lim.max_heave_speed)))
            goal = np.array([6.0 * np.cos(r), 6.0 * np.sin(r), 0.0 if planar else -0.5])
            planner = HybridPlanner(cfg)
            planner.set_goal(goal)
            for c in range(CYCLES_PER_REP):
                # consecutive cycles, as the node runs them (land: one wavefront replan
                # per guide.replan_period, the other cycles follow the stored path)
                t0 = time.perf_counter()
                planner.plan(state, cloud, medium, lim, c * cfg.control_period)
                times.append(1e3 * (time.perf_counter() - t0))
            # the dynamic window alone, on the very inputs the reference gets
            pts = flatten_to_plane(cloud, 0.0, cfg.land_height_band) if planar else cloud
            obs = cfg.obstacle_set(cloud, state.position, cfg.crop_radius(lim), planar)
            target = state.position + np.array([np.cos(r), np.sin(r),
                                                0.0 if planar else -0.3])
            t0 = time.perf_counter()
            plan_window(state, lim, obs, target, dwa, cfg.control_period, cfg.robot_radius,
                        planar)
            dwa_times.append(1e3 * (time.perf_counter() - t0))
            if r < max(n_ref, 3):
                exact = replace(dwa, exact_clearance=True)
                t0 = time.perf_counter()
                fast = plan_window(state, lim, obs, target, exact, cfg.control_period,
                                   cfg.robot_radius, planar)
                exact_times.append(1e3 * (time.perf_counter() - t0))
            if r < n_ref:
                # timed as textbook code runs: on the raw cloud the user sends
                t0 = time.perf_counter()
                reference_plan(state, lim, pts, target, exact, cfg.control_period,
                               cfg.robot_radius, planar)
                ref_times.append(1e3 * (time.perf_counter() - t0))
                # checked on identical inputs: the reduced points the fast window used
                cmd, idx, scores = reference_plan(state, lim, obs.points, target, exact,
                                                  cfg.control_period, cfg.robot_radius, planar)
                if fast.index < 0 or idx < 0:
                    same.append(fast.index == idx)
                else:
                    # identical choice, or a tie to 1e-9 in the reference's own scores
                    same.append(fast.index == idx or
                                abs(scores[fast.index] - scores[idx]) <= 1e-9)
        row = {'medium': medium, 'points': n, 'rollouts': int(v_s * w_s * vz_s),
               'horizon_s': dwa.horizon_s, **_stats(times),
               'window_median_ms': round(float(np.median(dwa_times)), 3),
               'exact_window_median_ms': round(float(np.median(exact_times)), 3),
               'reference_median_ms': round(float(np.median(ref_times)), 3)
               if ref_times else None,
               'speedup': round(float(np.median(ref_times) / np.median(dwa_times)), 1)
               if ref_times else None,
               'same_command': bool(all(same)) if same else None,
               'reps': reps}
        rows.append(row)
    progress(len(configs), len(configs), 'done', quiet)
    memory = {}
    big = 100_000
    for medium in ('land', 'water'):
        cloud = make_scene(big, medium, seed=99)
        planner = HybridPlanner(base)
        planner.set_goal(np.array([6.0, 1.0, 0.0 if medium == 'land' else -0.5]))
        state = RobotState(np.zeros(3), 0.0, 0.05)
        tracemalloc.start()
        planner.plan(state, cloud, medium, limits[medium], 0.0)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        memory[f'{medium}_peak_mb_100k_points'] = round(peak / 2 ** 20, 2)
    memory['process_max_rss_mb'] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss /
                                         1024.0, 1)
    moving = run_moving(1 if quick else 3, quiet)
    return {'step': rows, 'moving': moving, 'memory': memory,
            'figures': figures(rows, moving)}


def figures(rows: List[Dict], moving: List[Dict]) -> Dict:
    """Read the target figures off the measured rows."""
    def find(medium, n, k):
        return next((r for r in rows if r['medium'] == medium and r['points'] == n and
                     r['rollouts'] == k), None)
    out = {}
    for medium in ('land', 'water'):
        r = find(medium, 10_000, 400)
        out[f'{medium}_median_ms_10k_points_400_rollouts'] = r and r['median_ms']
        r = find(medium, 1_000, 400)
        out[f'{medium}_speedup_1k_points_400_rollouts'] = r and r['speedup']
        a, b = find(medium, 1_000, 400), find(medium, 100_000, 400)
        out[f'{medium}_growth_1k_to_100k'] = round(b['median_ms'] / a['median_ms'], 2) \
            if a and b else None
        r = find(medium, 10_000, 2000)
        out[f'{medium}_median_ms_2000_rollouts_3s'] = r and r['median_ms']
    out['all_same_command'] = all(r['same_command'] in (True, None) for r in rows)
    for r in moving:
        out[f'{r["medium"]}_extra_cycle_ms_{r["movers"]}_moving'] = r['extra_cycle_ms']
        out[f'{r["medium"]}_extra_total_ms_{r["movers"]}_moving'] = r['extra_total_ms']
    return out


def write_step_outputs(result: Dict, out: str) -> List[str]:
    """CSV and PNG of the step suite; returns the files written."""
    os.makedirs(out, exist_ok=True)
    rows = result['step']
    csv_path = write_csv(rows, os.path.join(out, 'step.csv'))
    moving_csv = write_csv(result['moving'], os.path.join(out, 'step_moving.csv'))
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for ax, medium in zip(axes, ('land', 'water')):
        for k in sorted({r['rollouts'] for r in rows if r['medium'] == medium}):
            sel = [r for r in rows if r['medium'] == medium and r['rollouts'] == k]
            ax.plot([r['points'] for r in sel], [r['median_ms'] for r in sel], 'o-',
                    label=f'hybrid step, {k} rollouts')
            ref = [r for r in sel if r['reference_median_ms']]
            if ref:
                ax.plot([r['points'] for r in ref], [r['reference_median_ms'] for r in ref],
                        'x--', label=f'reference DWA, {k} rollouts')
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_xlabel('obstacle points in the cloud')
        ax.set_title(f'{medium} ({"2-D" if medium == "land" else "3-D"})')
        ax.grid(True, which='both', alpha=0.3)
    axes[0].set_ylabel('median time per step [ms]')
    axes[1].legend(fontsize=7)
    fig.suptitle('bench step: planner step time, 3 s horizon', fontsize=10)
    fig.tight_layout()
    png = os.path.join(out, 'step.png')
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return [csv_path, moving_csv, png]
