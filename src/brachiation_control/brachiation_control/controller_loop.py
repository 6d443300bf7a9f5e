"""The controller's loop policy, ROS-free: what is commanded with which estimate, setpoint, target.

:class:`ControllerLoop` owns every decision between the inputs of the controller node and the
command it publishes; the node converts messages and calls it, and the offline loop
(:class:`brachiation_experiments.offline_loop.OfflineLoop`) drives the same object, so the two
cannot drift apart. The rules (the controller node's docstring states them for a user):

- **Estimates** are checked by :class:`~brachiation_control.input_guard.EstimateGuard` (finite,
  within range, stamp after the last accepted one); a rejected or gated one is answered in
  on-estimate mode by a *hold* tick (the last command, ``HOLD``), so a lockstep loop never stalls.
- **Before the first estimate** a tick publishes a status only (no command: an idle zero torque
  would release a simulator that holds the robot until its first command); with no setpoint, zero
  torque (``IDLE``); after a fall reported by the grippers, zero torque (``FAULT``).
- **A fall report** (``gripper_states``, state only the hybrid simulator reports) is believed only
  in a brachiation run (the estimates are in a gripper's frame, or a gripper state holding a bar
  came first) and never for good: until a gripper state without the fall, or
  ``fall_report_timeout`` seconds on the estimates' clock without another fall report (the
  simulator repeats it with every sample); one sent outside a brachiation run is rejected
  (counted). A fall no longer believed is said in the status message of each tick until cleared.
- **Setpoints** take effect at their stamp on the estimates' clock
  (:class:`~brachiation_control.setpoint_queue.SetpointQueue`); wall-clock stamps received before
  the first estimate are placed at it (:func:`~brachiation_control.setpoint_queue.effect_time`).
  A **reference** takes effect on receipt (before the first estimate: at it) and drops the queued
  setpoints; a setpoint due later ends it (the latest wins).
- **Hand-over**: when the estimates' frame switches between the two grippers' frames, the target
  is mapped to the new frame and held, unless a target was sent for that frame (then it applies).
- **Stale estimates** (timer mode): older than ``estimate_timeout`` (wall time since arrival) the
  last command is held (``HOLD``), older than ``hold_timeout`` the setpoint's equilibrium torque
  only (``FALLBACK``).
- **Late loop** (timer mode, :mod:`~brachiation_control.lateness`): a tick whose period or
  estimate age exceeds ``late_bound`` switches to the conservative law, the feedback scaled by
  ``degraded_gain`` about the equilibrium torque (``DEGRADED``) until ``on_time_ticks`` on-time ticks in a row; the stale rules above win.
- **Start-up** (``command_readers``): no command goes out before that many readers of the
  command topic have matched (:class:`~brachiation_control.command_gate.CommandGate`); the newest
  one withheld goes out once they have, on the next estimate (a re-sent one too).
- Every command is finite and within the limits (:func:`~brachiation_control.input_guard.
  finite_command`); a bad one is replaced by the equilibrium torque (``FAULT``).

Where to add a policy: a new *input* rule (e.g. trust the gripper state only from the simulator)
is a method or a check in the ``on_*`` handlers; a new *tick* rule (e.g. a degraded mode when
the loop is late) is a branch of :meth:`ControllerLoop.tick` returning its own
:class:`ControlMode` (add the mode to ``ControllerStatus.msg`` with the same number).

Core module: numpy and the controller package only (no rclpy).
"""
from __future__ import annotations

import enum
import time
from typing import Callable, NamedTuple, Optional

import numpy as np

from brachiation_common import topics
from brachiation_common.node_log import LogFunction, python_log
from brachiation_control.command_gate import CommandGate
from brachiation_control.controller_base import Controller, ControlOutput
from brachiation_control.controller_config import ControllerConfig, ControllerInputError
from brachiation_control.controller_factory import make_controller
from brachiation_control.controller_settings import ControllerNodeSettings
from brachiation_control.input_guard import (EstimateGuard, FallbackMode, fallback_mode,
                                             fallback_torque, finite_command)
from brachiation_control.lateness import LatenessMonitor
from brachiation_control.reference import ReferenceTrajectory, reference_from_points
from brachiation_control.setpoint_queue import (SetpointError, SetpointQueue, default_setpoint,
                                                effect_time, on_wall_clock)

__all__ = ['GRIPPER_FRAMES', 'ControlMode', 'TickResult', 'ControllerLoop']

