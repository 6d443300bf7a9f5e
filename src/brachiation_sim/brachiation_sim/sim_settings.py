"""Settings of the simulator's loop (:class:`SimNodeSettings`) and their parameters (ROS-free).

The node declares :data:`PARAMETER_SPECS` and builds its configurations with
:func:`configs_from_values`; the offline loop builds the same ones from the same values without
ROS. The plant's settings are :class:`~brachiation_sim.sim_config.SimConfig`; these are the loop's
(:class:`~brachiation_sim.sim_loop.SimLoop`) and the node's publishing.
"""
from __future__ import annotations

from dataclasses import dataclass

from brachiation_common.parameter_specs import config_from_values, parameter_specs
from brachiation_common.publish_rate import EVERY_SAMPLE
from brachiation_common.realtime import REALTIME_SPECS
from brachiation_model.declaration import declared
from brachiation_sim.sim_config import SimConfig

__all__ = ['SimNodeSettings', 'PARAMETER_SPECS', 'configs_from_values']


@dataclass(frozen=True)
class SimNodeSettings:
    """Settings of the simulator's loop and node (the plant's are :class:`SimConfig`)."""

    publish_ground_truth: bool = declared(True, description='publish ground_truth/joint_states')
    # Every step by default: the analysis (RMSE, settling, effort, chatter) reads every sample.
    ground_truth_rate: float = declared(EVERY_SAMPLE, description='ground_truth/joint_states '
                                        'per second of simulated time, on the grid k / rate; 0: '
                                        'every step (what the analysis of a bag needs)',
                                        unit='Hz', low=0.0, high=1e6,
                                        ros_name='ground_truth.rate')
    diagnostics_rate: float = declared(1.0, description='/diagnostics per second of wall time',
                                       unit='Hz', low=0.01, high=100.0,
                                       ros_name='diagnostics.rate')
    catch_up_steps: int = declared(50, description='real time: the plant is locked to the '
                                   'wall clock; a timer callback steps it as many whole steps as '
                                   'the wall time since the last one asks (late steps, counted), '
                                   'at most this many; beyond, the backlog is dropped (dropped '
                                   'steps, counted: the plant falls behind). 1: one step per '
                                   'callback (the plant falls behind whenever a callback is late)',
                                   low=1, high=100000)
    hold_until_first_command: bool = declared(
        True, description='realtime: keep the plant at its initial state (published with '
        'advancing stamps, not integrated) until the first command arrives, like a robot on its '
        'stand')
    autostart: bool = declared(True, description='start stepping at once (false: wait for the '
                               '~/start service)')
    end_time: float = declared(0.0, description='stop stepping at this simulated time; 0: never',
                               unit='s', low=0.0, high=1e9)
    lockstep_resend_period: float = declared(0.2, description='lockstep: re-send the last '
                                             'measurement while no command came', unit='s',
                                             low=0.01, high=10.0)
    realtime_warn_factor: float = declared(0.9, description='real time: warn when the achieved '
                                           'real-time factor over a second falls below this',
                                           low=0.0, high=1.0)
    markers_enabled: bool = declared(True, description='publish the robot as a MarkerArray on '
                                     'robot_markers', ros_name='markers.enabled')
    # A viewer's rate, not the loop's: an array costs milliseconds (built only when subscribed).
    markers_rate: float = declared(30.0, description='marker arrays per second of simulated time',
                                   unit='Hz', low=0.1, high=1000.0, ros_name='markers.rate')
    markers_trail_duration: float = declared(2.0, description="length of the free gripper's "
                                             'trail in the markers; 0: none', unit='s', low=0.0,
                                             high=60.0, ros_name='markers.trail_duration')


PARAMETER_SPECS = (parameter_specs(SimConfig) + parameter_specs(SimNodeSettings)
                   + REALTIME_SPECS)


def configs_from_values(values: dict) -> tuple[SimConfig, SimNodeSettings]:
    """The plant's and the loop's settings from declared parameter values."""
    return config_from_values(SimConfig, values), config_from_values(SimNodeSettings, values)
