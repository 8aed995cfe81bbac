"""
``bench``: benchmarks with numbers, CSV and plots (speed targets live here, not in tests).

    bench step|quality|loop|all [--quick] [--json] [--out DIR] [suite options]

``quality`` (:mod:`bench_quality`): success, collisions and path ratio of the methods on
seeded world families and BARN, in the robot and/or the ideal profile.  ``plant``
(:mod:`bench_plant`): the robot profile's simulator speed and the planner's step on lidar
and sonar data.  ``loop`` (:mod:`bench_loop`): odometry -> cmd_vel
latency of the real nodes over DDS.  ``all`` runs the three in turn and prints one object
with a key per suite.  ``--quick`` makes each suite end within about a minute.

``step``: the hybrid planner step (APF + dynamic window at the shipped sampling) timed on
land (2-D) and under water (3-D), for obstacle clouds of 100 .. 100 000 points and 100 /
400 / 2 000 rollouts over a 3 s horizon: median, p90, p99, max.  The same dynamic window
written the straightforward way (:mod:`bench_reference`) is timed on the raw cloud, as
textbook code gets it, where that takes less than a few seconds (speed-up = its median over
the fast window's on the same states); on identical inputs (the reduced points) it must
choose the same command as the fast window with exact clearance.  Peak memory of one step at
100 000 points is measured with tracemalloc.  Everything runs in this one process on one
core (numpy and the KD-tree are single-threaded here).
"""

import csv
from dataclasses import replace
import json
import math
import os
import platform
import resource
import sys
import time
import tracemalloc
from typing import Dict, List, Optional

import numpy as np

from .bench_reference import reference_plan
from .common import ArgumentParser, fail, shipped_section, UsageError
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


def build_parser() -> ArgumentParser:
    """Build the command-line interface."""
    p = ArgumentParser(prog='bench', description='Planner benchmarks.')
    p.add_argument('suite', choices=['step', 'quality', 'loop', 'plant', 'all'],
                   help='which suite to run (all: step, plant, quality and loop in turn)')
    p.add_argument('--profile', choices=['robot', 'ideal', 'both'], default='robot',
                   help='quality: simulation profile (both: side by side on the same '
                        'worlds)')
    p.add_argument('--quick', action='store_true', help='a preset that ends within a minute')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--out', default='bench_out', help='folder for CSV and PNG output')
    p.add_argument('--reps', type=int, default=None,
                   help='step: repetitions per configuration, each timing 5 consecutive cycles')
    p.add_argument('--per-family', type=int, default=None,
                   help='quality: worlds per family (default 50, --quick 1)')
    p.add_argument('--barn', type=int, default=None,
                   help='quality: BARN worlds (default all 250, --quick 1)')
    p.add_argument('--barn-data', default=None,
                   help='quality, plant: the BARN worlds, a barn_train.npz or "generated" '
                        '(default: $AMPHIBIOUS_BARN, else shared/benchmarks/barn/ beside '
                        'the checkout, else generated)')
    p.add_argument('--steps', type=int, default=None,
                   help='quality: step budget per run, 0.1 s each (default 3000)')
    p.add_argument('--families', default=None,
                   help='quality: comma-separated families (default: all; --quick: four)')
    p.add_argument('--methods', default=None,
                   help='quality: comma-separated methods (default: every method of the '
                        'profile)')
    p.add_argument('--current', type=float, default=0.0,
                   help='quality: water current across every start-goal line, m/s (the '
                        'robot profile feels it; default 0)')
    p.add_argument('--workers', type=int, default=os.cpu_count() or 1,
                   help='quality: worker processes (default: one per core)')
    p.add_argument('--cycles', type=int, default=None,
                   help='loop: measured cycles per configuration (default 1000, --quick 150)')
    return p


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


