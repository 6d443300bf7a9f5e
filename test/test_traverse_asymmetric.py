"""One hand-over for an asymmetric robot: link 1 is 30 % heavier and longer than link 2, so the
model hanging from gripper B (links exchanged, :func:`~brachiation_model.hybrid.params_holding`)
differs from the one hanging from A. The ladder traversed through the DDS graph (sim, estimator,
controller and state machine nodes, lockstep) and in process (:func:`run_traverse`: the offline
loop plus the state machine and grip stages) gives the same swings, tick for tick."""
import json
import math

import numpy as np
import pytest

from brachiation_experiments.bag_analysis import run_data_from_bag
from brachiation_experiments.run import run_scenario
from brachiation_experiments.scenario import validate_scenario
from brachiation_experiments.traverse import TraverseConfig, run_traverse
from brachiation_model import RobotParams
from brachiation_model.hybrid import swapped_params

HANGING = [math.pi / 2, 0.0, 0.0]
LINK1 = {'m1': 1.3, 'l1': 1.3}          # link 2 keeps m2 = 1 kg, l2 = 1 m
MODEL = {f'model.{key}': value for key, value in LINK1.items()}
LADDER = {
    'name': 'ladder_asymmetric', 'duration': 4.2, 'control_period': 0.001,
    'time_mode': 'lockstep', 'initial_state': [HANGING[0], 0.0, 0.0, 0.0, 0.0, 0.0],
    'setpoints': [{'t': 0.0, 'theta': HANGING}], 'ladder': {'swings': 2, 'spacing': 1.4},
    # the plant and the state machine's model, and the estimator's and controller's nominal one
    'plant': dict(LINK1), 'estimator': dict(MODEL), 'controller': dict(MODEL),
}


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_asymmetric_ladder_through_the_graph_equals_the_in_process_traverse(tmp_path, domain_id):
    model = RobotParams(**LINK1)
    assert swapped_params(model) != model
    offline = run_traverse(TraverseConfig(swings=2, model=model, plan_cache=str(tmp_path / 'p')))
    summary = offline.summary()
    assert summary['success'] and summary['swings_completed'] == 2, summary
    assert [(e['kind'], e['gripper']) for e in offline.events] == [
        ('catch', 'B'), ('release', 'A'), ('catch', 'A'), ('release', 'B')]

    result = run_scenario(validate_scenario(LADDER), tmp_path / 'run', progress=False,
                          domain_id=domain_id, animate=False)
    dds = run_data_from_bag(result.bag_path)
    n = len(offline.t)                  # the graph runs on after the machine is done
    assert len(dds.t) > n
    np.testing.assert_allclose(offline.t, dds.t[:n], rtol=0, atol=1e-12)
    # measured: |dx| <= 5e-13 rad, |du| <= 1.5e-11 N m (of 40 N m): float rounding, not the loop
    np.testing.assert_allclose(offline.x, dds.x[:n], rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(offline.u, dds.u[:n], rtol=1e-11, atol=1e-10)
    metrics = json.loads((tmp_path / 'run' / 'metrics.json').read_text())
    assert metrics['swings_completed'] == 2
    for graph, in_process in zip(metrics['swings'], summary['swings']):
        assert graph['success'] and graph['duration_s'] == pytest.approx(in_process['duration_s'],
                                                                         abs=1e-9)
