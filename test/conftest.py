"""Shared fixtures: isolated DDS traffic, one rclpy Context per test, bounded spinning, the test's
own peer node, and the round-off bound for comparing two algorithms."""
from __future__ import annotations

import fcntl
import os
import random
import signal
import subprocess
import time
from pathlib import Path
from typing import Callable

# One BLAS thread, as `make test` sets it (Makefile), also for a plain `pytest` run and the
# processes tests start: threaded OpenBLAS made the collocation planner 10x slower on this loaded
# 2-core machine (3.5 s -> 40 s per swing plan), past the suite's timeout. Set before numpy loads.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import numpy as np  # noqa: E402 (after the BLAS setting)
import pytest  # noqa: E402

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

EPS = float(np.finfo(float).eps)   # 2.2e-16, double-precision unit round-off (x 2)


def roundoff_bound(condition: float, n: int = 6) -> float:
    r"""Relative difference allowed between two *different* algorithms for the same problem.

    A backward-stable algorithm returns the exact answer of a problem perturbed by
    :math:`O(n \varepsilon)`, so its relative forward error is at most about
    :math:`n \varepsilon \kappa` for a problem of condition number :math:`\kappa` (Higham,
    *Accuracy and Stability of Numerical Algorithms*, 2002, ch. 1.6, 7, 10); two of them differ by
    at most twice that. The bound is ``10 n eps kappa`` (a factor 5 over the two errors), which
    holds whatever the BLAS kernel's summation order or use of FMA: on this AMD EPYC the four
    OpenBLAS kernels (``OPENBLAS_CORETYPE`` = Haswell, Sandybridge, Nehalem, Prescott) stay
    100-4000x below it in the tests that use it, where the former fixed 1e-12 failed.

    Tests comparing one algorithm with itself (the offline loop with the DDS loop, a node with
    its core) do not use this: they are equal to 1e-12 or bit for bit.

    Parameters
    ----------
    condition : float
        Condition number of the problem (or of the worse-conditioned of the two algorithms'
        intermediate systems, e.g. the matrix one of them inverts), >= 1.
    n : int
        Problem size (the number of terms in the inner products).
    """
    return 10.0 * n * EPS * max(float(condition), 1.0)


def hinf_update_condition(P, R, C=None, W=None, theta=0.0) -> float:
    """Condition number of the update's systems: the filter's ``N = L^T M L`` (``P = L L^T``)
    and the printed form's ``I - theta W P + C^T R^-1 C P``; the larger one.

    ``N = I + (CL)^T R^-1 (CL) - theta L^T W L`` has eigenvalues up to ``|P| / lambda_min(R)``
    (1e4..1e6 in these tests), so comparing the congruence form with an explicit-inverse or
    textbook form at a fixed 1e-12 asks for less than the round-off of either (it failed by
    3.5e-12 on one OpenBLAS kernel); :func:`roundoff_bound` of this is the honest tolerance.
    ``C`` defaults to the measured angles (rows 0, 2, 4 of I_6), ``W`` to zero.
    """
    C = np.eye(6)[[0, 2, 4]] if C is None else np.asarray(C, dtype=float)
    W = np.zeros_like(P) if W is None else np.asarray(W, dtype=float)
    R = np.atleast_2d(np.asarray(R, dtype=float))
    L = np.linalg.cholesky(P)
    CL = C @ L
    N = np.eye(P.shape[0]) + CL.T @ np.linalg.solve(R, CL) - theta * L.T @ W @ L
    M = np.eye(P.shape[0]) - theta * W @ P + C.T @ np.linalg.solve(R, C) @ P
    return max(np.linalg.cond(N), np.linalg.cond(M))


def pytest_collection_modifyitems(config, items):
    """Run the tests marked ``slow`` first, the rest in their usual order.

    Under pytest-xdist (``make test``) the long DDS, build and closed-loop tests then start at
    once and overlap with the many short ones, instead of one of them ending the run alone.
    """
    items.sort(key=lambda item: item.get_closest_marker('slow') is None)   # a stable sort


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


def stop_with_sigint(process: subprocess.Popen, timeout: float = 20.0) -> int:
    """Stop ``process`` as Ctrl-C does and return its exit code; killed (and the timeout
    re-raised) if it has not exited ``timeout`` s later."""
    process.send_signal(signal.SIGINT)
    try:
        return process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        raise


class Peer:
    """The test's own node: it publishes to the nodes under test and records what they publish.

    Topic names come from :mod:`brachiation_common.topics`. Publishers default to the loop's
    publisher QoS and recordings to the loop's subscription QoS (reliable, volatile); pass
    ``SETPOINT_QOS`` / ``LATCHED_QOS`` for the transient-local topics.

    Attributes
    ----------
    node : rclpy.node.Node
        Added to ``executor``; destroyed with the other nodes by the ``executor`` fixture.
    received : dict
        ``{topic: [messages in arrival order]}`` of every :meth:`record`.
    """

    def __init__(self, executor, context, name: str = 'test_peer'):
        import rclpy

        self.node = rclpy.create_node(name, context=context)
        executor.add_node(self.node)
        self.executor = executor
        self.received: dict[str, list] = {}

    def publisher(self, msg_type, topic: str, qos=None):
        """A publisher of ``msg_type`` on ``topic`` (default QoS: ``LOOP_PUBLISHER_QOS``)."""
        from brachiation_common.qos import LOOP_PUBLISHER_QOS

        return self.node.create_publisher(msg_type, topic,
                                          LOOP_PUBLISHER_QOS if qos is None else qos)

    def record(self, msg_type, topic: str, qos=None) -> list:
        """Subscribe to ``topic``; return the list its messages are appended to (also
        ``received[topic]``). Default QoS: ``LOOP_QOS``."""
        from brachiation_common.qos import LOOP_QOS

        messages = self.received.setdefault(topic, [])
        self.node.create_subscription(msg_type, topic, messages.append,
                                      LOOP_QOS if qos is None else qos)
        return messages

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        """:func:`spin_until` on the peer's executor."""
        return spin_until(self.executor, predicate, timeout)

    def wait_for_subscribers(self, *publishers, timeout: float = 10.0) -> bool:
        """Spin until each of ``publishers`` is matched by at least one subscription."""
        return self.spin_until(lambda: all(p.get_subscription_count() > 0 for p in publishers),
                               timeout)

    def send(self, publisher, msg, processed: list) -> None:
        """Publish ``msg`` and spin until ``processed`` (a callback count of the node under
        test) has grown, i.e. the node has handled it."""
        count = len(processed)
        publisher.publish(msg)
        assert self.spin_until(lambda: len(processed) > count), \
            f'the node did not process {msg!r}'
