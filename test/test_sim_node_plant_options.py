"""sim_node takes every plant option of the benchmark as a ROS parameter (so any benchmark case
also runs through the ROS graph)."""
import pytest
from rclpy.parameter import Parameter

from brachiation_common.parameters import NodeParameterError
from brachiation_sim.sim_node import SimNode


def test_plant_options_are_node_parameters(ros_context):
    overrides = {'actuator.torque_noise_sigma': 2.0, 'actuator.time_constant': 0.01,
                 'actuator.response_gain': 0.8, 'sensor.delay': 0.004,
                 'disturbance.pulses': [2.0, 1.0, 0.05, -30.0],
                 'plant.length_scale': [1.0, 1.2, 1.0], 'plant.friction_scale': [1.0, 1.0, 3.0],
                 'plant.torque_limit_scale': [0.5, 0.25]}
    node = SimNode(context=ros_context, parameter_overrides=[
        Parameter(name, value=value) for name, value in overrides.items()])
    try:
        config = node.config
        assert (config.torque_noise_sigma, config.actuator_time_constant,
                config.actuator_response_gain, config.measurement_delay) == (2.0, 0.01, 0.8, 0.004)
        assert config.torque_pulses == ((1, 1.0, 0.05, -30.0),)
        assert config.plant.l2 == pytest.approx(1.2) and config.plant.b3 == pytest.approx(0.3)
        assert config.plant.torque_limits == (100.0, 75.0)
    finally:
        node.destroy_node()
    default = SimNode(context=ros_context)
    try:
        assert default.config.torque_pulses is None and default.config.measurement_delay == 0.0
    finally:
        default.destroy_node()


def test_bad_pulse_parameter_stops_start_up(ros_context):
    with pytest.raises(NodeParameterError, match='torque_pulses'):
        SimNode(context=ros_context,
                parameter_overrides=[Parameter('disturbance.pulses', value=[3.0, 1.0, 0.1, 1.0])])
