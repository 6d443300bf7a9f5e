"""Node processes that cannot outlive the runner (``brachiation-run --processes``).

``kill -9`` of the runner gives it no chance to stop its children; without help they are
re-parented to init and keep running (and, in lockstep, wait for a clock that never comes, or
in real time keep commanding a robot). Two measures (issue 22):

- **parent-death signal**: the child runs :func:`main`, which asks Linux for ``SIGKILL`` when its
  parent dies (``prctl(PR_SET_PDEATHSIG, SIGKILL)``), then checks that the parent is still the
  one that started it (it may have died between ``fork`` and the ``prctl``: the child then exits
  at once), and only then runs the node's module as ``__main__``. Done in the child's own
  interpreter, not in a ``preexec_fn`` (unsafe after fork in a process with DDS threads).
- **own process group**: a Ctrl-C in the terminal reaches only the runner, which stops its
  children itself with ``SIGINT`` in order (:meth:`.graph.Loop.stop`), rather than every
  process of the group at once.

The death signal is sent when the *thread* that forked the child exits; the runner starts its
children from the thread that runs the whole graph (its main thread), so that is the process's
life. Elsewhere than Linux the signal is not available and the child runs without it.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os
import runpy
import signal
import subprocess
import sys

__all__ = ['PR_SET_PDEATHSIG', 'die_with_parent', 'main', 'start_child']

PR_SET_PDEATHSIG = 1   # <linux/prctl.h>


def die_with_parent(signal_number: int = signal.SIGKILL) -> bool:
    """Ask the kernel to send ``signal_number`` to this process when its parent dies.

    Returns False where ``prctl`` is unavailable (not Linux) or refuses.
    """
    if not sys.platform.startswith('linux'):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6', use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signal_number), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def start_child(module: str, args: list, **popen_kwargs) -> subprocess.Popen:
    """``python -m module *args`` that is killed when this process dies, in its own group.

    ``popen_kwargs`` go to :class:`subprocess.Popen` (``stdout``, ``env``...).
    """
    command = [sys.executable, '-m', __name__, str(os.getpid()), module, *args]
    return subprocess.Popen(command, process_group=0, **popen_kwargs)


def main(argv: list | None = None) -> None:
    """``python -m brachiation_experiments.child_process PARENT_PID MODULE [ARGS...]``."""
    argv = sys.argv[1:] if argv is None else argv
    parent, module, args = int(argv[0]), argv[1], argv[2:]
    die_with_parent()
    if os.getppid() != parent:   # the parent died before the prctl took effect
        os._exit(1)
    sys.argv = [module, *args]
    runpy.run_module(module, run_name='__main__', alter_sys=True)


if __name__ == '__main__':
    main()
