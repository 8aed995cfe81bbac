"""
Soak: the closed loop over DDS through four goals back and forth across the shore.

The four executables are asked for 8x real time on a short crossing world
(``test/worlds/short_crossing.yaml``) in the ideal profile:
the soak is about the ROS graph over a long run (memory, stalls, medium switches, every
goal in turn), about four simulated minutes.  The test sends the next goal each time the
planner reports goal_reached and ends when the last is reached: its length is set by
simulated time, not by how fast the host runs the loop (two cores give it 2.3-2.6x); the
wall-clock limit only catches a loop that stops advancing.  The robot profile's closed
loop over DDS is ``test_closed_loop``'s demo; its long runs are ``bench quality``'s.
Checked: no collision, every goal reached within its simulated time budget (no stuck
state), no process died or logged a traceback, and the resident memory of the planner and
the simulator grows by less than the stated bound after the first two simulated minutes.
The figures are written to ``soak.json`` in the test's folder and printed.
"""

import json

from loop_harness import loop_context, Recorder, run_until, SHORT_CROSSING
import pytest
from ros_harness import proc_status

RTF = 8.0
WALL_LIMIT_S = 1200.0           # a loop slower than real time over the whole round: stalled
GOALS = [(1.0, -1.0, 0.0), (5.0, 0.5, -0.6), (0.5, 1.0, 0.0), (5.5, -1.0, -1.0)]
LEG_BUDGET_S = 300.0            # simulated seconds per goal (the longest leg takes ~150)
MEMORY_BOUND_MB = 25.0
WARM_UP_S = 120.0               # simulated; memory growth is judged after it
SAMPLE_S = 30.0


@pytest.fixture
def loop(tmp_path):
    yield from loop_context(tmp_path)


def rss_mb(pid: int) -> float:
    kb = proc_status(pid, 'VmRSS')
    return float('nan') if kb is None else int(kb) / 1024.0


def test_soak_four_goals_across_the_shore(loop, tmp_path):
    ros, start = loop
    procs = start(rtf=RTF, profile='ideal', world=SHORT_CROSSING)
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
            next_sample = now + SAMPLE_S
        new = rec.statuses[seen:]
        seen = len(rec.statuses)
        if 'goal_reached' in new and now - leg_start > 1.0:
            legs.append({'goal': list(rec.goal), 'sim_s': round(now - leg_start, 1)})
            goal_i += 1
            rec.goal = GOALS[goal_i % len(GOALS)]
            rec.send_goal()
            leg_start = now
        assert now - leg_start < LEG_BUDGET_S, (rec.goal, rec.statuses[-5:])
        return len(legs) >= len(GOALS)

    assert run_until(ros, rec, procs, step, WALL_LIMIT_S), (rec.now(), legs)
    memory.append({'sim_s': round(rec.now(), 1),
                   **{n: round(rss_mb(p.pid), 1) for n, p in procs.procs.items()}})
    figures = {'sim_minutes': round(rec.now() / 60.0, 1), 'goals_reached': len(legs),
               'leg_sim_s_max': max(g['sim_s'] for g in legs),
               'collisions': int(rec.truth['collisions']),
               'min_clearance_m': float(rec.truth['min_clearance_m']),
               'medium_switches': sum(1 for a, b in zip(rec.media, rec.media[1:])
                                      if a != b and 'unknown' not in (a, b)),
               'memory_mb': memory, 'legs': legs}
    growth = {n: max(m[n] for m in memory if m['sim_s'] >= WARM_UP_S) -
              next(m[n] for m in memory if m['sim_s'] >= WARM_UP_S)
              for n in ('planner', 'fish_sim')}
    figures['rss_growth_after_warm_up_mb'] = growth
    (tmp_path / 'soak.json').write_text(json.dumps(figures, indent=1))
    print(json.dumps({k: v for k, v in figures.items() if k not in ('memory_mb', 'legs')}))
    assert figures['collisions'] == 0 and figures['min_clearance_m'] > 0.0
    assert len(legs) == len(GOALS)
    assert all(g < MEMORY_BOUND_MB for g in growth.values()), growth
    assert all(c is None for c in procs.alive().values())
    for name in procs.procs:
        assert 'Traceback' not in procs.tail(name, 2000), procs.tail(name)
