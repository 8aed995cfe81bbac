"""The compiled kernels give what their numpy forms give; the planner runs without numba."""

import subprocess
import sys
from types import SimpleNamespace

from amphibious_planner.core import jit, mover_distances, tracking_kernels
from amphibious_planner.core.config import planner_config
from amphibious_planner.core.critics import PredictedClearanceCritic, segment_distances
from amphibious_planner.core.tracking import _match_nearest, ObjectTracker
from amphibious_planner.sim.perception import sample_cylinder, sample_sphere
import numpy as np
import pytest


def by_centre(centres, *others):
    """Sort rows by centre (the two forms may list the same objects in another order)."""
    order = np.lexsort(np.asarray(centres).T[::-1])
    return [np.asarray(a)[order] for a in (centres,) + others]


def scene(rng, planar: bool) -> np.ndarray:
    """Return posts (land) or balls (water), two side by side, a wall, noise, NaN rows."""
    parts = []
    for _ in range(rng.integers(3, 9)):
        c = rng.uniform(-4.0, 4.0, 3)
        r = rng.uniform(0.1, 0.4)
        parts.append(sample_cylinder(c[:2], r, -0.3, 0.3, 0.05) if planar else
                     sample_sphere(c, r, 0.05))
    a = rng.uniform(-3.0, 3.0, 3)
    for side in (-1.0, 1.0):                   # two side by side: one group, cut in two
        c = a + [0.0, side * 0.33, 0.0]
        parts.append(sample_cylinder(c[:2], 0.2, -0.3, 0.3, 0.05) if planar else
                     sample_sphere(c, 0.2, 0.05))
    wall = np.stack([np.linspace(-4, 4, 200), np.full(200, 4.5), np.zeros(200)], axis=1)
    parts.append(wall)
    pts = np.concatenate(parts) + rng.normal(0.0, 0.005, (sum(map(len, parts)), 3))
    pts[rng.integers(0, len(pts), 5)] = np.nan
    return pts


@pytest.fixture
def params_tracking(params):
    return planner_config(dict(params['planner'], **{'tracking.enabled': True,
                                                     'tracking.on_land': True})).tracking


def test_the_kernels_are_compiled_here():
    # the suite runs the shipped (compiled) path; the numpy forms are run explicitly
    assert jit.COMPILED
    assert jit.compile_kernels() < 5.0          # cached by now: loading, not compiling


@pytest.mark.parametrize('planar', [True, False])
def test_candidate_objects_are_those_of_the_numpy_form(params_tracking, planar):
    rng = np.random.default_rng(7 if planar else 8)
    compiled, numpy_form = ObjectTracker(params_tracking), ObjectTracker(params_tracking)
    numpy_form.compiled = False
    dims = 2 if planar else 3
    found = 0
    for _ in range(25):
        pts = scene(rng, planar)
        for centre, reach in ((None, np.inf), (rng.uniform(-1, 1, 3), 3.5)):
            a = compiled._objects(pts, 0.05, 0.15, dims, 0.0, centre, reach)
            b = numpy_form._objects(pts, 0.05, 0.15, dims, 0.0, centre, reach)
            assert len(a) == len(b)
            if not len(a):
                continue
            found += len(a)
            ca, ra = by_centre(a.centres, a.radii)
            cb, rb = by_centre(b.centres, b.radii)
            np.testing.assert_allclose(ca, cb, atol=1e-9)
            np.testing.assert_allclose(ra, rb, atol=1e-9)
            sizes_a = sorted(len(m) for m in a.means)
            assert sizes_a == sorted(len(m) for m in b.means)
            assert all(m.shape[1] == dims for m in a.means)
    assert found > 100                          # the scenes do have objects to compare


def test_nearest_first_matching_is_that_of_the_numpy_form():
    rng = np.random.default_rng(3)
    for _ in range(500):
        o, t, d = rng.integers(0, 10), rng.integers(1, 10), rng.integers(2, 4)
        # on a 0.1 m lattice: many pairs tie in distance
        centres = rng.uniform(-1, 1, (o, d)).round(1)
        tracks = rng.uniform(-1, 1, (t, d)).round(1)
        radii, track_radii = rng.uniform(0, 0.4, o), rng.uniform(0, 0.4, t)
        reach = rng.uniform(0, 0.8, t)
        np.testing.assert_array_equal(
            tracking_kernels.match_nearest(centres, radii, tracks, reach, track_radii),
            _match_nearest(centres, radii, tracks, reach, track_radii))


