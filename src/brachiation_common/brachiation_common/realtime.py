"""Real-time scheduling of a node process, as ros2_control does it for its loop.

ros2_control's controller manager runs its update loop on ``SCHED_FIFO`` (priority 50), locks
its memory (``mlockall``) and may pin a CPU. An rclpy node's loop is its executor thread plus the
middleware's threads that deliver its messages (Fast DDS receive and event threads): all of them
decide whether a tick starts on time. :func:`apply_realtime` therefore puts **every thread of the
process** on ``SCHED_FIFO`` (what ``chrt -f -a -p`` does; threads created later inherit it from
their creator), locks the process's memory and optionally pins it to one CPU; then it freezes the
objects allocated during start-up out of the garbage collector's reach (:func:`gc.freeze`).

Why it matters here (issue 18, measured on this 2-core machine): with normal scheduling the
README's start (three node processes + a recorder) lost setpoint 1 in 9 of 10 idle starts; with
every process on ``SCHED_FIFO`` 50 it held in every start. Scheduling latency, not CPU, loses the
robot.

What is allowed is decided by the operating system, never assumed: ``SCHED_FIFO`` needs root /
``CAP_SYS_NICE`` or an ``RLIMIT_RTPRIO`` above 0 (then up to that priority: a larger request is
lowered to it and said so); ``mlockall`` of a whole Python process needs ``CAP_IPC_LOCK`` or an
unlimited ``RLIMIT_MEMLOCK`` (with a finite limit, ``MCL_FUTURE`` would make later allocations
fail once it is reached, so it is not attempted). Whatever is refused is listed in
:attr:`RealtimeReport.refused` for the caller to warn about; nothing here raises for a refusal.

Safety: a ``SCHED_FIFO`` thread that never blocks starves every normal process of its CPU up to
the kernel's RT throttling (``/proc/sys/kernel/sched_rt_runtime_us``, 95 % by default). Our
loops block in the executor between callbacks (timers and messages), so they never busy-wait;
a *lockstep* loop, though, runs as fast as its messages go round and would take every core at RT
priority: :func:`wanted_priority` gives 0 for a node in lockstep (``time_mode: lockstep`` or
``tick_mode: on_estimate``). The recorder runs at :data:`RECORDER_PRIORITY`, below the loop's
default, so that observing the robot never delays it.

ROS-free: the standard library (and the declarations) only.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import errno
import gc
import os
import resource
from dataclasses import dataclass

from brachiation_common.parameter_specs import parameter_specs
from brachiation_model.declaration import declared

__all__ = ['RealtimeSettings', 'RealtimeReport', 'apply_realtime', 'max_fifo_priority',
           'memory_lock_allowed', 'wanted_priority', 'combined_settings', 'thread_policies',
           'DEFAULT_PRIORITY', 'RECORDER_PRIORITY', 'PREFIX', 'REALTIME_SPECS']

PREFIX = 'realtime.'             # the parameter group of every node
DEFAULT_PRIORITY = 50            # ros2_control's default SCHED_FIFO priority of its loop
RECORDER_PRIORITY = 40           # brachiation-record: below the loop, above normal processes
_CAP_IPC_LOCK, _CAP_SYS_NICE = 14, 23   # bit numbers in /proc/self/status CapEff
_MCL_CURRENT, _MCL_FUTURE, _MCL_ONFAULT = 1, 2, 4


@dataclass(frozen=True)
class RealtimeSettings:
    """The ``realtime.*`` parameters of every node (and of ``brachiation-stack``)."""

    priority: int = declared(DEFAULT_PRIORITY, description='SCHED_FIFO priority of the node '
                             "process's threads (its executor loop and the middleware's); 0: "
                             'normal scheduling. Applied where the OS allows it (root, '
                             'CAP_SYS_NICE or RLIMIT_RTPRIO > 0), else a warning; never in '
                             'lockstep', low=0, high=98)
    lock_memory: bool = declared(True, description='mlockall(MCL_CURRENT | MCL_FUTURE | '
                                 'MCL_ONFAULT): no page the process has used is ever swapped out '
                                 '(needs CAP_IPC_LOCK or an unlimited RLIMIT_MEMLOCK, else a '
                                 'warning)')
    cpu: int = declared(-1, description='pin the process to this CPU (0-based); -1: no pinning',
                        low=-1, high=1023)


REALTIME_SPECS = parameter_specs(RealtimeSettings, PREFIX)
"""The ``realtime.*`` parameters every loop node declares (added to its ``PARAMETER_SPECS``)."""


@dataclass(frozen=True)
class RealtimeReport:
    """What :func:`apply_realtime` did, and what the OS refused.

    Attributes
    ----------
    priority : int
        ``SCHED_FIFO`` priority now applied to every thread (0: normal scheduling).
    memory_locked : bool
        ``mlockall`` succeeded.
    cpu : int
        CPU the process is pinned to (-1: none).
    gc_frozen : int
        Objects moved to the garbage collector's permanent generation.
    refused : tuple of str
        One sentence per refused (or lowered) request, with the reason and the remedy.
    """

    priority: int
    memory_locked: bool
    cpu: int
    gc_frozen: int
    refused: tuple

    def summary(self) -> str:
        """One line for the log."""
        scheduling = f'SCHED_FIFO {self.priority}' if self.priority else 'normal scheduling'
        memory = 'memory locked' if self.memory_locked else 'memory not locked'
        cpu = f'pinned to CPU {self.cpu}' if self.cpu >= 0 else 'not pinned'
        return f'real time: {scheduling}, {memory}, {cpu}, {self.gc_frozen} objects frozen'


def _effective_capability(bit: int) -> bool:
    try:
        for line in open('/proc/self/status'):
            if line.startswith('CapEff:'):
                return bool(int(line.split()[1], 16) >> bit & 1)
    except OSError:
        pass
    return os.geteuid() == 0


def max_fifo_priority() -> int:
    """The highest ``SCHED_FIFO`` priority this process may set (0: none).

    ``CAP_SYS_NICE`` (root) allows the scheduler's maximum; otherwise the soft ``RLIMIT_RTPRIO``.
    """
    top = os.sched_get_priority_max(os.SCHED_FIFO)
    if _effective_capability(_CAP_SYS_NICE):
        return top
    soft, _ = resource.getrlimit(resource.RLIMIT_RTPRIO)
    return top if soft == resource.RLIM_INFINITY else min(int(soft), top)


def memory_lock_allowed() -> bool:
    """Whether ``mlockall(MCL_CURRENT | MCL_FUTURE)`` can be used without a limit to run into."""
    soft, _ = resource.getrlimit(resource.RLIMIT_MEMLOCK)
    return soft == resource.RLIM_INFINITY or _effective_capability(_CAP_IPC_LOCK)


def wanted_priority(settings: RealtimeSettings, parameters: dict) -> int:
    """The priority a node asks for: ``settings.priority``, or 0 for a node in lockstep.

    ``parameters``: the node's declared values; lockstep is ``time_mode == 'lockstep'`` (the
    simulator) or ``tick_mode == 'on_estimate'`` (the controller).
    """
    lockstep = parameters.get('time_mode') == 'lockstep' or \
        parameters.get('tick_mode') == 'on_estimate'
    return 0 if lockstep else settings.priority


def combined_settings(requests: list[tuple[RealtimeSettings, int]]) -> RealtimeSettings:
    """One process, several nodes (``brachiation-stack``): ``(settings, wanted priority)`` each.

    The process runs at the highest wanted priority, locks its memory if any node asks, and is
    pinned to the first CPU a node names.
    """
    if not requests:
        return RealtimeSettings(priority=0, lock_memory=False)
    cpus = [s.cpu for s, _ in requests if s.cpu >= 0]
    return RealtimeSettings(priority=max(p for _, p in requests),
                            lock_memory=any(s.lock_memory for s, _ in requests),
                            cpu=cpus[0] if cpus else -1)


def _thread_ids() -> list[int]:
    return sorted(int(tid) for tid in os.listdir('/proc/self/task'))


def thread_policies(pid: int | str = 'self') -> dict[int, int]:
    """``{thread id: scheduling policy}`` of every thread of process ``pid`` (``os.SCHED_*``)."""
    policies = {}
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            policies[int(tid)] = os.sched_getscheduler(int(tid))
        except OSError:   # the thread ended meanwhile
            pass
    return policies


def _set_fifo(priority: int) -> None:
    for tid in _thread_ids():
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
        except ProcessLookupError:   # the thread ended meanwhile
            pass


def _mlockall() -> int:
    libc = ctypes.CDLL(ctypes.util.find_library('c'), use_errno=True)
    if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE | _MCL_ONFAULT) == 0:
        return 0
    return ctypes.get_errno()


def apply_realtime(settings: RealtimeSettings, freeze_gc: bool = True) -> RealtimeReport:
    """Apply ``settings`` to the calling process (call it after start-up, before the loop).

    Memory is locked with ``MCL_ONFAULT`` besides ``MCL_CURRENT | MCL_FUTURE`` (ros2_control's
    flags): every page the process has touched, and every page it touches later, stays resident;
    without it ``mlockall`` faults in the whole mapping first (measured: 0.25 s more start-up and
    400 MB more resident memory per node process: libraries, and 8 MiB of stack per middleware
    thread).

    Order: CPU pinning, then ``SCHED_FIFO`` on every thread, then ``mlockall``, then
    ``gc.collect(); gc.freeze()`` (``freeze_gc``): the objects of start-up (modules, nodes,
    messages: hundreds of thousands) are never traversed again by a full collection, whose pause
    otherwise grows with them (measured in docs/performance.md).

    Never raises for a refusal: see :class:`RealtimeReport`.
    """
    refused = []
    cpu = -1
    if settings.cpu >= 0:
        try:
            for tid in _thread_ids():
                os.sched_setaffinity(tid, {settings.cpu})
            cpu = settings.cpu
        except OSError as error:
            refused.append(f'realtime.cpu {settings.cpu}: {error.strerror} (CPUs available: '
                           f'{sorted(os.sched_getaffinity(0))})')
    priority = 0
    if settings.priority > 0:
        allowed = max_fifo_priority()
        wanted = min(settings.priority, allowed)
        remedy = ('run as root, give the executable CAP_SYS_NICE, or raise RLIMIT_RTPRIO '
                  '(ulimit -r 99; "@realtime - rtprio 99" in /etc/security/limits.conf)')
        if allowed <= 0:
            refused.append(f'realtime.priority {settings.priority}: SCHED_FIFO not permitted '
                           f'(RLIMIT_RTPRIO 0, no CAP_SYS_NICE): normal scheduling; {remedy}')
        else:
            if wanted < settings.priority:
                refused.append(f'realtime.priority {settings.priority} lowered to {wanted} '
                               f'(RLIMIT_RTPRIO {allowed})')
            try:
                _set_fifo(wanted)
                priority = wanted
            except PermissionError as error:
                refused.append(f'realtime.priority {settings.priority}: SCHED_FIFO refused '
                               f'({error.strerror}): normal scheduling; {remedy}')
    locked = False
    if settings.lock_memory:
        if not memory_lock_allowed():
            soft, _ = resource.getrlimit(resource.RLIMIT_MEMLOCK)
            refused.append(f'realtime.lock_memory: not locked (RLIMIT_MEMLOCK {soft // 1024} KiB, '
                           'no CAP_IPC_LOCK; a finite limit would make later allocations fail); '
                           'ulimit -l unlimited, or CAP_IPC_LOCK')
        else:
            code = _mlockall()
            locked = code == 0
            if not locked:
                refused.append(f'realtime.lock_memory: mlockall failed '
                               f'({errno.errorcode.get(code, code)})')
    frozen = 0
    if freeze_gc:
        gc.collect()
        gc.freeze()
        frozen = gc.get_freeze_count()
    return RealtimeReport(priority, locked, cpu, frozen, tuple(refused))
