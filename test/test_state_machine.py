"""The brachiation state machine core, driven tick by tick with scripted plant statuses."""

import math
from dataclasses import replace

import numpy as np
import pytest

from brachiation_model import RobotParams, hybrid
from brachiation_planner.quasi_static import quasi_static_swing
from brachiation_planner.state_machine import (BrachiationMachine, MachineConfig, Phase,
                                               PlantStatus, rest_pose)

PARAMS = RobotParams()
BARS = [(0.0, 2.0), (1.4, 2.0), (2.8, 2.0)]
CONFIG = MachineConfig(hang_time=0.2, close_lead=0.1, catch_timeout=0.5, release_delay=0.02,
                       settle_min=0.1, settle_max=1.0)
DT = 0.01


def planner_log():
    calls = []

    def plan(start, target, params):
        calls.append((start, target, params))
        return quasi_static_swing(start[0::2], target, params, duration=1.0, nodes=11)
    return plan, calls


def tick(machine, t, status='hanging', holding='A', pivot=(0.0, 2.0), x=None):
    x = np.array((math.pi / 2, 0, 0, 0, 0, 0) if x is None else x, dtype=float)
    return machine.step(t, PlantStatus(status, holding, pivot, x))


def test_one_swing_hang_swing_catch_release_settle():
    plan, calls = planner_log()
    machine = BrachiationMachine(BARS, PARAMS, plan, CONFIG)
    first = tick(machine, 0.0)
    assert first.phase is Phase.HANG
    np.testing.assert_allclose(first.setpoint, (math.pi / 2, 0.0, 0.0))
    assert tick(machine, 0.1).phase is Phase.HANG
    swing = tick(machine, 0.2)
    assert swing.phase is Phase.SWING and swing.reference is not None
    assert swing.reference.times[0] == pytest.approx(0.2)
    (start, target, params), = calls
    assert target == pytest.approx((1.4, 0.0)) and params is PARAMS
    # the free gripper B closes close_lead before the plan's end, once
    grips = []
    t = 0.2
    while t < 1.2 - 1e-9:
        t = round(t + DT, 10)
        grips += tick(machine, t).grips
    assert grips == [('B', True)]
    # the plant reports the catch; after release_delay gripper A opens: hand-over
    assert tick(machine, 1.21, status='double_support').phase is Phase.CATCH
    assert tick(machine, 1.22, status='double_support').grips == []
    caught = np.array((0.8, 0.0, -1.6, 0.0, 0.77, 0.3))
    release = tick(machine, 1.23, status='double_support', x=caught)
    assert release.handover and release.grips == [('A', False)]
    assert release.phase is Phase.SETTLE
    new = hybrid.handover_state(caught)
    np.testing.assert_allclose(release.setpoint[:2], new[[0, 2]])
    assert release.setpoint[0] + release.setpoint[2] == pytest.approx(math.pi / 2)
    assert machine.swings[0].success and machine.swings[0].catch_time == 1.21
    # settling from B: not quiet yet -> keep settling; quiet -> the next swing from bar 1
    pose = rest_pose((-1.4, 0.0), hybrid.swapped_params(PARAMS))
    swinging = (pose[0], 0.0, pose[1], 0.0, pose[2] + 0.2, 0.5)
    assert tick(machine, 1.4, holding='B', pivot=(1.4, 2.0), x=swinging).phase is Phase.SETTLE
    quiet = (pose[0], 0.0, pose[1], 0.0, pose[2], 0.0)
    nxt = tick(machine, 1.41, holding='B', pivot=(1.4, 2.0), x=quiet)
    assert nxt.phase is Phase.SWING
    start, target, params = calls[-1]
    np.testing.assert_allclose(start[0::2], pose, atol=1e-12)
    assert target == pytest.approx((1.4, 0.0)) and params == hybrid.swapped_params(PARAMS)


