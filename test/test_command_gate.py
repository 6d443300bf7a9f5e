"""The lockstep start-up without DDS: a command published before its readers matched is lost.

The three nodes' cores (SimLoop, StateEstimator, ControllerLoop) pass their messages as the nodes
do over a volatile reliable topic: a command reaches only the readers matched when it is
published; discovery matches the simulator's reader a few re-send periods late. Without the gate
the first command is lost and the loop waits for good (the stall the runner reported); with it the
loop runs exactly as the offline loop, one plant step per estimate. ROS-free and wall-free: the
re-send periods are counted, not timed.
"""
import numpy as np
import pytest

from brachiation_control.command_gate import CommandGate
from brachiation_estimator.estimator import RejectReason
from brachiation_experiments.offline_loop import OfflineLoop
from brachiation_experiments.scenario import validate_scenario

SCENARIO = {'name': 'command_gate', 'duration': 0.02, 'control_period': 0.001,
            'time_mode': 'lockstep',
            'setpoints': [{'t': 0.0, 'theta': ['pi/5', '2*pi/5', 'pi/2 - pi/5']}]}
READERS = ('sim', 'estimator', 'recorder')   # of effort_controller/commands in a run


class LockstepBus:
    """The lockstep loop of the nodes' cores, with the command topic's discovery modelled.

    ``match_after[reader]``: the re-send periods after which that reader's subscription matches
    the controller's writer (0: matched from the start). The measurement and estimate topics
    deliver everything (their losses are recovered by the re-send, which is tested elsewhere).
    """

    def __init__(self, command_readers: int, match_after: dict) -> None:
        self.loop = OfflineLoop(validate_scenario(SCENARIO))   # the same cores and setpoints
        self.controller = self.loop.controller_loop
        self.controller.command_gate = CommandGate(command_readers)
        self.match_after = match_after
        self.periods = 0            # re-send periods passed
        self.received = {reader: [] for reader in READERS}
        self.held = np.zeros(2)     # the estimator node's last command
        self.last_estimate = None   # (stamp, x) the estimator published last
        self.steps_of = []          # the estimate stamp each plant step answered

    @property
    def matched(self) -> list:
        return [r for r in READERS if self.periods >= self.match_after.get(r, 0)]

    def publish_measurement(self) -> bool:
        """The simulator's (re-)sent measurement through the loop; True: the plant stepped."""
        sim = self.loop.sim
        stamp = round(sim.time, 9)
        if getattr(self, '_measured_at', None) != stamp:   # a re-send: the same draw
            self._measured_at, self._y = stamp, sim.measure()
        step = self.loop.estimator.advance(stamp, self._y, self.held)
        if step.rejected is RejectReason.DUPLICATE_STAMP:
            estimate = self.last_estimate             # the estimator node re-publishes it
        else:
            estimate = self.last_estimate = (stamp, step.x.copy())
        result = self.controller.on_estimate(*estimate)
        command = self.controller.command_gate.release(
            None if result is None else result.command, len(self.matched))
        if command is None:
            return False
        stepped = False
        for reader in self.matched:                   # volatile: the matched ones only
            self.received[reader].append(command.copy())
            if reader == 'estimator':
                self.held = np.clip(command, -self.loop._limits, self.loop._limits)
            elif reader == 'sim':
                stepped = self.loop.sim_loop.on_command(command)
        if stepped:
            self.steps_of.append(estimate[0])
        return stepped

    def run(self, steps: int, max_periods: int = 50) -> None:
        """Start the simulator and serve the loop until ``steps`` plant steps or a stall."""
        sim_loop = self.loop.sim_loop
        while self.loop.sim.steps < steps and self.periods < max_periods:
            if self.publish_measurement():
                continue
            while not sim_loop.resend_due():          # the next re-send period with no command
                pass
            self.periods += 1


def _offline_states(steps: int) -> np.ndarray:
    loop = OfflineLoop(validate_scenario(SCENARIO))
    states = []
    for _ in range(steps):
        loop.tick()
        states.append(loop.sim.state.copy())
    return np.array(states)


def test_a_first_command_lost_for_the_simulator_stalls_the_loop_without_the_gate():
    bus = LockstepBus(command_readers=0, match_after={'sim': 2})
    bus.run(steps=5)
    assert bus.loop.sim.steps == 0, 'the lost first command is never answered again'
    assert bus.periods == 50 and bus.controller.ticks == 1, 'one tick, then re-sent estimates'
    assert len(bus.received['estimator']) == 1 and not bus.received['sim']


@pytest.mark.parametrize('late', [{'sim': 2}, {'estimator': 3}, {'recorder': 1},
                                  {'sim': 4, 'estimator': 1, 'recorder': 2}])
def test_the_gate_withholds_the_first_command_until_every_reader_matched(late):
    steps = 20
    bus = LockstepBus(command_readers=len(READERS), match_after=late)
    bus.run(steps)
    assert bus.loop.sim.steps == steps, f'stalled after {bus.periods} re-send periods'
    assert bus.periods == max(late.values()), 'released at the first re-send after the match'
    # One plant step per estimate (never twice), and every reader got every command once.
    assert bus.steps_of == [round(k * 0.001, 9) for k in range(steps)]
    assert bus.controller.ticks == steps
    for reader in READERS:
        assert len(bus.received[reader]) == steps, reader
    np.testing.assert_array_equal(bus.received['sim'], bus.received['recorder'])
    # Exactly the offline loop's run (the DDS runs are compared with it to 1e-12).
    loop = bus.loop
    assert loop.sim.steps == steps
    np.testing.assert_allclose(loop.sim.state, _offline_states(steps)[-1], rtol=0, atol=1e-12)


def test_the_gate_releases_the_newest_command_once_and_stays_open():
    gate = CommandGate(3)
    assert gate.release(np.array([1.0, 2.0]), readers=1) is None
    assert gate.release(np.array([3.0, 4.0]), readers=2) is None      # the newest is kept
    assert gate.release(None, readers=2) is None
    np.testing.assert_array_equal(gate.release(None, readers=3), [3.0, 4.0])
    assert gate.open and gate.withheld is None
    assert gate.release(None, readers=3) is None, 'released once'
    np.testing.assert_array_equal(gate.release(np.array([5.0, 6.0]), readers=1), [5.0, 6.0])


def test_a_gate_for_no_readers_is_open_and_a_negative_count_is_refused():
    gate = CommandGate(0)
    assert gate.open
    np.testing.assert_array_equal(gate.release(np.array([1.0, 2.0]), readers=0), [1.0, 2.0])
    with pytest.raises(ValueError, match='readers_required'):
        CommandGate(-1)
