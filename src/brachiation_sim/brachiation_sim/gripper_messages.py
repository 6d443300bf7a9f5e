"""The hybrid plant's contact state as a ``brachiation_msgs/GripperState`` (sim_node's edge).

:class:`GripperStateMessage` fills one preallocated message from the simulator core's
:meth:`~brachiation_sim.simulator.Simulator.hybrid_state` and its events; it counts hand-overs
(the frame of ``joint_states`` changes at each) by watching the holding gripper change.
"""
from __future__ import annotations

import math

from brachiation_msgs.msg import GripperState

from brachiation_common.conversions import set_stamp
from brachiation_sim.contact import HybridStatus
from brachiation_sim.simulator import Simulator

__all__ = ['GripperStateMessage']

_STATUS = {HybridStatus.HANGING: GripperState.STATUS_HANGING,
           HybridStatus.DOUBLE_SUPPORT: GripperState.STATUS_DOUBLE_SUPPORT,
           HybridStatus.FALL: GripperState.STATUS_FALL}
_EVENT = {'catch': GripperState.EVENT_CATCH, 'release': GripperState.EVENT_RELEASE,
          'fall': GripperState.EVENT_FALL}


class GripperStateMessage:
    """One GripperState, refilled from the simulator every step (see the module docstring)."""

    def __init__(self) -> None:
        self.msg = GripperState()
        self.reset()

    def reset(self) -> None:
        """Forget the counters (the simulator was reset)."""
        self._holding = None
        self.handovers = 0

    def fill(self, sim: Simulator, stamp_seconds: float) -> GripperState:
        """The message for the simulator's current state, stamped ``stamp_seconds`` [s]."""
        msg = self.msg
        state = sim.hybrid_state()
        set_stamp(msg.header.stamp, stamp_seconds)
        msg.status = _STATUS[state.status]
        msg.fallen = state.status is HybridStatus.FALL
        holding = state.holding.gripper if state.holding is not None else ''
        if self._holding is not None and holding != self._holding:
            self.handovers += 1
        self._holding = holding
        msg.holding = holding
        bars = {contact.gripper: contact.bar for contact in (state.holding, state.other)
                if contact is not None}
        if msg.fallen:
            bars = {}
        msg.bar_a = bars.get('A', GripperState.NO_BAR)
        msg.bar_b = bars.get('B', GripperState.NO_BAR)
        msg.closed_a = bool(state.closed['A'])
        msg.closed_b = bool(state.closed['B'])
        if state.holding is not None:
            msg.pivot = [float(v) for v in state.holding.pivot]
            msg.free_gripper = [float(v) for v in sim.free_gripper_position()]
        else:
            msg.pivot = msg.free_gripper = [math.nan, math.nan]
        events = sim.events
        msg.catches = sum(1 for event in events if event.kind == 'catch')
        msg.handovers = self.handovers
        msg.total_impact_loss = float(sum(event.energy_lost_j for event in events))
        if events:
            last = events[-1]
            msg.last_event = _EVENT[last.kind]
            msg.last_event_gripper = last.gripper
            msg.last_event_bar = GripperState.NO_BAR if last.bar is None else int(last.bar)
            msg.last_event_time = float(last.time)
            catches = [event for event in events if event.kind == 'catch']
            msg.last_impact_loss = float(catches[-1].energy_lost_j) if catches else 0.0
        else:
            msg.last_event = GripperState.EVENT_NONE
            msg.last_event_gripper = ''
            msg.last_event_bar = GripperState.NO_BAR
            msg.last_event_time = 0.0
            msg.last_impact_loss = 0.0
        return msg