GRIPPER_FRAMES = frozenset(topics.GRIPPER_FRAMES.values())
"""The estimates' ``frame_id`` on the hybrid plant: the frame of the holding gripper."""
_GRIPPER_OF_FRAME = {frame: gripper for gripper, frame in topics.GRIPPER_FRAMES.items()}

class ControlMode(enum.IntEnum):
    """The mode of one tick (the numbers of ``ControllerStatus.MODE_*``)."""

    IDLE = 0        #: no estimate or no setpoint yet
    ACTIVE = 1      #: feedback control
    FAULT = 2       #: no valid gain / a replaced command / the robot fell
    HOLD = 3        #: last command held
    FALLBACK = 4    #: the setpoint's equilibrium torque only
    DEGRADED = 5    #: the loop is late: the feedback scaled down (lateness.py)


class TickResult(NamedTuple):
    """What one tick commands and reports.

    Attributes
    ----------
    mode : ControlMode
    command : ndarray (2,) or None
        Torque to publish [N m]; None: publish no command (status only).
    message : str
        Why (empty on a normal active tick).
    output : ControlOutput or None
        The controller's output on a computed tick (its fields fill the status).
    effort : ndarray (2,)
        The effort to report [N m] (None: zero).
    """

    mode: ControlMode
    command: Optional[np.ndarray]
    message: str
    output: Optional[ControlOutput] = None
    effort: Optional[np.ndarray] = None


