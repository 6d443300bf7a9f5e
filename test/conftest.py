"""Shared fixtures: isolated DDS traffic, one rclpy Context per test, bounded spinning."""
from __future__ import annotations

import itertools
import os
import time
from pathlib import Path
from typing import Callable

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = REPO_ROOT / 'config'

# Every test gets a DDS domain of its own, so tests (and parallel runs of the suite) never see
# each other's nodes. Domain ids 0..232 are valid for Fast DDS's default port mapping; this
# run starts at an offset derived from its pid and counts up from there.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
_FIRST_DOMAIN, _DOMAIN_COUNT = 10, 200
_domains = itertools.count(os.getpid() * 37)


def next_domain_id() -> int:
    """A ROS_DOMAIN_ID that no other test of this run has used (cycles after 200 tests)."""
    return _FIRST_DOMAIN + next(_domains) % _DOMAIN_COUNT


@pytest.fixture
def domain_id(monkeypatch) -> int:
    """A test-specific ROS_DOMAIN_ID, also exported for subprocesses the test starts."""
    value = next_domain_id()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(value))
    return value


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
