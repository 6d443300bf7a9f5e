"""Scenario → parameters: the parameter values of every node for one scenario.

The same values go to the nodes of a run in this process (``parameter_overrides``), through a
params file per node to the nodes started as processes, and to the offline loop. ROS-free but for
:func:`parameter_overrides` (which imports rclpy when called).
"""
from __future__ import annotations

from brachiation_experiments.scenario import SIM_FAULTS, Scenario, ScenarioError
from brachiation_model.declaration import check_known_keys


def node_parameters(scenario: Scenario) -> dict[str, dict]:
    """Parameter values of every node for ``scenario`` (validated against their declarations)."""
    from brachiation_control.controller_settings import PARAMETER_SPECS as CONTROLLER_SPECS
    from brachiation_estimator.estimator_settings import PARAMETER_SPECS as ESTIMATOR_SPECS

    lockstep = scenario.time_mode == 'lockstep'
    sim = {
        'time_mode': scenario.time_mode, 'step_size': scenario.control_period,
        'substeps': scenario.sim_substeps, 'initial_state': list(scenario.initial_state),
        'angle_noise_sigma': scenario.angle_sigma, 'seed': scenario.seed,
        'autostart': False, 'end_time': scenario.duration,
    }
    for key, value in scenario.plant.items():  # scales perturb the plant; values replace the model
        if key == 'engine':
            sim['plant.engine'] = value
            continue
        group = 'plant' if key.endswith('_scale') else 'model'
        sim[f'{group}.{key}'] = list(value) if isinstance(value, tuple) else float(value)
    if scenario.disturbance is not None:
        sim['disturbance.torque'] = list(scenario.disturbance.torque)
        sim['disturbance.start'] = scenario.disturbance.start
        sim['disturbance.end'] = scenario.disturbance.end
    plant_options = {'actuator.torque_noise_sigma': (scenario.torque_sigma, 0.0),
                     'actuator.time_constant': (scenario.actuator_time_constant, 0.0),
                     'actuator.response_gain': (scenario.actuator_response_gain, 1.0),
                     'sensor.delay': (scenario.measurement_delay, 0.0)}
    for name, (value, off) in plant_options.items():   # only what differs from the default
        if value != off:
            sim[name] = float(value)
    if scenario.pulses:
        sim['disturbance.pulses'] = [float(v) for p in scenario.pulses
                                     for v in (p.joint, p.t, p.width, p.amplitude)]
    for name in SIM_FAULTS:
        window = getattr(scenario.faults, name)
        if window is not None:
            sim[f'fault.{name}'] = [float(v) for v in window]
    estimator = {'rate': 1.0 / scenario.control_period}
    controller = {'tick_mode': 'on_estimate' if lockstep else 'timer',
                  'rate': 1.0 / scenario.control_period, 'use_default_setpoint': False}
    for section, target, specs in (('estimator', estimator, ESTIMATOR_SPECS),
                                   ('controller', controller, CONTROLLER_SPECS)):
        declared = {spec.name: spec for spec in specs}
        check_known_keys(getattr(scenario, section), declared,
                         lambda name, reason: ScenarioError(
                             f'{name}: {reason} (not a parameter of the node; see the README)'),
                         where=f'{section}.')
        for key, value in getattr(scenario, section).items():
            target[key] = _as_declared_type(declared[key].default, value, f'{section}.{key}')
    if scenario.robot != 'paper':          # model.robot of all three nodes
        for values in (sim, estimator, controller):
            values['model.robot'] = scenario.robot
    nodes = {'sim_node': sim, 'estimator_node': estimator, 'controller_node': controller}
    bars = scenario.bars()
    if bars is not None:   # the hybrid plant, traversed by the state machine
        sim['hybrid.bars'] = [float(v) for v in bars.ravel()]
        nodes['state_machine_node'] = {'hybrid.bars': sim['hybrid.bars']}
        for key, value in scenario.plant.items():
            if not key.endswith('_scale') and key != 'engine':   # it plans on the nominal model
                nodes['state_machine_node'][f'planner.model.{key}'] = float(value)
    return nodes


def _as_declared_type(default, value, key: str):
    """``value`` converted to the type of the parameter's ``default`` (a number for a double,
    a list of numbers for a double list, else as it is: rclpy checks the type), or
    :class:`ScenarioError` naming ``key``."""
    try:
        if isinstance(default, bool) or not isinstance(default, (float, list)):
            if isinstance(value, (dict, list)) and not isinstance(default, list):
                raise TypeError(f'expected a {type(default).__name__}')
            return value
        if isinstance(default, float):
            if isinstance(value, (bool, str)) or value is None:
                raise TypeError('expected a number')
            return float(value)
        if not isinstance(value, list) or any(isinstance(v, (bool, str)) or v is None
                                              for v in value):
            raise TypeError('expected a list of numbers')
        return [float(v) for v in value]
    except (TypeError, ValueError, OverflowError) as error:
        raise ScenarioError(f'{key}: {error}, got {value!r}') from None


def parameter_overrides(values: dict) -> list:
    """``{name: value}`` → rclpy ``Parameter`` overrides for a node's constructor."""
    from rclpy.parameter import Parameter   # the one rclpy use here: the DDS runner's

    return [Parameter(name, value=value) for name, value in values.items()]


def nested_parameters(flat: dict) -> dict:
    """``{'plant.m1': 1.0}`` → ``{'plant': {'m1': 1.0}}`` for a params file."""
    tree: dict = {}
    for key, value in flat.items():
        *groups, leaf = key.split('.')
        node = tree
        for group in groups:
            node = node.setdefault(group, {})
        node[leaf] = value
    return tree
