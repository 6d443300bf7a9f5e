"""Shared fixtures: isolated DDS traffic, one rclpy Context per test, bounded spinning."""
from __future__ import annotations

import fcntl
import os
import random
import time
from pathlib import Path
from typing import Callable

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = REPO_ROOT / 'config'

# Every test gets a DDS domain of its own, so tests (and parallel runs of the suite, from any
# checkout on this machine) never see each other's nodes. Domain ids 0..232 are valid for Fast
# DDS's default port mapping; the tests use 10..209 (the Makefile's demo uses 230). A domain is
# taken by an exclusive, non-blocking flock on a file per id, held until the test ends, so two
# concurrent test processes can never hold the same id (the kernel releases the lock if a run dies).
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
_FIRST_DOMAIN, _DOMAIN_COUNT = 10, 200
_LOCK_DIR = Path(os.environ.get('BRACHIATION_DOMAIN_LOCK_DIR', '/tmp/brachiation-ros-domains'))


class DomainsExhaustedError(RuntimeError):
    """Every test domain is held by a running test on this machine."""


def acquire_domain_id(timeout: float = 60.0) -> tuple[int, int]:
    """Take a free ROS_DOMAIN_ID in 10..209 and return ``(domain_id, lock_fd)``.

    Release it with :func:`release_domain_id`. Waits (bounded) when all 200 are in use.
    """
    _LOCK_DIR.mkdir(parents=True, exist_ok=True)
    deadline = time.monotonic() + timeout
    start = random.randrange(_DOMAIN_COUNT)
    while True:
        for k in range(_DOMAIN_COUNT):
            domain = _FIRST_DOMAIN + (start + k) % _DOMAIN_COUNT
            fd = os.open(_LOCK_DIR / f'{domain}.lock', os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                continue
            return domain, fd
        if time.monotonic() > deadline:
            raise DomainsExhaustedError(f'all {_DOMAIN_COUNT} test domains are in use')
        time.sleep(0.1)


def release_domain_id(fd: int) -> None:
    """Give back a domain taken by :func:`acquire_domain_id`."""
    fcntl.flock(fd, fcntl.LOCK_UN)
    os.close(fd)


@pytest.fixture
def domain_id(monkeypatch) -> int:
    """A test-specific ROS_DOMAIN_ID, also exported for subprocesses the test starts."""
    value, fd = acquire_domain_id()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(value))
    yield value
    release_domain_id(fd)


@pytest.fixture
def ros_context(domain_id):
    """An initialised rclpy ``Context`` on the test's own domain, shut down afterwards."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    yield context
    context.try_shutdown()


@pytest.fixture
def executor(ros_context):
    """A ``SingleThreadedExecutor`` bound to the test's context; nodes added to it are destroyed."""
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=ros_context)
    yield executor
    for node in list(executor.get_nodes()):
        executor.remove_node(node)
        node.destroy_node()
    executor.shutdown()


def spin_until(executor, predicate: Callable[[], bool], timeout: float = 10.0,
               step: float = 0.01) -> bool:
    """Spin ``executor`` with bounded ``spin_once`` calls until ``predicate()`` or ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=step)
    return True
