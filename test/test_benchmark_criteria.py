"""The benchmark's three success criteria (``hold``, ``strict``, ``realaigym``) on constructed runs.

No simulation: each run is a true-state trajectory written down so that exactly one property is
in question (the pose held while the rates jitter, a whole turn away, a swing through the
setpoint, a small steady offset), plus the commands and Riccati flags of its ticks. The
tolerances are pinned from both sides, so a changed tolerance fails here.
"""
import json

import numpy as np
import pytest

from brachiation_benchmark import spec
from brachiation_benchmark.evaluate import criteria
from brachiation_benchmark.execute import cached_runs
from brachiation_benchmark.scoring import scores

TS = 0.002                                  # [s]
T = np.arange(0.0, 3.0 + TS / 2, TS)        # 3 s: the last 2 s are the window
SETPOINT = np.array(spec.SETPOINT)          # [rad]
LIMITS = (20.0, 20.0)                       # [N m]
ANGLES, RATES = [0, 2, 4], [1, 3, 5]


def _run(angles=None, rates=None):
    """A state trajectory: ``angles`` (N, 3) [rad] and ``rates`` (N, 3) [rad/s], default at rest
    on the setpoint."""
    x = np.zeros((len(T), 6))
    x[:, ANGLES] = SETPOINT if angles is None else angles
    x[:, RATES] = 0.0 if rates is None else rates
    return x


def _judge(x, commands=None, riccati_ok=None):
    commands = np.full((len(T), 2), 5.0) if commands is None else commands
    riccati_ok = np.ones(len(T), dtype=bool) if riccati_ok is None else riccati_ok
    return criteria(T, x, SETPOINT, commands, riccati_ok, LIMITS)


def _passes(verdict):
    return {name: verdict[name] for name in ('hold', 'strict', 'realaigym')}


def test_a_held_pose_with_jittering_rates_holds_but_is_not_strict():
    rng = np.random.default_rng(0)
    rates = rng.choice([-0.3, 0.3], size=(len(T), 3))          # white-noise-like rate jitter
    angles = SETPOINT + 0.004 * rng.uniform(-1.0, 1.0, size=(len(T), 3))
    verdict = _judge(_run(angles, rates))
    assert _passes(verdict) == {'hold': True, 'strict': False, 'realaigym': True}, verdict
    assert verdict['reasons'] == [] and verdict['max_rate'] == pytest.approx(0.3)


def test_a_run_settled_a_whole_turn_away_passes_every_criterion():
    turned = SETPOINT + np.array([2 * np.pi, -2 * np.pi, 4 * np.pi])
    verdict = _judge(_run(np.tile(turned, (len(T), 1))))
    assert _passes(verdict) == {'hold': True, 'strict': True, 'realaigym': True}, verdict
    assert verdict['max_angle_error'] < 1e-12


def test_a_swing_through_the_setpoint_fails_hold_and_strict():
    # 0.2 rad amplitude at 0.5 Hz: through the setpoint, and through it again at the final sample
    phase = np.pi * T[:, None]
    verdict = _judge(_run(SETPOINT + 0.2 * np.sin(phase), 0.2 * np.pi * np.cos(phase)))
    assert not verdict['hold'] and not verdict['strict'], verdict
    assert verdict['reasons'] == ['angle error']
    assert verdict['max_angle_error'] == pytest.approx(0.2, rel=1e-3)
    # RealAIGym's final-state criterion sees only the last sample: on the setpoint at 0.63 rad/s
    assert verdict['realaigym'] and verdict['final_angle_error'] < 1e-12


def test_a_run_settled_3e_2_rad_off_fails_hold():
    verdict = _judge(_run(SETPOINT + [0.0, 0.03, 0.0]))
    assert _passes(verdict) == {'hold': False, 'strict': False, 'realaigym': True}, verdict
    assert verdict['reasons'] == ['angle error']


@pytest.mark.parametrize('offset, holds', [(0.0099, True), (0.0101, False), (-0.0101, False),
                                           (0.02, False), (0.049, False)])
