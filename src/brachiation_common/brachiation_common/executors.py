"""The executor every node executable and the runner spin: rclpy's EventsExecutor by default.

rclpy's SingleThreadedExecutor rebuilds its wait set in Python on every wake-up (every
subscription, timer, service and guard condition of every node, a few hundred microseconds per
wake-up here); the EventsExecutor (``rclpy.experimental``, C++) queues the middleware's events
and dispatches them without a wait set. Measured in docs/performance.md. Both call the same
callbacks in the same order of arrival, so a lockstep run records the same bag with either.
"""
from __future__ import annotations

import sys

import rclpy
from rclpy.executors import Executor, SingleThreadedExecutor

EXECUTOR_KINDS = ('events', 'single')


def make_executor(kind: str = 'events', context: rclpy.Context | None = None) -> Executor:
    """A new executor: ``'events'`` (rclpy's EventsExecutor) or ``'single'`` (the reference).

    Raises
    ------
    ValueError
        ``kind`` is not one of :data:`EXECUTOR_KINDS`.
    """
    if kind == 'events':
        from rclpy.experimental import EventsExecutor

        # It enables faulthandler on sys.stderr, which needs a file descriptor: a captured
        # stderr (pytest's capsys, an IDE console) has none, so lend it the process's own.
        captured = sys.stderr
        try:
            captured.fileno()
        except (AttributeError, OSError, ValueError):  # io.UnsupportedOperation is an OSError
            sys.stderr = sys.__stderr__
        try:
            return EventsExecutor(context=context)
        finally:
            sys.stderr = captured
    if kind == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'executor kind must be one of {EXECUTOR_KINDS}, got {kind!r}')
