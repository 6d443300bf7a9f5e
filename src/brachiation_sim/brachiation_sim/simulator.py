"""ROS-free plant simulator: fixed-step RK4 of the nonlinear model with actuator limits.

The simulator owns the *true* plant: its :class:`~brachiation_model.RobotParams` may differ from the
nominal ones the estimator and controller use (``inertia_scale``, ``mass_scale``,
``length_scale``, ``friction_scale``, ``torque_limit_scale``), which is how the paper's Table 2
robustness study and the robustness benchmark are run. Besides the model, the plant has options
that a real robot brings (all off by default, each a node parameter):

- torque noise: Gaussian ``w_k ~ N(0, sigma_T^2)`` on each actuated joint, drawn once per step and
  held over it, added after the limits (its own seeded generator: the angle noise is unchanged);
- actuator response: the torque acting on the plant follows the (clipped) command through
  ``u_k = u_{k-1} + k_eff (u_cmd - u_{k-1})`` with ``k_eff = k (1 - exp(-Ts / tau))``, a
  first-order lag of time constant ``tau`` discretised exactly (``tau = 0``: no lag) times the
  response gain ``k`` (``k > 1`` overshoots), clipped to the limits again;
- measurement delay ``d``: the sensor returns the angles of ``t - d`` (linear interpolation
  between steps; the initial angles before ``t = d``), then the angle noise is added;
- torque pulses: ``sum_p a_p exp(-(t - c_p)^2 / (2 w_p^2))`` on joint ``j_p``, added after the
  limits;
- faults, each over a window ``[start, start + duration)`` of simulated time (``duration 0``:
  off; docs/reliability.md): a measurement *dropout* (the sensor has no value:
  :meth:`Simulator.measure` returns None), a *stuck sensor* (it keeps returning the angles of the
  window's first sample, noise included), *noise spikes* (every ``period`` s of the window one
  sample is off by ``±amplitude`` rad on every angle, the sign alternating), and *actuator 2
  stuck at zero torque* (the second actuator gives no torque whatever it is commanded);
- a stale command (real time, older than ``command_timeout``): the actuators fall back to a
  damping-only torque ``T_i = -c_i dth_i`` (clipped to the limits; ``c = 0``: zero torque), which
  takes energy out of a robot that lost its controller instead of letting it swing up freely.

With ``bars`` set the plant is **hybrid** (docs/brachiation.md): gripper A starts on bar 0,
gripper B is free; :meth:`Simulator.grip` opens/closes a gripper; the free gripper catches a bar
when its grip is closed within ``capture_radius`` of it (the impact map of
:func:`brachiation_model.hybrid.impact_state`, energy lost reported), after which both grippers
hold and only the passive link moves; releasing the gripper the model hangs from while the other
holds hands the model over to the other gripper's frame (:func:`~brachiation_model.hybrid.
handover_state`, links 1 and 2 exchanged); releasing the last holding gripper is a fall, reported
in :attr:`Simulator.status` and :attr:`Simulator.events` (never an exception), after which the
plant is frozen. Without ``bars`` nothing of this runs and the plant is the one-pivot model.

The settings and their validators are :mod:`brachiation_sim.sim_config` (:class:`SimConfig`),
the sensor model :mod:`brachiation_sim.sensor`, the contact types :mod:`brachiation_sim.contact`. The node (:mod:`brachiation_sim.sim_node`)
only converts messages and calls this class.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

from brachiation_model import INPUT_DIM, JOINT_NAMES
from brachiation_model import hybrid, kernels

from .contact import GripError, HybridEvent, HybridState, HybridStatus
from .plant_engine import make_plant_engine
from .sensor import AngleSensor
from .sim_config import SimConfig, in_window

ANGLE_SLICE = slice(0, None, 2)  # x1, x3, x5 (any robot: every other from 0): the joint angles
RATE_SLICE = slice(1, None, 2)   # x2, x4, x6: the joint rates


class CommandError(ValueError):
    """An effort command that was rejected (wrong length, NaN/Inf, beyond ``max_command``); the
    applied torque is kept."""


class PlantDivergedError(ArithmeticError):
    """A step gave a non-finite state; the state is left at the last finite one."""


def validate_command(values: Sequence[float], max_command: float = math.inf,
                     inputs: int = INPUT_DIM) -> np.ndarray:
    """Return an effort command ``[T1, T2]`` as a float array, or raise :class:`CommandError`.

    A command must hold exactly ``inputs`` (2) finite values (the JointGroupEffortController
    contract for the actuated joints) with ``|T_i| <= max_command`` [N m].
    """
    if len(values) != inputs:
        raise CommandError(f'expected {inputs} efforts (one per actuator), got {len(values)} '
                           'values')
    command = np.array(values, dtype=float)
    # Python's math on the two floats: numpy's all/any/abs cost ~10 us per command here.
    floats = command.tolist()
    if not all(map(math.isfinite, floats)):
        raise CommandError(f'efforts must be finite, got {floats}')
    if max(map(abs, floats)) > max_command:
        raise CommandError(f'efforts beyond ±{max_command:g} N*m, got {floats}')
    return command


class Simulator:
    """The true plant: state, held torque, measurement noise, simulated time.

    Parameters
    ----------
    config : SimConfig
        Validated settings; kept for :meth:`reset`.

    Notes
    -----
    :attr:`state` is always in the frame of the gripper the model hangs from
    (:attr:`contact`): ``[th1, dth1, th2, dth2, th3, dth3]`` with link 1 the holding link, and
    :attr:`plant` the matching parameters (:func:`brachiation_model.hybrid.params_holding`).
    Without ``bars`` that is gripper A and ``config.plant`` for ever.
    """

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self._limits = np.array(config.plant.torque_limits)
        self._dt = config.step_size
        self._disturbance = np.array(config.disturbance_torque)
        self._actuator_gain = config.actuator_gain
        self.sensor = AngleSensor(config)
        self._bars = None if config.bars is None else np.array(config.bars, dtype=float)
        self._damping = np.array(config.stale_damping)
        self._inputs = config.model.input_dim                   # M
        self._actuated_rates = [2 * j + 1 for j in config.model.actuated_joints]
        kernels.preload()            # not on the first step: it would start ~1 s late
        self.reset()

    def reset(self) -> None:
        """Return to ``initial_state`` at t = 0 with zero torque and fresh noise generators."""
        self.state = np.array(self.config.initial_state, dtype=float)
        self.applied_torque = np.zeros(self._inputs)
        self.commanded_torque = np.zeros(self._inputs)
        self.saturated = np.zeros(self._inputs, dtype=bool)
        self.steps = 0
        self.rejected_commands = 0
        self.sensor.reset(self.state[ANGLE_SLICE])
        # Its own stream, so switching torque noise on leaves the angle-noise draws unchanged.
        self._torque_rng = np.random.default_rng((self.config.seed, 1))
        self.plant = self.config.plant
        # steps the hanging plant: our RK4 or MuJoCo (plant.engine), renewed with the holding
        # frame on a hand-over
        self._engine = make_plant_engine(self.config.plant_engine, self.plant)
        self.status = HybridStatus.HANGING
        self.events: list[HybridEvent] = []
        self.contact: Optional[hybrid.Contact] = None
        self.second_contact: Optional[hybrid.Contact] = None
        self.closed = {'A': True, 'B': False}
        if self._bars is not None:
            self.contact = hybrid.Contact('A', 0, tuple(self._bars[0]))

    @property
    def time(self) -> float:
        """Simulated time since the last reset [s]."""
        return self.steps * self._dt

    def set_command(self, values: Sequence[float]) -> np.ndarray:
        """Validate, clip to the actuator limits and hold a command; return the applied torque.

        Raises
        ------
        CommandError
            For a wrong-length or non-finite command; the held torque is then unchanged.
        """
        try:
            command = validate_command(values, self.config.max_command, self._inputs)
        except CommandError:
            self.rejected_commands += 1
            raise
        self.commanded_torque = np.clip(command, -self._limits, self._limits)
        self.saturated = self.commanded_torque != command
        if self._actuator_gain == 1.0:
            self.applied_torque = self.commanded_torque
        return self.commanded_torque

    def hold_zero_torque(self) -> None:
        """Fall back to zero torque."""
        self._hold_torque(np.zeros(self._inputs))

    def hold_stale_torque(self) -> np.ndarray:
        """The stale-command fallback: ``T_i = -c_i dth_i`` (``stale_damping``), clipped; returned.

        Called every step while the command is stale, so the torque follows the rates.
        """
        torque = np.clip(-self._damping * self.state[self._actuated_rates], -self._limits,
                         self._limits)
        self._hold_torque(torque)
        return torque

    def _hold_torque(self, torque: np.ndarray) -> None:
        self.commanded_torque = torque
        if self._actuator_gain == 1.0:
            self.applied_torque = self.commanded_torque
        self.saturated = np.zeros(self._inputs, dtype=bool)

    def external_torque(self, t: float) -> Optional[np.ndarray]:
        """Torque added after the limits at time ``t`` [N m]: disturbance + pulses (None: none)."""
        torque = None
        if self.config.disturbance_start <= t < self.config.disturbance_end:
            torque = self._disturbance.copy()
        for joint, centre, width, amplitude in self.config.torque_pulses or ():
            z = (t - centre) / width
            if abs(z) < 10.0:          # exp(-50) ~ 2e-22 of the amplitude: nothing
                torque = np.zeros(self._inputs) if torque is None else torque
                torque[joint] += amplitude * math.exp(-0.5 * z * z)
        return torque

    def step(self) -> np.ndarray:
        """Integrate the plant over one ``step_size`` with the held torque; return the new state.

        The actuators move the applied torque towards the command first (when they have a
        response), then the external torque and the torque noise of this step are added.

        Raises
        ------
        PlantDivergedError
            If the step gave a non-finite state (the state and time are left unchanged).
        """
        if self._actuator_gain != 1.0:
            self.applied_torque = np.clip(
                self.applied_torque + self._actuator_gain
                * (self.commanded_torque - self.applied_torque), -self._limits, self._limits)
        if in_window(self.config.actuator2_zero, self.time):
            self.applied_torque = self.applied_torque.copy()
            self.applied_torque[1:2] = 0.0          # actuator 2 (if there is one)
        torque = self.applied_torque
        if self.status is HybridStatus.HANGING:
            external = self.external_torque(self.time)
            if external is not None:
                torque = torque + external
            if self.config.torque_noise_sigma > 0.0:
                torque = torque + self._torque_rng.normal(0.0, self.config.torque_noise_sigma,
                                                          size=self._inputs)
            state = self._engine.step(self.state, torque, self._dt, self.config.substeps)
        elif self.status is HybridStatus.DOUBLE_SUPPORT:   # the bars take the torques
            state = hybrid.double_support_step(self.state, self._dt, self.plant,
                                               self.config.substeps)
        else:                                              # fallen: frozen where it let go
            state = self.state
        if not np.isfinite(state).all():
            raise PlantDivergedError(f'the plant state became non-finite at t = {self.time} s '
                                     f'from {self.state.tolist()} with torque {torque.tolist()}')
        self.state = state
        self.steps += 1
        if self._bars is not None and self.status is HybridStatus.HANGING:
            self._try_catch()
        self.sensor.record(self.state[ANGLE_SLICE])
        return self.state

    # ------------------------------------------------------------------ hybrid plant
    def free_gripper_position(self) -> np.ndarray:
        """World position of the free gripper (tip of the model's link 2) [m].

        Raises
        ------
        GripError
            Without ``bars`` (there is no world placement of the pivot).
        """
        self._require_bars()
        return hybrid.gripper_positions(self.state, self.plant, self.contact.pivot)[1]

    def hybrid_state(self) -> HybridState:
        """The contact status, the contacts and the commanded grips (see :class:`HybridState`)."""
        return HybridState(self.status, self.contact, self.second_contact, dict(self.closed))

    def _require_bars(self) -> None:
        if self._bars is None:
            raise GripError('the plant has no bars (set hybrid.bars for the hybrid plant)')

    def grip(self, gripper: str, closed: bool) -> None:
        """Command gripper ``gripper`` ('A' or 'B') closed or open; apply what follows at once.

        Closing the free gripper within ``capture_radius`` of a bar catches it (impact). Opening
        the gripper the model hangs from while the other holds hands over (the state switches to
        the other gripper's frame); opening the other one in double support hangs from the
        first again; opening the only holding gripper is a fall. Nothing here raises for a
        physically possible command: the outcome is in :attr:`status` and :attr:`events`.

        Raises
        ------
        GripError
            Without ``bars``, or for a gripper name other than 'A' / 'B'.
        """
        self._require_bars()
        if gripper not in hybrid.GRIPPERS:
            raise GripError(f"gripper must be 'A' or 'B', got {gripper!r}")
        self.closed[gripper] = bool(closed)
        if closed:
            if self.status is HybridStatus.HANGING:
                self._try_catch()
            return
        if self.status is HybridStatus.FALL:
            return
        if gripper == self.contact.gripper:
            released = self.contact
            if self.second_contact is None:
                self.status = HybridStatus.FALL
                self.events.append(HybridEvent('release', self.time, gripper, released.bar))
                self.events.append(HybridEvent('fall', self.time, gripper, released.bar))
                return
            self._hand_over()
        elif self.second_contact is not None:          # let the just-caught bar go again
            released = self.second_contact
            self.second_contact = None
            self.status = HybridStatus.HANGING
        else:
            return                                     # the free gripper opened: nothing to do
        self.events.append(HybridEvent('release', self.time, gripper, released.bar))

    def _hand_over(self) -> None:
        """Switch the state, the plant and the delay line to the other gripper's frame."""
        self.state = hybrid.handover_state(self.state)
        self.plant = hybrid.params_holding(self.second_contact.gripper, self.config.plant)
        self._engine = make_plant_engine(self.config.plant_engine, self.plant)
        self.contact, self.second_contact = self.second_contact, None
        self.status = HybridStatus.HANGING
        self.sensor.hand_over(self.state[ANGLE_SLICE])

    def _try_catch(self) -> None:
        """Catch the nearest bar within ``capture_radius`` if the free gripper is closed."""
        free = hybrid.other_gripper(self.contact.gripper)
        if not self.closed[free]:
            return
        position = self.free_gripper_position()
        distances = np.hypot(*(self._bars - position).T)
        distances[self.contact.bar] = math.inf
        bar = int(np.argmin(distances))
        if distances[bar] > self.config.capture_radius:
            return
        try:
            state, lost = hybrid.impact_state(self.state, self.plant)
        except ValueError:           # links aligned at full reach: the impulse is not unique
            return
        self.state = state
        # The jaws close where the gripper is (within the capture radius of the bar's axis).
        self.second_contact = hybrid.Contact(free, bar, tuple(position))
        self.status = HybridStatus.DOUBLE_SUPPORT
        self.events.append(HybridEvent('catch', self.time, free, bar, lost))

    def true_angles_at_delay(self) -> np.ndarray:
        """The true angles of ``t - measurement_delay`` [rad] (linear between steps)."""
        return self.sensor.true_angles_at_delay(self.state[ANGLE_SLICE], self.steps)

    def measure(self) -> Optional[np.ndarray]:
        """Joint angles [θ1, θ2, θ3] [rad] as a sensor reads them (:class:`~.sensor.AngleSensor`:
        delay, noise, dropout, stuck sensor, noise spikes).

        ``None`` during a dropout (the sensor has no value). Call once per step: the noise draws
        and the faults' sample counting advance with each call. In the frame of the holding
        gripper (:attr:`contact`; see docs/model.md, "hybrid plant"): after a hand-over the
        readings switch frames with the state.
        """
        return self.sensor.measure(self.time, self.state[ANGLE_SLICE], self.steps)


__all__ = ['ANGLE_SLICE', 'RATE_SLICE', 'CommandError', 'JOINT_NAMES', 'PlantDivergedError',
           'Simulator', 'validate_command']
