"""Settings of the controller's loop (:class:`ControllerNodeSettings`) and their parameters.

ROS-free: the node declares :data:`PARAMETER_SPECS` and builds its configurations with
:func:`configs_from_values`; the offline loop builds the same ones from the same values without
ROS. The controller's own settings are :class:`~brachiation_control.controller_config.
ControllerConfig`; these are the loop's (:class:`~brachiation_control.controller_loop.
ControllerLoop`): how it ticks, when an estimate is too old, which estimates it accepts.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

from brachiation_common.parameter_specs import (NodeParameterError, config_from_values,
                                                parameter_specs)
from brachiation_common.publish_rate import EVERY_SAMPLE
from brachiation_common.realtime import REALTIME_SPECS
from brachiation_control.controller_config import ControllerConfig
from brachiation_control.input_guard import EstimateLimits
from brachiation_control.setpoint_queue import MAX_SETPOINT_ANGLE, SetpointPolicy
from brachiation_model.declaration import check_declared, declared, declared_as
from brachiation_model.paper import SETPOINT_1
from brachiation_model.sampling import declared_rate

__all__ = ['ControllerNodeSettings', 'PARAMETER_SPECS', 'configs_from_values']


@dataclass(frozen=True)
class ControllerNodeSettings:
    """Settings of the controller's loop (the controller's are :class:`ControllerConfig`)."""

    tick_mode: str = declared('timer', description="'timer' (real time at rate) or "
                              "'on_estimate' (one tick per new estimate: lockstep)",
                              choices=('timer', 'on_estimate'))
    # 500 Hz by default (brachiation_model.sampling): three processes on 2 cores do not keep
    # 1 kHz (README "Real time": late ticks, RTF and CPU per node at 250 Hz-1 kHz, measured).
    rate: float = declared_rate('the tick rate in timer mode, and the integral action\'s '
                                '1/Ts (set it to the estimate rate in on_estimate mode)')
    estimate_timeout: float = declared(0.05, description='older estimate: hold the last command '
                                       '(timer mode)', unit='s', low=1e-4, high=60.0)
    hold_timeout: float = declared(0.25, description='older estimate: the setpoint\'s '
                                   'equilibrium torque only (timer mode; >= estimate_timeout)',
                                   unit='s', low=1e-4, high=60.0)
    # The estimate limits are declared once, on EstimateLimits.
    max_abs_angle: float = declared_as(EstimateLimits, 'max_abs_angle')
    max_abs_rate: float = declared_as(EstimateLimits, 'max_abs_rate')
    max_stamp_jump: float = declared_as(EstimateLimits, 'max_stamp_jump')
    reanchor_count: int = declared_as(EstimateLimits, 'reanchor_count')
    estimate_input: str = declared('state_estimate', description="'state_estimate' "
                                   "(brachiation_msgs) or 'joint_state' (sensor_msgs)",
                                   choices=('state_estimate', 'joint_state'))
    setpoint_policy: str = declared('warn', description="setpoint off the passive equilibrium: "
                                    "'warn' (accept) or 'reject'",
                                    choices=tuple(p.value for p in SetpointPolicy))
    use_default_setpoint: bool = declared(True, description='track default_setpoint until a '
                                          'setpoint is received (false: zero torque)')
    default_setpoint: tuple = declared(SETPOINT_1, description='setpoint until one is received '
                                       "(default: the paper's setpoint 1; another robot: its "
                                       'passive equilibrium with the actuated joints at 0)',
                                       unit='rad', length=0,
                                       low=-MAX_SETPOINT_ANGLE, high=MAX_SETPOINT_ANGLE)

    fall_report_timeout: float = declared(0.5, description='hybrid plant: a fall reported on '
                                          'gripper_states is believed (MODE_FAULT, zero torque) '
                                          'until this long without another fall report, on the '
                                          "estimates' clock (the simulator repeats it with every "
                                          'sample); then control resumes', unit='s', low=1e-3,
                                          high=60.0)

    late_bound: float = declared(0.01, description='timer mode: a tick whose period since the '
                                 'previous tick, or whose estimate age, exceeds this is late; a '
                                 'late tick switches to the degraded mode (MODE_DEGRADED: the '
                                 "setpoint's equilibrium torque with damping on the actuated "
                                 'rates, no angle feedback) until on_time_ticks on-time ticks in '
                                 "a row; below the high-gain law's delay margin (12-20 ms); 0: "
                                 'never degraded', unit='s', low=0.0, high=10.0)
    on_time_ticks: int = declared(100, description='consecutive on-time ticks that end the '
                                  'degraded mode', low=1, high=1000000)
    # Low: a damper acting on rates delayed by tau is stable while c tau stays small (linearized
    # at setpoint 1: c = 2 N m s/rad holds 0.1 s of delay, 1 holds 0.2 s, 0.5 0.3 s; lateness.py).
    degraded_damping: Tuple[float, float] = declared(
        (0.5, 0.5), description='degraded mode: u = u_d - c * (rate error) on joints 1 and 2, '
        'the only feedback of the late loop (the equilibrium under u_d is stable without '
        'feedback; a small c adds damping and tolerates long delays; 0: u_d only)',
        unit='N*m*s/rad', length=2, low=0.0, high=100.0)
    # Every tick by default: the analysis counts the solves of every active tick, and
    # bench/bench_loop.py its late ticks, degraded share and command ages from them.
    status_rate: float = declared(EVERY_SAMPLE, description='controller_status per second of '
                                  "the estimates' clock, on the grid k / rate; a tick that is "
                                  'not a plain active one (another mode, a message, a Riccati '
                                  'failure, a change of mode) is always published; 0: every tick '
                                  '(what the analysis of a bag needs)', unit='Hz', low=0.0,
                                  high=1e6, ros_name='status.rate')
    diagnostics_rate: float = declared(1.0, description='timer mode: /diagnostics (loop timing) '
                                       'per second of wall time', unit='Hz', low=0.01, high=100.0,
                                       ros_name='diagnostics.rate')
    # A command published before a reader matched is lost for it (volatile topic): a lockstep
    # loop whose simulator missed its first command would wait for good (command_gate.py).
    command_readers: int = declared(0, description='withhold the first commands until this many '
                                    'readers of effort_controller/commands have matched (the '
                                    'simulator, the estimator, a recorder), then publish the '
                                    'newest one; 0: no wait', low=0, high=1000)

    def __post_init__(self) -> None:
        check_declared(self, lambda name, reason: NodeParameterError(f'{name} {reason}'))
        if self.hold_timeout < self.estimate_timeout:
            raise NodeParameterError(f'hold_timeout must be >= estimate_timeout '
                                     f'({self.estimate_timeout} s), got {self.hold_timeout}')

    @property
    def estimate_limits(self) -> EstimateLimits:
        """The ranges of an acceptable estimate."""
        return EstimateLimits(self.max_abs_angle, self.max_abs_rate, self.max_stamp_jump,
                              self.reanchor_count)

    @property
    def tick_on_estimate(self) -> bool:
        """One tick per new estimate (lockstep), rather than on a timer."""
        return self.tick_mode == 'on_estimate'


PARAMETER_SPECS = (parameter_specs(ControllerConfig) + parameter_specs(ControllerNodeSettings)
                   + REALTIME_SPECS)


def configs_from_values(values: dict) -> tuple[ControllerConfig, ControllerNodeSettings]:
    """The controller's and the loop's settings from declared parameter values."""
    settings = config_from_values(ControllerNodeSettings, values)
    config = config_from_values(ControllerConfig, values, control_period=1.0 / settings.rate)
    return config, settings