class ControllerLoop:
    """The loop policy of the module docstring around one controller.

    Parameters
    ----------
    config : ControllerConfig
    settings : ControllerNodeSettings
    controller : Controller, optional
        Default ``make_controller(config)``.
    log : LogFunction, optional
        Where messages go (default: Python logging).
    monotonic : callable, optional
        Steady clock [s] for the age of an estimate (default ``time.monotonic``).
    wall_clock : callable, optional
        Wall clock [s] of wall-clock stamps (default ``time.time``).

    Attributes
    ----------
    controller, guard (EstimateGuard), setpoints (SetpointQueue)
    command_gate : CommandGate
        Withholds the commands until their readers have matched (lockstep start-up).
    rejected_messages : int
        Inputs rejected since start (estimates, setpoints, references).
    replaced_commands : int
        Non-finite commands replaced by the equilibrium torque.
    ticks : int
        Computed (active) ticks since the last reset.
    """

    def __init__(self, config: ControllerConfig, settings: ControllerNodeSettings,
                 controller: Optional[Controller] = None, log: Optional[LogFunction] = None,
                 monotonic: Callable[[], float] = time.monotonic,
                 wall_clock: Callable[[], float] = time.time) -> None:
        self.config, self.settings = config, settings
        self.controller = make_controller(config) if controller is None else controller
        self.guard = EstimateGuard(settings.estimate_limits, joints=config.model.state_dim // 2)
        self.setpoints = SetpointQueue(config.model, settings.setpoint_policy)
        self.command_gate = CommandGate(settings.command_readers)   # no command before its readers
        self.tick_on_estimate = settings.tick_on_estimate
        self._limits = np.array(config.torque_limits, dtype=float)
        self._zero = np.zeros(config.model.input_dim)   # [N m] the zero command
        self._log = log or python_log
        self._monotonic, self._wall_clock = monotonic, wall_clock
        self.rejected_messages = 0
        self.replaced_commands = 0
        self.lateness = LatenessMonitor(settings.late_bound, settings.on_time_ticks,
                                        1.0 / settings.rate)
        self.reset()
        if settings.use_default_setpoint:
            self._apply_setpoint(np.array(default_setpoint(settings, config.model), dtype=float))

    def reset(self) -> None:
        """Forget estimates, pending targets and the controller's warm start (keep the setpoint)."""
        self.controller.reset()
        self.lateness.reset()
        self.x_hat: Optional[np.ndarray] = None
        self.estimate_stamp = -np.inf      # [s] stamp of the last estimate used
        self._estimate_wall = -np.inf      # [s] steady-clock time it arrived
        self.last_command = self._zero.copy()   # [N m] last command of an active tick
        self.guard.reset()
        self.setpoints.clear()
        self._unplaced: list = []          # wall-stamped setpoints before the first estimate
        self._unplaced_reference = None    # (stamp, reference) received before any estimate
        self.fallen = False                # the last gripper state reported a fall
        self._fall_stamp = -np.inf         # [s] estimates' clock at the last fall report
        self._bars_reported = False        # a gripper state holding a bar was received
        self._fall_note_logged = False     # the "fall not believed" note was logged
        self.frame: Optional[str] = None   # frame_id of the last estimate used
        self.frame_pending: dict = {}      # frame -> target sent for it, before the switch
        self.ticks = 0

    @property
    def status_stamp(self) -> float:
        """Stamp of a tick's status: that of the estimate it used (0 before any) [s]."""
        return max(self.estimate_stamp, 0.0)

    # --- inputs ------------------------------------------------------------------------------
    def reject(self, what: str, error: Exception | str) -> None:
        """Count and log an input that is not used."""
        self.rejected_messages += 1
        self._log('warning', f'rejected {what}: {error}', f'rejected {what}')

    def on_bad_estimate(self, error: Exception | str) -> Optional[TickResult]:
        """An estimate message that could not be read; in on-estimate mode the hold tick."""
        self.reject('state estimate', error)
        return self._hold_tick('state estimate rejected')

    def on_gated_estimate(self) -> Optional[TickResult]:
        """The estimator gated its measurement: its held estimate is suspect and is not used.

        Timer ticks go on with the last accepted estimate, whose age the stale rules watch; the
        estimator restarts from the measurements after ``gate_reset_count`` of these.
        """
        return self._hold_tick('state estimate gated by the estimator (innovation gate)')

    def on_estimate(self, stamp: float, x_hat: np.ndarray, frame: str = '') -> \
            Optional[TickResult]:
        """An estimate ``x_hat`` (6,) stamped ``stamp`` [s] in ``frame``.

        Returns the tick it triggers (on-estimate mode: a normal tick, or the hold tick of a
        rejected estimate), or None (timer mode, or a re-sent estimate).
        """
        accepted, reason = self.guard.check(stamp, x_hat)
        if not accepted:
            if reason is None:     # re-sent, nothing new
                return None
            self.reject('state estimate', f'{reason.value} (stamp {stamp:.9g} s, last accepted '
                        f'{self.guard.last_stamp}, x {np.asarray(x_hat).tolist()})')
            return self._hold_tick(f'state estimate rejected ({reason.value})')
        first = self.x_hat is None
        if frame != self.frame:
            previous, self.frame = self.frame, frame
            if previous in GRIPPER_FRAMES and frame in GRIPPER_FRAMES:
                pending = self.frame_pending.pop(frame, None)
                self.frame_pending.clear()
                self._hand_over(frame, hold_mapped_target=pending is None)
                if pending is not None:
                    pending()
            elif frame in GRIPPER_FRAMES:   # the first frame: the model of the holding gripper
                self.controller.hand_over(_GRIPPER_OF_FRAME[frame], map_target=False)
        self.x_hat = x_hat
        self.estimate_stamp = stamp
        self._estimate_wall = self._monotonic()
        if first:
            for setpoint_stamp, theta in self._unplaced:
                self._queue_setpoint(setpoint_stamp, theta)
            self._unplaced.clear()
            if self._unplaced_reference is not None:
                self._apply_reference(*self._unplaced_reference)
                self._unplaced_reference = None
        return self.tick() if self.tick_on_estimate else None

    def on_setpoint(self, stamp: float, theta, frame: str = '') -> None:
        """A setpoint ``theta`` [rad] stamped ``stamp`` [s] for ``frame`` ('' : the current)."""
        try:
            theta = np.asarray(theta, dtype=float)
            self.setpoints.check(theta)   # fail now, not when placed
        except SetpointError as error:
            self.reject('setpoint', error)
            return
        if self._for_other_frame(frame):
            self.frame_pending[frame] = lambda: self._switch_setpoint(theta)
            return
        if self.x_hat is None and on_wall_clock(stamp):
            self._unplaced.append((stamp, theta))   # placed on the estimates' clock later
            return
        self._queue_setpoint(stamp, theta)

    def checked_reference(self, times, positions, velocities, accelerations=None,
                          efforts=None) -> ReferenceTrajectory:
        """A reference from points (times from 0), checked against the estimate bounds and the
        torque limits (raises :class:`~brachiation_control.reference.TrajectoryError`)."""
        return reference_from_points(0.0, times, positions, velocities, accelerations, efforts,
                                     max_abs_angle=self.settings.max_abs_angle,
                                     max_abs_rate=self.settings.max_abs_rate,
                                     torque_limits=self.config.torque_limits)

    def on_reference(self, start: float, reference: Optional[ReferenceTrajectory],
                     frame: str = '') -> None:
        """Track ``reference`` (times from 0) from ``start`` [s] (0: from the latest estimate;
        a wall-clock stamp is placed like a setpoint's); None: back to the last setpoint."""
        if reference is None:
            self._unplaced_reference = None
            self.controller.set_reference(None)
            self._log('info', 'empty reference trajectory: back to the last setpoint', None)
            return
        if self._for_other_frame(frame):
            self.frame_pending[frame] = lambda: self._apply_reference(start, reference)
            return
        if self.x_hat is None:
            self._unplaced_reference = (start, reference)
            return
        self._apply_reference(start, reference)

    def on_gripper_state(self, fallen: bool) -> None:
        """The grippers' state (a consistent one: ``conversions.gripper_reading``): ``fallen``
        (no gripper holds) commands zero torque while :attr:`fall_believed`; not fallen (a
        gripper holds a bar) clears it and marks the run as a brachiation run."""
        if not fallen:
            if self.fallen:
                self._log('info', 'gripper_states: a gripper holds again: control resumes', None)
            self.fallen = False
            self._bars_reported = True
            return
        if not self.in_brachiation_run:
            self.fallen = False
            self.reject('gripper state', 'a fall reported outside a brachiation run (the '
                        'estimates are in no gripper frame and no gripper held a bar): ignored')
            return
        if not self.fall_believed:
            self._log('error', 'gripper_states: the robot fell (no gripper holds): zero torque '
                      f'while the fall is reported (at most {self.settings.fall_report_timeout} '
                      "s on the estimates' clock after the last report)", None)
        self.fallen = True
        self._fall_stamp = self.estimate_stamp
        self._fall_note_logged = False

    @property
    def in_brachiation_run(self) -> bool:
        """Whether a fall report makes sense: the estimates are in a gripper's frame, or a
        gripper state holding a bar was received (since the last reset)."""
        return self.frame in GRIPPER_FRAMES or self._bars_reported

    @property
    def fall_since(self) -> float:
        """Time on the estimates' clock since the last fall report [s] (inf: none before the
        first estimate)."""
        if self._fall_stamp == -np.inf:
            return np.inf
        return self.estimate_stamp - self._fall_stamp

    @property
    def fall_believed(self) -> bool:
        """A fall was reported, in a brachiation run, at most ``fall_report_timeout`` ago."""
        return (self.fallen and self.in_brachiation_run
                and self.fall_since <= self.settings.fall_report_timeout)

    def _fall_note(self) -> str:
        """The status note while a reported fall is no longer believed ('' otherwise)."""
        if not self.fallen or self.fall_believed:
            return ''
        return (f'gripper_states reported a fall {self.fall_since:.3f} s ago and none since '
                f'(> fall_report_timeout {self.settings.fall_report_timeout} s): not believed, '
                'control resumed')

    # --- policy helpers ----------------------------------------------------------------------
    def _for_other_frame(self, frame: str) -> bool:
        """Whether a target in ``frame`` is for after a hand-over the estimates have not made."""
        return frame in GRIPPER_FRAMES and self.frame in GRIPPER_FRAMES and frame != self.frame

    def _switch_setpoint(self, theta: np.ndarray) -> None:
        """At a hand-over: the setpoint sent for the new frame replaces everything queued."""
        self.setpoints.clear()
        self._apply_setpoint(theta)

    def _hand_over(self, frame: str, hold_mapped_target: bool) -> None:
        """The controller to the new gripper's model and frame (:meth:`Controller.hand_over`),
        holding the current target mapped to that frame unless a target was sent for it."""
        had_target = self.controller.setpoint is not None
        self.controller.hand_over(_GRIPPER_OF_FRAME[frame], map_target=hold_mapped_target)
        if not had_target or not hold_mapped_target:
            return
        self.setpoints.clear()   # queued in the old frame
        self._log('info', f'hand-over to {frame}: holding the mapped target '
                  f'{self.controller.setpoint[0::2].round(4).tolist()} rad', None)

    def _queue_setpoint(self, stamp: float, theta: np.ndarray) -> None:
        """Queue a checked setpoint at its time on the estimates' clock (see effect_time)."""
        t = stamp
        if on_wall_clock(stamp) and self.x_hat is not None:
            t = effect_time(stamp, self.estimate_stamp, self._wall_clock())
            if t != stamp:
                self._log('info', f'setpoint stamped {stamp:.3f} s on the wall clock: takes '
                          f"effect at {t:.3f} s on the estimates' clock", 'wall setpoint')
        try:
            warning = self.setpoints.push(t, theta)
        except SetpointError as error:
            self.reject('setpoint', error)
            return
        if warning:
            self._log('warning', warning, 'setpoint warning')

    def _apply_reference(self, stamp: float, reference: ReferenceTrajectory) -> None:
        if stamp == 0.0:
            start = self.estimate_stamp
        elif on_wall_clock(stamp):
            start = effect_time(stamp, self.estimate_stamp, self._wall_clock())
        else:
            start = stamp
        self.setpoints.clear()   # sent before this reference: superseded (the latest wins)
        self.controller.set_reference(reference.shifted(start))
        self._log('info', f'tracking a reference of {reference.times.size} points, '
                  f'{start:.3f} s to {start + reference.end_time:.3f} s', 'reference')

    def _apply_setpoint(self, theta: np.ndarray) -> None:
        try:
            self.controller.set_setpoint(theta)
        except ControllerInputError as error:
            self.reject('setpoint', error)

    # --- ticks -------------------------------------------------------------------------------
    def _hold_tick(self, why: str) -> Optional[TickResult]:
        """On-estimate ticks: answer an estimate that is not used with the last command held.

        Nothing before the first accepted estimate (as a normal tick) or in timer mode; with no
        setpoint yet, the idle zero torque of a normal tick.
        """
        if not self.tick_on_estimate or self.x_hat is None:
            return None
        if self.controller.setpoint is None:
            return self._idle('no setpoint yet: zero torque')
        return self._fallback(FallbackMode.HOLD, why)

    def _idle(self, message: str, command: bool = True) -> TickResult:
        return TickResult(ControlMode.IDLE, self._zero.copy() if command else None, message)

    def _fallback(self, fallback: FallbackMode, why: str) -> TickResult:
        """The torque of ``fallback`` (input_guard), and why."""
        u = fallback_torque(fallback, self.last_command, self.controller.u_d)
        u, _ = finite_command(u, self._limits, self._zero.copy())
        if fallback is FallbackMode.HOLD:
            mode, what = ControlMode.HOLD, 'last command held'
        else:
            mode, what = ControlMode.FALLBACK, "setpoint's equilibrium torque only"
        message = f'{why}: {what}'
        self._log('warning', message, 'fallback')
        return TickResult(mode, u, message, None, u)

    def tick(self) -> TickResult:
        """One tick: apply a due setpoint, then the first rule of the module docstring that holds.

        While a reported fall is not believed (:meth:`_fall_note`), the status message says so.
        """
        result = self._rule_tick()
        note = self._fall_note()
        if not note or self.x_hat is None:
            return result
        if not self._fall_note_logged:
            self._fall_note_logged = True
            self._log('warning', note, None)
        return result._replace(message=f'{note}; {result.message}' if result.message else note)

    def _rule_tick(self) -> TickResult:
        due = self.setpoints.pop_due(self.estimate_stamp)
        if due is not None:
            self._apply_setpoint(due)
        if self.x_hat is None:
            return self._idle('no state estimate yet: no command', command=False)
        if self.controller.setpoint is None:
            return self._idle('no setpoint yet: zero torque')
        if self.fall_believed:
            return TickResult(ControlMode.FAULT, self._zero.copy(),
                              'the robot fell (gripper_states): zero torque')
        degraded = False
        if not self.tick_on_estimate:
            now = self._monotonic()
            degraded = self.lateness.tick(now, self._estimate_wall)
            age = now - self._estimate_wall
            fallback = fallback_mode(age, self.settings.estimate_timeout,
                                     self.settings.hold_timeout)
            if fallback is not FallbackMode.ACTIVE:
                return self._fallback(fallback, f'state estimate stale ({age:.3f} s > '
                                      f'{self.settings.estimate_timeout} s)')
        output = self.controller.compute(self.x_hat, self.estimate_stamp)
        u_d = self.controller.u_d
        if degraded:
            # the late loop's law (lateness.py): u = u_d + gamma (u_Hinf - u_d)
            gamma = self.settings.degraded_gain
            commanded = u_d + gamma * (np.asarray(output.u, dtype=float) - u_d)
            mode = ControlMode.DEGRADED
            message = (f'loop late ({self.lateness.counts.last_reason}): degraded mode, '
                       f'feedback x {gamma:g}')
        else:
            self.ticks += 1
            commanded = output.u
            mode = ControlMode.FAULT if output.K is None and not output.riccati_ok \
                else ControlMode.ACTIVE
            message = output.message
        u, finite = finite_command(commanded, self._limits, u_d)
        if not finite:
            self.replaced_commands += 1
            mode = ControlMode.FAULT
            message = (f'controller produced {np.asarray(commanded).tolist()} N*m: replaced by '
                       f'the equilibrium torque {u.tolist()}')
        if message:
            self._log('warning', message, 'degraded' if mode is ControlMode.DEGRADED else 'tick')
        self.last_command = u
        return TickResult(mode, u, message, output, u)
