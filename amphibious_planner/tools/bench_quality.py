"""
``bench quality``: success, collisions and path quality of the methods, per profile.

Every world (seeded families of :mod:`bench_worlds`, and BARN) is run with each method of
``simulate`` under the same step budget, in the ``robot`` profile (``dwa`` and ``hybrid``:
the point-robot methods have no plant) and/or the ``ideal`` one (all four); the path ratio
divides the path length by the grid shortest path of :mod:`shortest_path` (among moving
obstacles, of the world as it starts).  The ``moving`` family runs again as
``hybrid_water_only`` (motion prediction under water only) and ``hybrid_static``
(prediction and free-space clearing off), side by side; the ``all_families`` rows are the static
families.  In the robot
profile a run succeeds when the planner reports the goal and the true position is within
the world's tolerance, with no contact.  Runs go to a process pool (one per core).
"""

from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
import math
import os
from typing import Dict, List, Optional, Tuple

import numpy as np

from .bench_worlds import (barn_data_arg, barn_keys, barn_world, DEMO_FAMILY, FAMILIES,
                           family_world, GENERATED_BARN, with_cross_current)
from .common import progress, shipped_section, UsageError, write_csv
from .shortest_path import shortest_path_length
from ..sim.loop import METHODS, POINT_METHODS, simulate, SimulationSettings

#: The ``moving`` family's worlds are run again as these methods: the hybrid planner with
#: motion prediction under water only (``tracking.on_land`` off; by default it predicts on
#: land too), and with prediction and free-space clearing both off (a static world, as the
#: paper has it).
TRACKING_VARIANT = 'hybrid_water_only'
TRACKING_OVERRIDES = {'tracking.enabled': True, 'tracking.on_land': False}
STATIC_VARIANT = 'hybrid_static'
STATIC_OVERRIDES = {'tracking.enabled': False, 'guide.clear_free_space': False}
#: Every method a run may have, in the order the plots list them.
RUN_METHODS = METHODS + (TRACKING_VARIANT, STATIC_VARIANT)
#: A run that has not come 5 cm closer to the goal for this long (simulated) ends 'stuck'.
STUCK_S = 120.0
#: BARN's 100 s limit is for a 2 m/s Jackal; the fish crawls at 0.13 m/s on land.
BARN_TIME_LIMIT_S = 100.0 * 2.0 / 0.13


@dataclass
class Run:
    """One world x method x profile."""

    suite: str
    family: str
    world: str
    key: int
    method: str
    profile: str
    reached: bool
    collided: bool
    status: str
    path_length_m: float
    shortest_m: float
    path_ratio: Optional[float]
    time_to_goal_s: Optional[float]
    min_clearance_m: float
    virtual_goals: int
    contacts: int
    max_penetration_m: float
    odometry_error_m: float
    current_mps: float


def _configs():
    return (shipped_section('planner'), shipped_section('dynamics_server'),
            shipped_section('environment_detector'))


def methods_of(profile: str, wanted: Optional[Tuple[str, ...]] = None) -> Tuple[str, ...]:
    """Return the methods run in ``profile`` (of ``wanted``, default all)."""
    ms = METHODS if profile == 'ideal' else tuple(m for m in METHODS
                                                  if m not in POINT_METHODS)
    return tuple(m for m in ms if wanted is None or m in wanted)


def _job_world(suite: str, family: str, key: int, current: float,
               barn_data: Optional[str] = None):
    """Return the world of one job and the run's seed."""
    if suite == 'barn':
        world = barn_world(barn_data, key)
    else:
        world = family_world(family, key)
    if current:
        # across the start-goal line, to the left for even keys and the right for odd ones
        world = with_cross_current(world, current, 1 if key % 2 == 0 else -1)
    return world, key if family == DEMO_FAMILY else 0


def _run_world(job: Tuple) -> List[Dict]:
    suite, family, key, steps, profiles, current, methods, barn_data = job
    world, seed = _job_world(suite, family, key, current, barn_data)
    planner, dynamics, detector = _configs()
    planner = dict(planner)
    planner['apf.max_iterations'] = steps          # the same step budget for every method
    shortest = shortest_path_length(world)
    out = []
    for profile in profiles:
        runs = [(m, m, planner) for m in methods_of(profile, methods)]
        if family == 'moving':          # the same worlds with prediction, and with neither
            runs += [(TRACKING_VARIANT, 'hybrid', dict(planner, **TRACKING_OVERRIDES)),
                     (STATIC_VARIANT, 'hybrid', dict(planner, **STATIC_OVERRIDES))]
        for label, method, values in runs:
            res = simulate(world, method, values, dynamics, detector,
                           SimulationSettings(max_time_s=steps * 0.1, stuck_time_s=STUCK_S,
                                              profile=profile, seed=seed))
            ok = res.reached and not res.collided
            ratio = res.path_length_m / shortest if ok and math.isfinite(shortest) and \
                shortest > 0 else None
            out.append(asdict(Run(suite, family, world.name, key, label, profile, bool(ok),
                                  res.collided, res.status, round(res.path_length_m, 4),
                                  round(shortest, 4),
                                  None if ratio is None else round(ratio, 4),
                                  round(res.sim_time_s, 2) if ok else None,
                                  round(res.min_clearance_m, 4), res.virtual_goals,
                                  int(res.contacts), round(res.max_penetration_m, 5),
                                  round(res.odometry_error_m, 4), float(current))))
    return out


