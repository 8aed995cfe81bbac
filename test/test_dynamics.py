"""Limit blending over N steps and pressure-to-medium hysteresis/debounce."""

from amphibious_planner.core.dynamics import blend, DynamicLimits, LimitBlender
from amphibious_planner.core.medium_detector import (DetectorParams, LAND, MediumDetector,
                                                     UNKNOWN, WATER)
from amphibious_planner.core.medium_detector import GRAVITY
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

LAND_SET = DynamicLimits.for_medium('land')
WATER_SET = DynamicLimits.for_medium('water')


def media():
    return {'land': LAND_SET, 'water': WATER_SET}


@pytest.mark.parametrize('n', [0, 1, 5, 20])
def test_blend_is_monotone_and_ends_exactly_on_target_after_n_steps(n):
    b = LimitBlender(media(), n, initial_medium='land')
    assert b.active == LAND_SET
    assert b.set_medium('water')
    seen = [b.active.as_array()]
    for _ in range(n):
        seen.append(b.step().as_array())
    seen = np.array(seen)
    delta = np.sign(WATER_SET.as_array() - LAND_SET.as_array())
    steps = np.diff(seen, axis=0) * delta
    assert np.all(steps >= -1e-15)                      # monotone in every field
    assert b.active == WATER_SET                        # exactly, after N steps
    assert not b.blending
    for _ in range(3):
        assert b.step() == WATER_SET                    # and stays there
    if n > 1:
        assert LAND_SET != DynamicLimits(*seen[1]) != WATER_SET   # in between on the way


def test_zero_steps_switch_at_once_and_unknown_changes_nothing():
    b = LimitBlender(media(), 0)
    b.set_medium('water')
    assert b.active == WATER_SET
    assert not b.set_medium('unknown') and b.active == WATER_SET


def test_change_during_blend_restarts_from_current_set_without_jump():
    b = LimitBlender(media(), 10)
    b.set_medium('water')
    for _ in range(4):
        b.step()
    mid = b.active.as_array()
    b.set_medium('land')
    assert np.allclose(b.active.as_array(), mid)        # continuous
    for _ in range(10):
        b.step()
    assert b.active == LAND_SET


@given(st.floats(0, 1), st.floats(0, 1))
@settings(max_examples=200, deadline=None)
def test_blend_of_valid_sets_is_valid_and_between(s, t):
    a = blend(LAND_SET, WATER_SET, s)
    assert a.problems() is None
    lo = np.minimum(LAND_SET.as_array(), WATER_SET.as_array())
    hi = np.maximum(LAND_SET.as_array(), WATER_SET.as_array())
    assert np.all(a.as_array() >= lo - 1e-12) and np.all(a.as_array() <= hi + 1e-12)


def test_invalid_limit_sets_are_reported():
    assert LAND_SET.problems() is None and WATER_SET.problems() is None
    bad = DynamicLimits(0.1, 0.2, 0.1, 0.1, 0.1, 0.1, 0.0, 0.0)
    assert 'min_speed' in bad.problems()
    assert 'must be >= 0' in DynamicLimits(0.1, 0.0, -1, 0.1, 0.1, 0.1, 0, 0).problems()
    assert 'stop' in DynamicLimits(0.1, 0.0, 0.1, 0.1, 0.0, 0.1, 0, 0).problems()


def pressure_at(depth, p=DetectorParams()):
    return p.atmospheric_pressure + p.water_density * GRAVITY * depth


def test_unknown_until_first_confident_decision():
    # the first decision needs a full median window (5 readings) and then debounce_s (0.5)
    d = MediumDetector()
    for t in (0.0, 0.1, 0.2, 0.3, 0.4, 0.6, 0.85):
        assert d.update(pressure_at(0.0), t) == UNKNOWN, t
    assert d.update(pressure_at(0.0), 0.95) == LAND
    d = MediumDetector()
    for k in range(10):
        m = d.update(pressure_at(1.0), 0.1 * k)
    assert m == WATER and d.switches == 0


def test_noise_around_each_threshold_does_not_flip_the_medium():
    p = DetectorParams()
    rng = np.random.default_rng(3)
    sigma = 300.0                                       # Pa, about 3 cm of water
    for start_depth, threshold, medium in ((0.0, p.enter_water_depth, LAND),
                                           (1.0, p.exit_water_depth, WATER)):
        d = MediumDetector(p)
        t = 0.0
        for _ in range(20):
            d.update(pressure_at(start_depth), t)
            t += 0.05
        assert d.medium == medium
        # Hover right at the threshold that would flip it, with noise, for a minute.
        for _ in range(1200):
            d.update(pressure_at(threshold - (0.03 if medium == LAND else -0.03))
                     + rng.normal(0.0, sigma), t)
            assert d.medium == medium
            t += 0.05
        assert d.switches == 0


def test_real_crossing_switches_once_after_debounce():
    p = DetectorParams(debounce_s=0.5)
    d = MediumDetector(p)
    t = 0.0
    for _ in range(20):
        d.update(pressure_at(0.0), t)
        t += 0.1
    switch_t = None
    for k in range(100):
        depth = min(1.0, 0.05 * k)                      # walking into the water
        m = d.update(pressure_at(depth), t)
        if m == WATER and switch_t is None:
            switch_t = t
        t += 0.1
    assert d.switches == 1 and switch_t is not None
    # depth passes 0.2 m at k = 4; filter + debounce delay it by well under 2 s
    assert switch_t - (2.0 + 0.4) < 1.5


def test_spikes_and_nan_readings_are_ignored_and_clock_jump_handled():
    d = MediumDetector()
    t = 0.0
    for _ in range(20):
        d.update(pressure_at(0.0), t)
        t += 0.05
    for k in range(40):
        spike = pressure_at(3.0) if k % 10 == 0 else pressure_at(0.0)
        d.update(spike, t)
        d.update(float('nan'), t)
        t += 0.05
    assert d.medium == LAND and d.switches == 0
    assert d.update(pressure_at(0.0), 0.0) == LAND      # time went back: keeps medium


def test_detector_rejects_inverted_band():
    with pytest.raises(ValueError, match='exit_water_depth'):
        MediumDetector(DetectorParams(enter_water_depth=0.1, exit_water_depth=0.2))
