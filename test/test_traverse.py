"""In-process traverse through the cores: hybrid plant, H-inf filter, H-inf tracking, machine."""

import math

import numpy as np
import pytest

from brachiation_experiments.traverse import TraverseConfig, _study_case, run_traverse
from brachiation_model.ladder import ladder_bars

METRICS = {'success', 'duration_s', 'work_j', 'cost_of_transport', 'peak_torque',
           'impact_loss_j', 'tracking_rmse'}


@pytest.fixture(scope='module')
def two_swings(tmp_path_factory):
    cache = tmp_path_factory.mktemp('plans')
    return run_traverse(TraverseConfig(swings=2, plan_cache=str(cache)))


def test_two_bar_traverse_noise_free(two_swings):
    result = two_swings
    summary = result.summary()
    assert summary['success'] and summary['swings_completed'] == 2, summary
    assert [e['kind'] for e in result.events] == ['catch', 'release', 'catch', 'release']
    assert [e['gripper'] for e in result.events] == ['B', 'A', 'A', 'B']
    for swing in summary['swings']:
        assert METRICS <= set(swing)
        assert swing['success'] and swing['duration_s'] <= 2.5
        assert 0.0 < swing['impact_loss_j'] < 2.0
        assert swing['tracking_rmse'] < 0.05
        assert 0.0 < swing['cost_of_transport'] < 2.0
        assert swing['peak_torque'] <= 300.0
    # the robot ends on bar 2, hanging from gripper A again, within the capture radius
    gripper, bar, pivot = result.final_contact
    assert (gripper, bar) == ('A', 2)
    np.testing.assert_allclose(pivot, result.bars[2], atol=0.03)


def test_missed_catch_is_a_failed_swing_not_a_crash(tmp_path):
    result = run_traverse(TraverseConfig(swings=1, capture_radius=1e-6,
                                         plan_cache=str(tmp_path)))
    (swing,) = result.summary()['swings']
    assert not swing['success'] and swing['failure'] == 'missed the bar'
    assert result.swings_completed == 0 and not result.success
    assert math.isnan(swing['impact_loss_j'])


def test_ladders():
    regular = ladder_bars(3, spacing=1.4, height=2.0)
    np.testing.assert_allclose(regular, [(0, 2), (1.4, 2), (2.8, 2), (4.2, 2)])
    irregular = ladder_bars(50, irregular=True, seed=3)
    steps = np.diff(irregular, axis=0)
    assert np.all((steps[:, 0] >= 1.1) & (steps[:, 0] <= 1.7))
    assert np.all(np.abs(steps[:, 1]) <= 0.2)
    np.testing.assert_array_equal(irregular, ladder_bars(50, irregular=True, seed=3))


def test_study_cases_are_seeded_and_within_the_stated_ranges():
    a, b = _study_case(TraverseConfig(), 7), _study_case(TraverseConfig(), 7)
    assert a == b and a != _study_case(TraverseConfig(), 8)
    assert a.angle_noise_sigma == 1e-3 and a.measurement_delay == 0.005
    assert all(0.8 <= s <= 1.2 for s in a.mass_scale + a.inertia_scale)
