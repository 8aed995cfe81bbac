"""
Soak: 15 simulated minutes of the closed loop over DDS, goals back and forth across the shore.

The four executables are asked for 8x real time on the demo world in the ideal profile:
the soak is about the ROS graph over a long run (memory, stalls, medium switches, every
goal in turn).  Two cores give the loop 2.3-2.6x when the planner's cycle is slow (8-10
ms offline on the demo), so the wall budget allows for 2.7x; 15 simulated minutes keep
the suite's time in bounds.  The robot profile's closed loop over DDS is
``test_closed_loop``'s demo; its long runs are ``bench quality``'s.  The test sends the
next goal each time the planner reports goal_reached.  Checked: no collision, every goal
reached within its time budget (no stuck state), no process died or logged a traceback,
and the resident memory of the planner and the simulator grows by less than the stated bound
after the first five simulated minutes.  The figures are written to ``soak.json`` in the
test's folder and printed.
"""

import json

from loop_harness import loop_context, Recorder, run_until
import pytest

SIM_MINUTES = 15.0
LEAST_RTF = 2.7                 # the wall budget's real-time factor
RTF = 8.0
GOALS = [(1.0, -1.0, 0.0), (10.0, -2.0, -1.0), (3.0, 3.0, 0.0), (14.0, 0.0, -2.0),
         (0.5, 1.5, 0.0), (12.0, 4.0, -1.5)]
LEG_BUDGET_S = 300.0            # simulated seconds per goal (the longest leg takes ~150)
MEMORY_BOUND_MB = 25.0


@pytest.fixture
def loop(tmp_path):
    yield from loop_context(tmp_path)


def rss_mb(pid: int) -> float:
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def test_soak_fifteen_simulated_minutes_across_the_shore(loop, tmp_path):
    ros, start = loop
    procs = start(rtf=RTF, profile='ideal')
    rec = Recorder(ros, '', GOALS[0])
    legs, memory = [], []
    leg_start, seen = 0.0, 0
    goal_i = 0
    next_sample = 0.0

    def step():
        nonlocal leg_start, seen, goal_i, next_sample
        now = rec.now()
        if now >= next_sample:
            memory.append({'sim_s': round(now, 1),
                           **{n: round(rss_mb(p.pid), 1) for n, p in procs.procs.items()}})
            next_sample = now + 60.0
        new = rec.statuses[seen:]
        seen = len(rec.statuses)
        if 'goal_reached' in new and now - leg_start > 1.0:
            legs.append({'goal': list(rec.goal), 'sim_s': round(now - leg_start, 1)})
            goal_i += 1
            rec.goal = GOALS[goal_i % len(GOALS)]
            rec.send_goal()
            leg_start = now
        assert now - leg_start < LEG_BUDGET_S, (rec.goal, rec.statuses[-5:])
        return now >= SIM_MINUTES * 60.0

    assert run_until(ros, rec, procs, step, SIM_MINUTES * 60.0 / LEAST_RTF + 60.0), \
        (rec.now(), legs)
    figures = {'sim_minutes': round(rec.now() / 60.0, 1), 'goals_reached': len(legs),
               'leg_sim_s_max': max(g['sim_s'] for g in legs),
               'collisions': int(rec.truth['collisions']),
               'min_clearance_m': float(rec.truth['min_clearance_m']),
               'medium_switches': sum(1 for a, b in zip(rec.media, rec.media[1:])
                                      if a != b and 'unknown' not in (a, b)),
               'memory_mb': memory, 'legs': legs}
    growth = {n: max(m[n] for m in memory if m['sim_s'] >= 300.0) -
              next(m[n] for m in memory if m['sim_s'] >= 300.0)
              for n in ('planner', 'fish_sim')}
    figures['rss_growth_after_5_min_mb'] = growth
    (tmp_path / 'soak.json').write_text(json.dumps(figures, indent=1))
    print(json.dumps({k: v for k, v in figures.items() if k not in ('memory_mb', 'legs')}))
    assert figures['collisions'] == 0 and figures['min_clearance_m'] > 0.0
    assert len(legs) >= 6
    assert all(g < MEMORY_BOUND_MB for g in growth.values()), growth
    assert all(c is None for c in procs.alive().values())
    for name in procs.procs:
        assert 'Traceback' not in procs.tail(name, 2000), procs.tail(name)
