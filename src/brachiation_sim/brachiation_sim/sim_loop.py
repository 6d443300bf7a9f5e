r"""The simulator's loop policy, ROS-free: when the plant steps and with which torque.

:class:`SimLoop` owns the decisions between the simulator node's inputs and its publishing; the
node converts messages and calls it, and the offline loop
(:class:`brachiation_experiments.offline_loop.OfflineLoop`) drives the same object. The rules:

- **Lockstep** (``time_mode: lockstep``): every accepted command steps the plant once
  (:meth:`SimLoop.on_command` returns True: publish the new sample). While no command came since
  the last re-send period, :meth:`SimLoop.resend_due` says to re-send the last measurement.
- **Real time**: a wall timer calls :meth:`SimLoop.realtime_tick` every ``step_size``. Until the
  first command (``hold_until_first_command``) the robot is on its stand: the state is held, not
  integrated, but time passes (:attr:`SimLoop.time_origin` advances), so every measurement is new
  to the estimator. A command older than ``command_timeout`` (steady clock) is **stale**: the
  actuators apply the damping-only torque (:meth:`~brachiation_sim.simulator.Simulator.
  hold_stale_torque`) until a fresh command arrives.
- **Locked to the wall clock** (real time): a timer callback advances the plant by the whole
  steps of wall time that passed since the stepping began, :math:`n_k = \lfloor (t_k - t_0) /
  T_s \rfloor + 1` steps in all (the timer's period is a request, not a promise: a late callback
  is caught up, so simulated time keeps pace with the wall and the real-time factor is 1 unless
  the CPU is exhausted). Each step beyond the first of a callback is a **late step**
  (:attr:`SimLoop.late_steps`); a backlog beyond ``catch_up_steps`` is **dropped**
  (:attr:`SimLoop.dropped_steps`: the plant falls behind by that much, and the lock is re-anchored).
  The catch-up steps use the held torque, as the plant's zero-order hold would. One sample is
  published per callback (the estimator predicts over the gap between stamps). The same lock
  advances the stamps while the robot is held on its stand.
- The plant stops at ``end_time``, or when a step would give a non-finite state
  (:attr:`SimLoop.diverged`: no non-finite number is ever published); :meth:`SimLoop.reset`
  restarts a diverged plant.

Where to add a policy: a new *input* rule (e.g. a degraded mode when commands come late) goes in
:meth:`SimLoop.on_command` / :meth:`SimLoop.realtime_tick`; each returns whether the node must
publish a sample, so the node needs no change.

Core module: numpy and the simulator only (no rclpy).
"""
from __future__ import annotations

import time
from typing import Callable, Optional, Sequence

from brachiation_common.node_log import LogFunction, python_log
from brachiation_sim.sim_config import TimeMode
from brachiation_sim.sim_settings import SimNodeSettings
from brachiation_sim.simulator import CommandError, PlantDivergedError, Simulator

__all__ = ['SimLoop']

