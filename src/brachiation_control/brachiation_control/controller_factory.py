"""Choose the controller of a configuration (the one place that knows every controller class)."""
from __future__ import annotations

from .baselines import LqrController, PdGravityController
from .controller_base import Controller
from .controller_config import ControllerConfig, ControllerType
from .hinf_controller import HInfinityController
from .mpc_controller import MpcController

__all__ = ['make_controller', 'CONTROLLERS']

CONTROLLERS = {ControllerType.HINF: HInfinityController,
               ControllerType.LQR: LqrController,
               ControllerType.PD: PdGravityController,
               ControllerType.MPC: MpcController}
"""Controller class per :class:`ControllerType`."""


def make_controller(config: ControllerConfig) -> Controller:
    """Instantiate the controller selected by ``config.controller_type``."""
    return CONTROLLERS[config.controller_type](config)