def jobs(per_family: int, barn: int, steps: int, families=FAMILIES, seed: int = 0,
         profiles: Tuple[str, ...] = ('robot',), current: float = 0.0,
         methods: Optional[Tuple[str, ...]] = None,
         barn_data: Optional[str] = None) -> List[Tuple]:
    """
    Return the list of (suite, family, key, step budget, profiles, current, methods, BARN).

    ``current`` (m/s): every world's water flows across its start-goal line at this speed.
    ``methods``: run only these (default: every method the profile has).
    ``barn_data``: the BARN file, or None for the generated worlds (:func:`find_barn_data`).
    """
    out = [('family', f, seed * 1000 + i, steps, profiles, current, methods, None)
           for f in families for i in range(per_family)]
    if barn:
        out += [('barn', 'barn', i, steps, profiles, current, methods, barn_data)
                for i in barn_keys(barn_data, barn)]
    return out


def run_quality(per_family: int, barn: int, steps: int, workers: int,
                families=FAMILIES, progress=None,
                profiles: Tuple[str, ...] = ('robot',), current: float = 0.0,
                methods: Optional[Tuple[str, ...]] = None,
                barn_data: Optional[str] = None) -> List[Dict]:
    """Run every job on a pool; return the flat list of runs."""
    todo = jobs(per_family, barn, steps, families, profiles=profiles, current=current,
                methods=methods, barn_data=barn_data)
    runs: List[Dict] = []
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for i, rows in enumerate(pool.map(_run_world, todo, chunksize=1)):
            runs.extend(rows)
            if progress:
                progress(i + 1, len(todo), rows[0]['world'])
    return runs


def summarise(runs: List[Dict]) -> List[Dict]:
    """Per family (and 'all', and 'barn') x method x profile: rates, ratios, clearances."""
    groups: Dict[Tuple[str, str, str], List[Dict]] = {}
    for r in runs:
        groups.setdefault((r['family'], r['method'], r['profile']), []).append(r)
        if r['suite'] == 'family' and r['family'] != 'moving':   # the static ones
            groups.setdefault(('all_families', r['method'], r['profile']), []).append(r)
    out = []
    for (family, method, profile), rs in sorted(groups.items()):
        ratios = [r['path_ratio'] for r in rs if r['path_ratio'] is not None]
        times = [r['time_to_goal_s'] for r in rs if r['time_to_goal_s'] is not None]
        out.append({'family': family, 'method': method, 'profile': profile,
                    'worlds': len(rs),
                    'success_rate': round(sum(r['reached'] for r in rs) / len(rs), 4),
                    'collision_rate': round(sum(r['collided'] for r in rs) / len(rs), 4),
                    'path_ratio_median': round(float(np.median(ratios)), 4) if ratios else None,
                    'path_ratio_p90': round(float(np.percentile(ratios, 90)), 4)
                    if ratios else None,
                    'time_to_goal_median_s': round(float(np.median(times)), 2) if times
                    else None,
                    'min_clearance_m': round(min(r['min_clearance_m'] for r in rs), 4),
                    'contacts': int(sum(r['contacts'] for r in rs)),
                    'max_penetration_m': round(max(r['max_penetration_m'] for r in rs), 5),
                    'odometry_error_p90_m': round(float(np.percentile(
                        [r['odometry_error_m'] for r in rs], 90)), 4),
                    'virtual_goals_mean': round(float(np.mean(
                        [r['virtual_goals'] for r in rs])), 2)})
    return out


