"""A robot's defaults replace only the settings not given: an explicit value wins, even one equal
to the paper's default (the configs know which fields were given, they do not compare values).

Through every path a setting takes: a mapping (``from_mapping``), declared parameter values
(``full_values``, what the offline loop and a node read), ``replace``, and real rclpy parameter
overrides on a node (``declare_parameters``).
"""
import numpy as np
import pytest

from brachiation_common.parameter_specs import full_values
from brachiation_control import controller_settings
from brachiation_control.controller_config import ControllerConfig
from brachiation_estimator import estimator_settings
from brachiation_estimator.filter_config import FilterConfig
from brachiation_model import RobotParams
from brachiation_model.robots import cached_robot
from brachiation_sim import sim_settings
from brachiation_sim.sim_config import SimConfig

PAPER_R = ControllerConfig().r                  # 0.01
PAPER_Q_DIAG = ControllerConfig().q_diag        # 6 entries: RicMonk has 6 states too
TUNING = cached_robot('ricmonk').tuning['controller']


def test_a_controller_setting_given_equal_to_the_papers_default_is_kept():
    config = ControllerConfig.from_mapping({'model': {'robot': 'ricmonk'}, 'r': PAPER_R,
                                            'q_diag': list(PAPER_Q_DIAG)})
    assert config.r == PAPER_R and config.q_diag == PAPER_Q_DIAG
    assert config.rho == TUNING['rho']                       # not given: the robot's
    assert config.stability_margin == TUNING['stability_margin']


def test_declared_values_know_the_given_ones():
    values = full_values(controller_settings.PARAMETER_SPECS,
                         {'model.robot': 'ricmonk', 'r': PAPER_R})
    config, _ = controller_settings.configs_from_values(values)
    assert config.r == PAPER_R and config.q_diag == tuple(TUNING['q_diag'])
    changed = config.replace(rho=30.0, q_diag=PAPER_Q_DIAG)   # replace gives its fields too
    assert (changed.rho, changed.r, changed.q_diag) == (30.0, PAPER_R, PAPER_Q_DIAG)
    untouched, _ = controller_settings.configs_from_values(
        full_values(controller_settings.PARAMETER_SPECS, {'model.robot': 'ricmonk'}))
    assert untouched.r == TUNING['r'] and untouched.q_diag == tuple(TUNING['q_diag'])


def test_simulator_and_filter_keep_a_given_paper_default():
    paper_x0 = SimConfig().initial_state                     # 6 entries, paper's setpoint + 0.1
    sim, _ = sim_settings.configs_from_values(
        full_values(sim_settings.PARAMETER_SPECS, {'model.robot': 'ricmonk',
                                                   'initial_state': list(paper_x0)}))
    assert sim.initial_state == paper_x0
    sized, _ = sim_settings.configs_from_values(
        full_values(sim_settings.PARAMETER_SPECS, {'model.robot': 'ricmonk'}))
    assert sized.initial_state != paper_x0                   # not given: the robot's rest
    paper_x0_filter = FilterConfig().x0
    given = estimator_settings.configs_from_values(
        full_values(estimator_settings.PARAMETER_SPECS,
                    {'model.robot': 'ricmonk', 'x0': list(paper_x0_filter)})).filter
    assert tuple(given.x0) == tuple(paper_x0_filter)
    rest = FilterConfig.from_mapping({'params': RobotParams(robot='ricmonk')})
    np.testing.assert_allclose(np.asarray(rest.x0)[0::2],
                               cached_robot('ricmonk').rest_angles())


def test_node_parameter_overrides_are_the_given_settings(ros_context):
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from brachiation_common.parameters import declare_parameters

    node = Node('robot_defaults_probe', context=ros_context, parameter_overrides=[
        Parameter('model.robot', value='ricmonk'), Parameter('r', value=PAPER_R)])
    try:
        values = declare_parameters(node, controller_settings.PARAMETER_SPECS)
        config, _ = controller_settings.configs_from_values(values)
    finally:
        node.destroy_node()
    assert config.r == PAPER_R and config.rho == TUNING['rho']


def test_python_construction_without_given_keeps_the_old_rule():
    """Built in Python, a config cannot know its keyword arguments: a value equal to the default
    counts as not given (``given=`` says otherwise)."""
    model = RobotParams(robot='ricmonk')
    assert ControllerConfig(model=model, r=PAPER_R).r == TUNING['r']
    assert ControllerConfig(model=model, r=PAPER_R, given=frozenset({'r'})).r == PAPER_R