def test_settle_gives_up_waiting_after_settle_max():
    plan, _calls = planner_log()
    machine = BrachiationMachine(BARS, PARAMS, plan, CONFIG)
    tick(machine, 0.0)
    tick(machine, 0.2)
    tick(machine, 0.3, status='double_support')
    tick(machine, 0.4, status='double_support', x=(0.8, 0, -1.6, 0, 0.77, 0))
    restless = (2.3, 0.0, 1.6, 0.0, -0.2, 2.0)
    assert tick(machine, 0.5, holding='B', pivot=(1.4, 2.0), x=restless).phase is Phase.SETTLE
    assert tick(machine, 1.45, holding='B', pivot=(1.4, 2.0), x=restless).phase is Phase.SWING


@pytest.mark.parametrize('settle_max', [0.6, 1.0])
def test_settle_waits_the_whole_settle_max_for_a_robot_that_never_settles(settle_max):
    """A restless robot is given ``settle_max`` s after the hand-over, tick by tick: still
    settling at every tick before it, the next swing within a tick after it (a timeout halved or
    doubled fails)."""
    plan, calls = planner_log()
    machine = BrachiationMachine(BARS, PARAMS, plan, replace(CONFIG, settle_max=settle_max))
    tick(machine, 0.0)
    tick(machine, 0.2)
    tick(machine, 0.3, status='double_support')
    release = tick(machine, 0.4, status='double_support', x=(0.8, 0, -1.6, 0, 0.77, 0))
    assert release.phase is Phase.SETTLE and release.handover
    restless = (2.3, 0.0, 1.6, 0.0, -0.2, 2.0)       # neither hanging nor quiet
    phases = {}
    for k in range(1, int(round(1.5 * settle_max / DT))):
        t = round(0.4 + k * DT, 10)
        phases[t] = tick(machine, t, holding='B', pivot=(1.4, 2.0), x=restless).phase
        if phases[t] is not Phase.SETTLE:
            break
    first_swing = min(t for t, phase in phases.items() if phase is Phase.SWING)
    # the tick at settle_max, or the next one when t - 0.4 rounds just below it
    assert 0.4 + settle_max - 1e-9 <= first_swing <= 0.4 + settle_max + DT + 1e-9, first_swing
    assert all(phase is Phase.SETTLE for t, phase in phases.items() if t < first_swing)
    assert len(calls) == 2, 'the second swing is planned once, at the timeout'


def test_last_bar_is_done():
    plan, _calls = planner_log()
    machine = BrachiationMachine(BARS[:2], PARAMS, plan, CONFIG)
    tick(machine, 0.0)
    tick(machine, 0.2)
    tick(machine, 1.0, status='double_support')
    done = tick(machine, 1.1, status='double_support', x=(0.8, 0, -1.6, 0, 0.77, 0))
    assert done.phase is Phase.DONE and done.handover
    assert tick(machine, 1.2, holding='B').phase is Phase.DONE
    assert [s.success for s in machine.swings] == [True]


def test_missed_bar_and_fall_fail_the_swing():
    plan, _calls = planner_log()
    machine = BrachiationMachine(BARS, PARAMS, plan, CONFIG)
    tick(machine, 0.0)
    tick(machine, 0.2)
    assert tick(machine, 1.15).grips == [('B', True)]
    out = tick(machine, 1.71)                       # plan ended at 1.2, timeout 0.5
    assert out.phase is Phase.FAILED and out.grips == [('B', False)]
    assert machine.swings[0].failure == 'missed the bar'
    machine = BrachiationMachine(BARS, PARAMS, plan, CONFIG)
    tick(machine, 0.0)
    tick(machine, 0.2)
    assert tick(machine, 0.5, status='fall').phase is Phase.FAILED
    assert machine.swings[0].failure == 'fall'
    assert tick(machine, 0.6).phase is Phase.FAILED


def test_bars_are_checked():
    plan, _calls = planner_log()
    with pytest.raises(ValueError, match='bars'):
        BrachiationMachine([(0.0, 2.0)], PARAMS, plan)