class SimLoop:
    """The loop policy of the module docstring around one :class:`Simulator`.

    Parameters
    ----------
    sim : Simulator
    settings : SimNodeSettings
    time_origin : float
        Stamp of simulated time 0 [s] (lockstep: 0; real time: the node's clock at start).
    log : LogFunction, optional
    monotonic : callable, optional
        Steady clock [s] of the command ages (default ``time.monotonic``).

    Attributes
    ----------
    running : bool
        Stepping (``autostart``, or after :meth:`start`).
    diverged : str
        Why the plant stopped ('' while it has not diverged).
    stale : bool
        The plant runs on the stale-command fallback (damping-only torque).
    """

    def __init__(self, sim: Simulator, settings: SimNodeSettings, time_origin: float = 0.0,
                 log: Optional[LogFunction] = None,
                 monotonic: Callable[[], float] = time.monotonic) -> None:
        self.sim = sim
        self.config = sim.config
        self.lockstep = self.config.time_mode is TimeMode.LOCKSTEP
        self.time_origin = time_origin
        self._end_time = settings.end_time if settings.end_time > 0 else float('inf')
        self._hold = settings.hold_until_first_command
        self._log = log or python_log
        self._monotonic = monotonic
        self.running = settings.autostart
        self.diverged = ''
        self.stale = True
        self._last_command_wall: Optional[float] = None
        self._awaiting_command = True
        self._catch_up = settings.catch_up_steps
        self._anchor: Optional[float] = None   # [s] steady time of the lock's step 1
        self._anchor_steps = 0                 # steps (or held periods) taken since the anchor
        self.late_steps = 0                    # steps taken to catch up a late callback
        self.dropped_steps = 0                 # steps of backlog dropped (beyond catch_up_steps)

    @property
    def stamp(self) -> float:
        """The stamp of the current sample [s]."""
        return self.time_origin + self.sim.time

    @property
    def commanded(self) -> bool:
        """Whether a command arrived since the start or the last reset."""
        return self._last_command_wall is not None

    def on_command(self, values: Sequence[float]) -> bool:
        """A command [T1, T2] N m: validated, clipped and held. True: the plant stepped (lockstep),
        publish the new sample. A rejected command is logged; the held torque is kept."""
        try:
            self.sim.set_command(values)
        except CommandError as error:
            self.reject_command(error)
            return False
        self._last_command_wall = self._monotonic()
        if not self.running:
            return False
        if self.stale:
            self._log('info', 'receiving effort commands', None)
        self.stale = False
        if self.lockstep:
            self._awaiting_command = False
            return self.step()
        return False

    def reject_command(self, error: Exception) -> None:
        """A command that cannot be used (its values, or bytes that are no command): logged,
        rate-limited; the held torque is kept."""
        self._log('warning', f'rejected effort command: {error}; keeping '
                  f'{self.sim.applied_torque.tolist()}', 'rejected command')

    def step(self) -> bool:
        """Advance one step unless the end time is reached or the plant diverges; True: stepped."""
        if self.sim.time >= self._end_time - 0.5 * self.config.step_size:
            if self.running:
                self._log('info', f'end time {self._end_time} s reached: stopped', None)
            self.running = False
            return False
        try:
            self.sim.step()
        except PlantDivergedError as error:
            self.running = False
            self.diverged = str(error)
            self._log('error', f'{error}: simulation stopped (reset to restart)', None)
            return False
        return True

    def due_steps(self) -> int:
        """Steps the wall clock asks for now (module docstring: the lock), counting late and
        dropped steps; at least 0 (a callback that came early steps nothing)."""
        now = self._monotonic()
        if self._anchor is None:
            self._anchor, self._anchor_steps = now, 0
        # (+1e-6 of a step: a callback due exactly now is not lost to the rounding of now - anchor)
        due = int((now - self._anchor) / self.config.step_size + 1e-6) + 1 - self._anchor_steps
        if due > self._catch_up:
            dropped = due - self._catch_up
            self.dropped_steps += dropped
            self._anchor += dropped * self.config.step_size
            due = self._catch_up
        if due > 1:
            self.late_steps += due - 1
        self._anchor_steps += max(due, 0)
        return max(due, 0)

    def realtime_tick(self) -> bool:
        """One wall-timer callback of real time; True: publish a sample (held or stepped)."""
        if not self.running:
            self._anchor = None   # stepping resumes on a new anchor
            return False
        due = self.due_steps()
        if due == 0:
            return False
        if self._hold and self._last_command_wall is None:
            # On its stand until commanded: the state is held (not integrated) but time passes,
            # so every measurement is new to the estimator (a re-sent stamp would be dropped as a
            # duplicate, and a controller that missed the first estimate would never start).
            self.time_origin += due * self.config.step_size
            return True
        stepped = False
        for _ in range(due):
            if self._last_command_wall is not None and not self.stale and \
                    self._monotonic() - self._last_command_wall > self.config.command_timeout:
                self.stale = True
                self._log('warning', f'effort command stale (> {self.config.command_timeout} '
                          f's): damping-only torque -{self.config.stale_damping} * rates', None)
            if self.stale:
                self.sim.hold_stale_torque()
            if not self.step():
                return stepped
            stepped = True
        return stepped

    def resend_due(self) -> bool:
        """Lockstep, once per re-send period: True when no command came since the last call
        (re-send the last measurement)."""
        due = self._awaiting_command and self.running
        self._awaiting_command = True
        return due

    def reset(self) -> bool:
        """Back to the initial state at t = 0 (restarts a diverged plant); True: publish."""
        self.sim.reset()
        if self.diverged:
            self.diverged = ''
            self.running = True
        self.stale = True
        self._last_command_wall = None
        self._anchor = None
        return self.running

    def start(self) -> bool:
        """Start stepping; True: it was stopped (publish the current sample)."""
        if self.running:
            return False
        self.running = True
        return True
