"""The fault catalogue of docs/reliability.md: each fault in a scenario, its behaviour, recovery.

Every fault is run through the offline loop of the nodes' cores
(:func:`~brachiation_experiments.offline_loop.run_offline`: deterministic, independent of the
machine's load) on one of two scenarios, with the filter's configured angle noise
(``sigma = 1e-3`` rad):

- ``hold``: the robot at rest on the paper's setpoint 1, the fault from ``FAULT_START`` (2 s);
- ``step``: the same, with a setpoint step to ``a = 4`` at ``FAULT_START`` (the Riccati failure
  and the measurement delay matter when the robot moves).

**Recovery** is measured on the true state: the time from the end of the fault until every angle
is within ``TOLERANCE`` (0.02 rad) of the setpoint and stays there to the end of the run (at
least ``AFTER`` = 6 s later); for the ``step`` cases, the settling time after the step, beside
the same run without the fault. 0 means the angles never left the band.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from brachiation_estimator.estimator import RejectReason, StateEstimator, StepEvent
from brachiation_experiments.analysis import setpoint_states, settling_time
from brachiation_experiments.offline_loop import run_offline
from brachiation_experiments.scenario import Scenario, validate_scenario
from brachiation_model.paper import SETPOINT_1

__all__ = ['AFTER', 'FAULT_CASES', 'FAULT_START', 'TOLERANCE', 'FaultCase', 'FaultOutcome',
           'fault_scenario', 'run_fault']

TOLERANCE = 0.02    # rad
FAULT_START = 2.0   # s
AFTER = 6.0         # s of run after the end of the fault
_STEP_THETA = ('pi/4', '2*pi/4', 'pi/2 - pi/4')


@dataclass(frozen=True)
class FaultCase:
    """One row of the fault table: the scenario ``faults`` section and where the fault ends."""

    faults: dict
    end: float                  # [s] end of the fault (simulated time)
    step: bool = False          # the ``step`` scenario (else ``hold``)
    sensor_delay: float = 0.0   # [s] constant measurement delay of the whole run


FAULT_CASES = {
    'none': FaultCase({}, FAULT_START),
    'none_step': FaultCase({}, FAULT_START, step=True),
    'dropout_200ms': FaultCase({'dropout': {'start': FAULT_START, 'duration': 0.2}},
                               FAULT_START + 0.2),
    'delay_20ms': FaultCase({}, FAULT_START, step=True, sensor_delay=0.02),
    'stuck_sensor_200ms': FaultCase({'stuck_sensor': {'start': FAULT_START, 'duration': 0.2}},
                                    FAULT_START + 0.2),
    'noise_spikes_2rad': FaultCase({'noise_spikes': {'start': FAULT_START, 'duration': 1.0,
                                                     'period': 0.1, 'amplitude': 2.0}},
                                   FAULT_START + 1.0),
    'noise_spikes_0.2rad': FaultCase({'noise_spikes': {'start': FAULT_START, 'duration': 1.0,
                                                       'period': 0.1, 'amplitude': 0.2}},
                                     FAULT_START + 1.0),
    'estimator_divergence': FaultCase({'estimator_divergence': {
        't': FAULT_START, 'offset': [3.0, 20.0, 0.0, 0.0, 0.0, 0.0]}}, FAULT_START),
    'actuator2_zero_500ms': FaultCase({'actuator2_zero': {'start': FAULT_START,
                                                          'duration': 0.5}},
                                      FAULT_START + 0.5),
    'riccati_failure_1s': FaultCase({'riccati_failure': {'start': FAULT_START, 'duration': 1.0}},
                                    FAULT_START + 1.0, step=True),
    'stale_commands_200': FaultCase({'stale_commands': {'start': FAULT_START, 'count': 200,
                                                        'torque': [0.0, 0.0]}},
                                    FAULT_START + 0.2),
}
"""The faults of the table, by name."""


@dataclass(frozen=True)
class FaultOutcome:
    """What one fault run did (see the module docstring for ``recovery_s``)."""

    peak_angle_error_rad: Optional[float]   # largest |angle - setpoint| from the fault on
    #                                         [rad] (hold cases; None for step cases)
    recovery_s: Optional[float]         # None: not back within TOLERANCE by the end
    u_peak: list                        # largest |T1|, |T2| from the fault on [N m]
    estimator_events: dict              # StepEvent name -> count (not 'updated')
    held_ticks: int                     # ticks that held the last command: measurements the
    #                                     innovation gate rejected
    reused_gain_ticks: int              # ticks on the last good gain (Riccati failed)


def fault_scenario(case: FaultCase, name: str = 'fault', after: float = AFTER) -> Scenario:
    """The ``hold`` or ``step`` scenario of ``case``, ``after`` s longer than the fault."""
    theta = list(SETPOINT_1)
    setpoints = [{'t': 0.0, 'theta': theta}]
    if case.step:
        setpoints.append({'t': FAULT_START, 'theta': list(_STEP_THETA)})
    return validate_scenario({
        'name': name, 'duration': case.end + after, 'setpoints': setpoints,
        'initial_state': [theta[0], 0.0, theta[1], 0.0, theta[2], 0.0],
        'noise': {'angle_sigma': 1e-3, 'seed': 1}, 'sensor': {'delay': case.sensor_delay},
        'faults': case.faults})


def run_fault(case: FaultCase, after: float = AFTER) -> FaultOutcome:
    """Run ``case`` through the offline loop and measure it (module docstring).

    ``after``: seconds of run after the end of the fault (a recovery must fit in them).
    """
    estimators = []

    def estimator(config):
        estimators.append(StateEstimator(config))
        return estimators[-1]

    offline = run_offline(fault_scenario(case, after=after), estimator=estimator)
    run = offline.run
    error = run.x[:, 0::2] - setpoint_states(run.t, run.setpoints)[:, 0::2]
    start = FAULT_START if case.step else case.end
    recovery = settling_time(run.t, error, start, float(run.t[-1]), TOLERANCE)
    later = run.t >= FAULT_START - 1e-9
    # after a step the error is the step's own: the peak is a hold-case figure only
    peak = None if case.step else round(float(np.max(np.abs(error[later]))), 4)
    est = estimators[0]
    return FaultOutcome(
        peak_angle_error_rad=peak, recovery_s=None if recovery is None else round(recovery, 3),
        u_peak=np.abs(run.u[later]).max(0).round(1).tolist(),
        estimator_events={event.value: count for event, count in est.events.items()
                          if count and event is not StepEvent.UPDATED},
        held_ticks=est.rejections[RejectReason.INNOVATION_GATE],
        reused_gain_ticks=sum(bool(o.riccati_reused) for o in offline.outputs))