def _progress(i: int, n: int, label: str, quiet: bool) -> None:
    if quiet:
        return
    if not sys.stderr.isatty():
        # a log, not a terminal: one line per 10 % instead of a redrawn bar
        if n and (i == n or i * 10 // n != (i - 1) * 10 // n):
            sys.stderr.write(f'bench: {i}/{n} {label}\n')
        return
    width = 30
    done = int(width * i / max(n, 1))
    sys.stderr.write(f'\r[{"#" * done}{"." * (width - done)}] {i}/{n} {label:40s}')
    sys.stderr.flush()
    if i == n:
        sys.stderr.write('\n')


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
        _progress(ci, len(configs), f'{medium} {n} pts {k} rollouts', quiet)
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
    _progress(len(configs), len(configs), 'done', quiet)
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
    return {'step': rows, 'memory': memory, 'figures': figures(rows)}


def figures(rows: List[Dict]) -> Dict:
    """Read the issue's target figures off the measured rows."""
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
    return out


def _write_csv(rows: List[Dict], path: str) -> str:
    """Write rows of one table (the keys of the first are the columns); return the path."""
    with open(path, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    return path


def write_outputs(result: Dict, out: str) -> List[str]:
    """CSV and PNG of the step suite; returns the files written."""
    os.makedirs(out, exist_ok=True)
    rows = result['step']
    csv_path = _write_csv(rows, os.path.join(out, 'step.csv'))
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
    return [csv_path, png]


def _barn_data(args) -> Optional[str]:
    """Return the BARN file ``--barn-data`` and the environment choose (None: generated)."""
    from .bench_worlds import find_barn_data
    try:
        return find_barn_data(args.barn_data)
    except FileNotFoundError as e:
        fail('bench', UsageError(f'{e} (--barn-data or AMPHIBIOUS_BARN: a barn_train.npz, '
                                 'or "generated" for the project\'s own BARN-style worlds)'))


def quality(args) -> Dict:
    """Run the quality suite and write its CSV, JSON-ready summary and plots."""
    from .bench_quality import BARN_TIME_LIMIT_S, plot_quality, run_quality, summarise
    from .bench_worlds import DEMO_FAMILY, FAMILIES
    quick_families = ('obstacle_on_line', 'u_trap', 'cluttered_forest', 'shore_crossing')
    families = tuple(args.families.split(',')) if args.families else \
        (quick_families if args.quick else FAMILIES)
    unknown = sorted(set(families) - set(FAMILIES) - {DEMO_FAMILY})
    if unknown:
        fail('bench', UsageError(f'unknown families {unknown} (choose from '
                                 f'{", ".join(FAMILIES + (DEMO_FAMILY,))})'))
    from ..sim.loop import METHODS
    methods = tuple(args.methods.split(',')) if args.methods else None
    if methods and (set(methods) - set(METHODS) or 'hybrid' not in methods):
        fail('bench', UsageError(f'--methods must name hybrid and only methods of '
                                 f'{", ".join(METHODS)}, got {args.methods}'))
    if not (math.isfinite(args.current) and 0.0 <= args.current <= 1.0):
        fail('bench', UsageError(f'--current must be a speed in [0, 1] m/s, got '
                                 f'{args.current}'))
    per = args.per_family if args.per_family is not None else (1 if args.quick else 50)
    barn = args.barn if args.barn is not None else (1 if args.quick else 250)
    steps = args.steps or 3000
    for name, v in (('--per-family', per), ('--barn', barn), ('--steps', steps),
                    ('--workers', args.workers)):
        if v < (1 if name in ('--steps', '--workers') else 0):
            fail('bench', UsageError(f'{name} must be positive'))
    from .bench_worlds import GENERATED_BARN
    barn_data = _barn_data(args)
    profiles = ('robot', 'ideal') if args.profile == 'both' else (args.profile,)
    runs = run_quality(per, barn, steps, args.workers, families,
                       progress=lambda i, n, w: _progress(i, n, w, False),
                       profiles=profiles, current=args.current, methods=methods,
                       barn_data=barn_data)
    summary = summarise(runs)
    files, artefact_error = [], None
    try:                # an hour of runs is not lost to a full disk: the JSON still comes
        os.makedirs(args.out, exist_ok=True)
        files.append(_write_csv(runs, os.path.join(args.out, 'quality_runs.csv')))
        files += plot_quality(runs, summary, args.out, gallery=0 if args.quick else 4,
                              barn_data=barn_data)
    except Exception as e:  # noqa: B902 - disk full, a plotting fault: keep the results
        artefact_error = f'{type(e).__name__}: {e}'

    def pick(family, method, key, profile):
        return next((s[key] for s in summary if s['family'] == family and
                     s['method'] == method and s['profile'] == profile), None)
    figs = {'barn_time_limit_scaled_s': round(BARN_TIME_LIMIT_S, 1),
            'step_budget_s': steps * 0.1, 'current_mps': args.current}
    for profile in profiles:
        fams = [s['family'] for s in summary if s['method'] == 'hybrid' and
                s['profile'] == profile and s['family'] not in ('all_families', 'barn')]
        figs[profile] = {
            'hybrid_success_all': pick('all_families', 'hybrid', 'success_rate', profile),
            'hybrid_collisions_all': pick('all_families', 'hybrid', 'collision_rate',
                                          profile),
            'hybrid_worst_family': min(((pick(f, 'hybrid', 'success_rate', profile), f)
                                        for f in fams), default=None),
            'hybrid_barn_success': pick('barn', 'hybrid', 'success_rate', profile),
            'hybrid_barn_collisions': pick('barn', 'hybrid', 'collision_rate', profile),
            'hybrid_path_ratio_median': pick('all_families', 'hybrid', 'path_ratio_median',
                                             profile),
            'hybrid_contacts': sum(s['contacts'] for s in summary if s['method'] == 'hybrid'
                                   and s['profile'] == profile
                                   and s['family'] != 'all_families')}
        if profile == 'ideal':
            figs[profile]['traditional_apf_success_u_trap'] = pick(
                'u_trap', 'traditional_apf', 'success_rate', profile)
    out = {'summary': summary, 'runs': len(runs), 'figures': figs, 'files': files,
           'per_family': per, 'barn_worlds': barn, 'steps': steps,
           'barn_source': barn_data or GENERATED_BARN,
           'families': list(families), 'profiles': list(profiles)}
    if artefact_error:
        out['artefact_error'] = artefact_error
    return out


def loop(args) -> Dict:
    """Run the loop suite and write its CSV and plot."""
    from .bench_loop import run_loop
    result = run_loop(args.quick, make_scene, args.out,
                      lambda i, n, label: _progress(i, n, label, False), args.cycles)
    os.makedirs(args.out, exist_ok=True)
    rows = result['loop']
    csv_path = _write_csv([{k: (v if not isinstance(v, dict) else json.dumps(v))
                            for k, v in r.items()} for r in rows],
                          os.path.join(args.out, 'loop.csv'))
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    labels = [f'{r["medium"]} {r["rate_hz"]:g} Hz' for r in rows]
    x = np.arange(len(rows))
    bars = (('latency_p50_ms', 'p50'), ('latency_p99_ms', 'p99'), ('latency_max_ms', 'max'),
            ('callback_latency_p99_ms', 'p99 at the Python callback'))
    for j, (key, name) in enumerate(bars):
        ax.bar(x + 0.2 * (j - 1.5), [r[key] for r in rows], 0.2, label=name,
               hatch='//' if key.startswith('callback') else None)
    ax.axhline(10.0, color='k', ls='--', lw=1, label='target p99 10 ms')
    ax.set_xticks(x)
    ax.set_xticklabels(labels)
    ax.set_ylabel('odometry -> cmd_vel latency [ms]')
    ax.set_title(f'bench loop: real nodes over DDS, 10 000-point clouds, '
                 f'{result["cycles_per_config"]} cycles each')
    ax.legend(fontsize=8)
    fig.tight_layout()
    png = os.path.join(args.out, 'loop_latency.png')
    fig.savefig(png, dpi=110)
    plt.close(fig)
    result['files'] = [csv_path, png, result['node_log']]
    return result


def _print_step(result: Dict) -> None:
    for r in result['step']:
        print(f'{r["medium"]:5s} {r["points"]:>7d} pts {r["rollouts"]:>5d} rollouts: '
              f'median {r["median_ms"]:8.2f} ms  p99 {r["p99_ms"]:8.2f} ms  '
              f'reference {r["reference_median_ms"]} ms  speed-up {r["speedup"]}  '
              f'same command {r["same_command"]}')
    print('memory:', result['memory'])


def _print_quality(result: Dict) -> None:
    for s in result['summary']:
        print(f'{s["family"]:22s} {s["method"]:16s} {s["profile"]:6s} n={s["worlds"]:3d} '
              f'success '
              f'{s["success_rate"]:.2f} collisions {s["collision_rate"]:.2f} path ratio '
              f'{s["path_ratio_median"]} (p90 {s["path_ratio_p90"]}) time '
              f'{s["time_to_goal_median_s"]} s  min clearance {s["min_clearance_m"]}  '
              f'contacts {s["contacts"]}  virtual goals {s["virtual_goals_mean"]}')


def _print_plant(result: Dict) -> None:
    for r in result['plant']:
        print(f'{r["world"]:24s} {r["geoms"]:4d} geoms: plant + sensors '
              f'{r["real_time_factor"]:6.1f}x real time (plant alone '
              f'{r["plant_only_factor"]:6.1f}x)')
    for r in result['sensor_step']:
        print(f'{r["medium"]:5s} {r["sensor"]} ({r["beams"]} beams, {r["points_median"]} '
              f'returns): step median {r["median_ms"]} ms p99 {r["p99_ms"]} ms')


def _print_loop(result: Dict) -> None:
    for r in result['loop']:
        print(f'{r["medium"]:5s} {r["rate_hz"]:4g} Hz {r["points"]} pts: latency p50 '
              f'{r["latency_p50_ms"]} ms p99 {r["latency_p99_ms"]} ms max '
              f'{r["latency_max_ms"]} ms (at the Python callback: p99 '
              f'{r["callback_latency_p99_ms"]} ms); dropped {r["dropped_cycles"]}/'
              f'{r["cycles"]}; CPU share {r["cpu_share"]}; host steal {r["host_steal_ms"]} ms')


def _run_suite(suite: str, args) -> Dict:
    if suite == 'quality':
        result = quality(args)
        printer = _print_quality
    elif suite == 'loop':
        result = loop(args)
        printer = _print_loop
    elif suite == 'plant':
        from .bench_plant import run_plant
        result = run_plant(args.quick, lambda i, n, label: _progress(i, n, label, False),
                           _barn_data(args))
        result['files'] = [_write_csv(result[key], os.path.join(args.out, f'{key}.csv'))
                           for key in ('plant', 'sensor_step')]
        printer = _print_plant
    else:
        result = run_step(args.quick, args.reps, False)   # progress goes to stderr
        result['files'] = write_outputs(result, args.out)
        printer = _print_step
    if not args.json:
        printer(result)
        print('figures:', result['figures'])
        print('written:', ', '.join(result['files']))
    return result


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of the ``bench`` executable."""
    args = build_parser().parse_args(argv)
    try:
        if args.reps is not None and args.reps < 1:
            raise UsageError('--reps must be >= 1')
        if args.cycles is not None and args.cycles < 10:
            raise UsageError('--cycles must be >= 10')
        # before the run, not after an hour of it
        try:
            os.makedirs(args.out, exist_ok=True)
        except OSError as e:
            raise UsageError(f'--out {args.out}: cannot create the folder ({e.strerror})') \
                from None
        if not os.access(args.out, os.W_OK):
            raise UsageError(f'--out {args.out}: the folder is not writable')
    except UsageError as e:
        fail('bench', e)
    t0 = time.perf_counter()
    suites = ('step', 'plant', 'quality', 'loop') if args.suite == 'all' else (args.suite,)
    parts = {}
    for suite in suites:
        ts = time.perf_counter()
        parts[suite] = _run_suite(suite, args)
        parts[suite]['wall_time_s'] = round(time.perf_counter() - ts, 1)
    result = parts[suites[0]] if len(suites) == 1 else dict(parts)
    result['machine'] = {'python': platform.python_version(), 'numpy': np.__version__,
                         'cpu': platform.processor() or platform.machine(),
                         'cores': os.cpu_count()}
    result['wall_time_s'] = round(time.perf_counter() - t0, 1)
    result['suite'] = args.suite
    result['quick'] = args.quick
    if args.json:
        print(json.dumps(result))
    failed = [f'{name}: {part["artefact_error"]}' for name, part in parts.items()
              if part.get('artefact_error')]
    for line in failed:
        sys.stderr.write(f'bench: error: could not write the output of {line}\n')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