def test_the_hold_tolerance_is_0_01_rad(offset, holds):
    # one sample at the end of the window carries the offset: every sample is judged
    angles = np.tile(SETPOINT, (len(T), 1))
    angles[-10, 1] += offset
    assert _judge(_run(angles))['hold'] is holds


@pytest.mark.parametrize('rate, strict', [(0.049, True), (0.051, False)])
def test_the_strict_rate_tolerance_is_0_05_rad_s(rate, strict):
    rates = np.zeros((len(T), 3))
    rates[-1, 2] = rate
    verdict = _judge(_run(rates=rates))
    assert verdict['hold'] and verdict['strict'] is strict


@pytest.mark.parametrize('angle, rate, passes', [(0.34, 0.0, True), (0.36, 0.0, False),
                                                 (0.0, 0.99, True), (0.0, -1.01, False),
                                                 (2 * np.pi - 0.34, 0.0, True)])
def test_realaigym_judges_the_final_state_within_0_35_rad_and_1_rad_s(angle, rate, passes):
    angles, rates = np.tile(SETPOINT, (len(T), 1)), np.zeros((len(T), 3))
    angles[:-1, 0] += 1.0                     # far off (and swinging) before the final sample
    rates[:-1, 0] = 5.0
    angles[-1, 0] += angle
    rates[-1, 0] = rate
    verdict = _judge(_run(angles, rates))
    assert verdict['realaigym'] is passes and not verdict['hold']


def test_hold_needs_commands_within_the_limits_and_good_solves_in_the_window():
    x = _run()
    before_window = T < T[-1] - 2.0 - TS
    saturated_early = np.where(before_window[:, None], 25.0, 5.0) * np.ones((1, 2))
    assert _judge(x, commands=saturated_early)['hold']
    saturated_late = np.full((len(T), 2), 5.0)
    saturated_late[-1, 1] = -20.5
    assert _judge(x, commands=saturated_late)['reasons'] == ['torque limit']
    assert _judge(x, riccati_ok=~before_window)['hold']       # recovered before the window
    late_failure = np.ones(len(T), dtype=bool)
    late_failure[-5] = False
    verdict = _judge(x, riccati_ok=late_failure)
    assert verdict['reasons'] == ['riccati'] and not verdict['strict']


def test_a_divergence_anywhere_fails_hold_and_strict():
    rates = np.zeros((len(T), 3))
    rates[10, 0] = 150.0                       # [rad/s], long before the window
    verdict = _judge(_run(rates=rates))
    assert verdict['reasons'] == ['diverged'] and not verdict['strict']
    x = _run()
    x[-1, 0] = np.nan
    verdict = _judge(x)
    assert _passes(verdict) == {'hold': False, 'strict': False, 'realaigym': False}
    assert 'diverged' in verdict['reasons']


def test_scores_json_has_the_three_criteria_each_scored_alike():
    cases = [spec.Case('delay', 'delay', d, 0, 'rest', 'ours', 'hinf') for d in (0.0, 0.01)]
    results = [{'success': True, 'strict': False, 'realaigym': True},
               {'success': False, 'strict': False, 'realaigym': True}]
    entry = scores(cases, results)['pairs']['ours+hinf']
    assert entry['overall'] == 0.5 and entry['categories'] == {'delay': 0.5}
    assert entry['strict'] == {'overall': 0.0, 'categories': {'delay': 0.0}}
    assert entry['realaigym'] == {'overall': 1.0, 'categories': {'delay': 1.0}}


def test_report_only_leaves_out_results_judged_before_the_three_criteria(tmp_path):
    case = spec.Case('delay', 'delay', 0.0, 0, 'rest', 'ours', 'hinf')
    old, new = tmp_path / 'aa' / 'old.json', tmp_path / 'bb' / 'new.json'
    for path, result in ((old, {'success': True}),
                         (new, {'success': True, 'strict': True, 'realaigym': True})):
        path.parent.mkdir()
        path.write_text(json.dumps({'case': case.as_dict(), 'result': result}))
    assert cached_runs(tmp_path) == {case: {'success': True, 'strict': True, 'realaigym': True}}
    new.unlink()
    assert cached_runs(tmp_path) == {}