def plot_quality(runs: List[Dict], summary: List[Dict], out: str, gallery: int = 4,
                 barn_data: Optional[str] = None) -> List[str]:
    """Success bars, path-ratio boxes and a gallery of failed hybrid runs, per profile."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    files = []
    fams = sorted({s['family'] for s in summary})
    combos = sorted({(s['profile'], s['method']) for s in summary},
                    key=lambda c: (c[0] != 'robot', RUN_METHODS.index(c[1])))
    fig, ax = plt.subplots(figsize=(12, 4.5))
    width = 0.8 / len(combos)
    for j, (profile, m) in enumerate(combos):
        vals = [next((s['success_rate'] for s in summary if s['family'] == f and
                      s['method'] == m and s['profile'] == profile), 0.0) for f in fams]
        ax.bar(np.arange(len(fams)) + j * width, vals, width, label=f'{m} ({profile})',
               hatch='//' if profile == 'ideal' else None)
    ax.set_xticks(np.arange(len(fams)) + 0.4 - width / 2)
    ax.set_xticklabels(fams, rotation=25, ha='right', fontsize=8)
    ax.set_ylabel('success rate')
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7, ncol=3)
    ax.set_title('bench quality: success by family, method and profile')
    fig.tight_layout()
    files.append(os.path.join(out, 'quality_success.png'))
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 4))
    data = [[r['path_ratio'] for r in runs if r['method'] == m and r['profile'] == profile
             and r['path_ratio']] for profile, m in combos]
    ax.boxplot([d if d else [np.nan] for d in data])
    ax.set_xticks(np.arange(1, len(combos) + 1))
    ax.set_xticklabels([f'{m}\n({profile})' for profile, m in combos], fontsize=8)
    ax.set_ylabel('path length / shortest path')
    ax.set_title('path ratio of successful runs')
    fig.tight_layout()
    files.append(os.path.join(out, 'quality_path_ratio.png'))
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)

    from .plotting import plot_run
    failed = [r for r in runs if r['method'] == 'hybrid' and not r['reached']][:gallery]
    planner, dynamics, detector = _configs()
    for r in failed:
        world, seed = _job_world(r['suite'], r['family'], int(r['key']), r['current_mps'],
                                 barn_data)
        res = simulate(world, 'hybrid', planner, dynamics, detector,
                       SimulationSettings(max_time_s=300.0, profile=r['profile'], seed=seed))
        files.append(os.path.join(out, f'failed_{r["world"]}_{r["profile"]}.png'))
        plot_run(world, res, files[-1])
    return files


__all__ = ['run_quality', 'summarise', 'plot_quality', 'jobs', 'BARN_TIME_LIMIT_S']


def quality_suite(args) -> Dict:
    """
    Run the quality suite for ``bench``'s arguments; write its CSV and plots.

    :raises UsageError: an argument out of its range.
    """
    quick_families = ('obstacle_on_line', 'u_trap', 'cluttered_forest', 'shore_crossing')
    families = tuple(args.families.split(',')) if args.families else \
        (quick_families if args.quick else FAMILIES)
    unknown = sorted(set(families) - set(FAMILIES) - {DEMO_FAMILY})
    if unknown:
        raise UsageError(f'unknown families {unknown} (choose from '
                         f'{", ".join(FAMILIES + (DEMO_FAMILY,))})')
    methods = tuple(args.methods.split(',')) if args.methods else None
    if methods and (set(methods) - set(METHODS) or 'hybrid' not in methods):
        raise UsageError(f'--methods must name hybrid and only methods of '
                         f'{", ".join(METHODS)}, got {args.methods}')
    if not (math.isfinite(args.current) and 0.0 <= args.current <= 1.0):
        raise UsageError(f'--current must be a speed in [0, 1] m/s, got '
                         f'{args.current}')
    per = args.per_family if args.per_family is not None else (1 if args.quick else 50)
    barn = args.barn if args.barn is not None else (1 if args.quick else 250)
    steps = args.steps or 3000
    for name, v in (('--per-family', per), ('--barn', barn), ('--steps', steps),
                    ('--workers', args.workers)):
        if v < (1 if name in ('--steps', '--workers') else 0):
            raise UsageError(f'{name} must be positive')
    barn_data = barn_data_arg(args.barn_data)
    profiles = ('robot', 'ideal') if args.profile == 'both' else (args.profile,)
    runs = run_quality(per, barn, steps, args.workers, families,
                       progress=progress,
                       profiles=profiles, current=args.current, methods=methods,
                       barn_data=barn_data)
    summary = summarise(runs)
    files, artefact_error = [], None
    try:                # an hour of runs is not lost to a full disk: the JSON still comes
        os.makedirs(args.out, exist_ok=True)
        files.append(write_csv(runs, os.path.join(args.out, 'quality_runs.csv')))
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
                s['profile'] == profile and
                s['family'] not in ('all_families', 'barn', 'moving')]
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
        if 'moving' in families:
            figs[profile]['moving'] = {
                m: {k: pick('moving', m, k, profile)
                    for k in ('success_rate', 'collision_rate', 'contacts',
                              'time_to_goal_median_s')}
                for m in ('hybrid', TRACKING_VARIANT, STATIC_VARIANT)}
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