@pytest.mark.parametrize('planar', [True, False])
def test_tracks_of_crossing_movers_are_those_of_the_numpy_form(params_tracking, planar):
    compiled, numpy_form = ObjectTracker(params_tracking), ObjectTracker(params_tracking)
    numpy_form.compiled = False
    seen = 0
    for k in range(120):
        t = 0.1 * k
        a = np.array([2.0, -1.2, 0.0]) + t * np.array([0.0, 0.1, 0.0])
        b = np.array([2.4, 1.2, 0.2]) + t * np.array([0.0, -0.08, 0.0])
        still = np.array([1.0, 0.6, -0.2])
        cloud = np.concatenate([
            sample_cylinder(c[:2], 0.2, -0.3, 0.3, 0.05) if planar else sample_sphere(c, 0.2, 0.05)
            for c in (a, b, still)])
        ma = compiled.track(cloud, 0.05, 0.15, planar, np.zeros(3), t, 6.0)
        mb = numpy_form.track(cloud, 0.05, 0.15, planar, np.zeros(3), t, 6.0)
        assert len(ma) == len(mb)
        if len(ma):
            seen += 1
            for x, y in zip(by_centre(ma.centres, ma.velocities, ma.radii),
                            by_centre(mb.centres, mb.velocities, mb.radii)):
                np.testing.assert_allclose(x, y, atol=1e-9)
        xa, va, pa = by_centre(compiled.x, compiled.v, compiled.p00)
        xb, vb, pb = by_centre(numpy_form.x, numpy_form.v, numpy_form.p00)
        np.testing.assert_allclose(xa, xb, atol=1e-9)
        np.testing.assert_allclose(va, vb, atol=1e-9)
        np.testing.assert_allclose(pa, pb, atol=1e-12)
    assert seen > 60                            # both movers followed most of the way


def critic(rng, n, hold=True):
    movers = SimpleNamespace(centres=rng.uniform(-3, 3, (n, 3)),
                             velocities=rng.uniform(-0.2, 0.2, (n, 3)),
                             radii=rng.uniform(0.1, 0.4, n))
    return PredictedClearanceCritic(movers, 0.25, 0.1, 1.0, 0.1,
                                    hold_s=2.0 if hold else 0.0, hold_distance=1.0)


@pytest.mark.parametrize('planar, shared', [(True, 1), (False, 1), (False, 5)])
def test_predicted_clearance_is_that_of_the_numpy_form(planar, shared):
    rng = np.random.default_rng(11)
    for _ in range(40):
        k, steps = shared * rng.integers(1, 60), rng.integers(1, 40)
        buf = rng.uniform(-3, 3, (3, k, steps))             # the window's (3, K, T) storage
        # under water ``shared`` heave samples of one horizontal command in a row
        buf[:2] = np.repeat(buf[:2, ::shared], shared, axis=1)
        traj = SimpleNamespace(positions=buf.transpose(1, 2, 0), planar=planar,
                               start=SimpleNamespace(position=rng.uniform(-1, 1, 3)))
        c = critic(rng, rng.integers(1, 9))
        along, held = c.clearance(traj)
        c.compiled, c._cache = False, None
        along_np, held_np = c.clearance(traj)
        np.testing.assert_allclose(along, along_np, atol=2e-6)   # numpy's is float32
        np.testing.assert_allclose(held, held_np, atol=1e-12)


def test_predicted_clearance_against_hand_values():
    # a mover 2 m ahead closing at 0.5 m/s on a robot standing still: after 3 s it is 0.5 m
    # off; radii 0.2 + 0.25
    coords = np.zeros((3, 1, 30))
    least = mover_distances.least_clearance(coords, 2, np.array([[2.0, 0.0, 0.0]]),
                                            np.array([[-0.5, 0.0, 0.0]]), np.array([0.45]),
                                            0.1)
    assert least[0] == pytest.approx(0.5 - 0.45)
    # a point 1 m beside the middle of a segment, and 1 m past its end
    d = segment_distances(np.array([[1.0, 1.0], [3.0, 0.0]]), np.array([[0.0, 0.0]]),
                          np.array([[2.0, 0.0]]))
    np.testing.assert_allclose(d[:, 0], [1.0, 1.0])
    np.testing.assert_allclose(d, segment_distances(np.array([[1.0, 1.0], [3.0, 0.0]]),
                                                    np.array([[0.0, 0.0]]),
                                                    np.array([[2.0, 0.0]]), False))


RUN_WITHOUT_NUMBA = r"""
import sys
sys.modules["numba"] = None           # any "import numba" now raises ImportError
import numpy as np
from amphibious_planner.core import jit
from amphibious_planner.core.config import load_section, planner_config
from amphibious_planner.core.tracking import ObjectTracker
from amphibious_planner.resources import config_path
from amphibious_planner.sim.perception import sample_cylinder
assert not jit.COMPILED and jit.compile_kernels() >= 0.0
values = dict(load_section(config_path("planner.yaml"), "planner"),
              **{"tracking.enabled": True, "tracking.on_land": True})
tr = ObjectTracker(planner_config(values).tracking)
assert not tr.compiled
for k in range(40):
    t = 0.1 * k
    cloud = sample_cylinder(np.array([2.0, -1.0 + 0.1 * t]), 0.2, -0.3, 0.3, 0.05)
    movers = tr.track(cloud, 0.05, 0.15, True, np.zeros(3), t, 6.0)
print(repr(movers.velocities[:, :2].round(6).tolist()))
"""


def test_the_planner_runs_without_numba_and_tracks_the_same(params_tracking):
    out = subprocess.run([sys.executable, '-c', RUN_WITHOUT_NUMBA], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    tr = ObjectTracker(params_tracking)
    for k in range(40):
        t = 0.1 * k
        cloud = sample_cylinder(np.array([2.0, -1.0 + 0.1 * t]), 0.2, -0.3, 0.3, 0.05)
        movers = tr.track(cloud, 0.05, 0.15, True, np.zeros(3), t, 6.0)
    without = np.array(eval(out.stdout.strip()))
    assert without.shape == (1, 2)
    np.testing.assert_allclose(movers.velocities[:, :2], without, atol=1e-6)
    assert abs(without[0, 1] - 0.1) < 0.02
