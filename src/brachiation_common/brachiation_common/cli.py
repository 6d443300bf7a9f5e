"""Argument parsers of the command-line tools, all alike: a description and worked examples."""
from __future__ import annotations

import argparse
from typing import Sequence


def command_parser(prog: str, module_doc: str, examples: Sequence[tuple[str, str]],
                   note: str = '') -> argparse.ArgumentParser:
    """An ``ArgumentParser`` for ``prog`` whose ``--help`` ends with examples.

    Parameters
    ----------
    prog : str
        Command name, e.g. ``brachiation-run``.
    module_doc : str
        The command module's docstring; its first paragraph (reST ``code`` marks removed) is the
        description.
    examples : sequence of (command line, comment)
        Shown under ``examples:``, comments aligned.
    note : str
        A last line after the examples (optional).
    """
    width = max(len(command) for command, _ in examples)
    lines = ['examples:'] + [f'  {command:<{width}}  # {comment}' if comment else f'  {command}'
                             for command, comment in examples]
    if note:
        lines.append(note)
    return argparse.ArgumentParser(
        prog=prog, description=module_doc.split('\n\n')[0].replace('``', '').strip(),
        epilog='\n'.join(lines), formatter_class=argparse.RawDescriptionHelpFormatter)


EXIT_INTERRUPTED = 130   # 128 + SIGINT, what a shell reports for a command stopped by Ctrl-C


def interruptible_entry(prog: str, module: str, attribute: str = 'main'):
    """A console-script entry point that imports ``module`` only once it is running.

    The entry points of the long commands (``brachiation-run``, ``-record``, ``-benchmark``)
    import rclpy, numpy and the nodes: about a second in which a SIGINT used to end the process
    with an uncaught ``KeyboardInterrupt`` (Python then dies *from* the signal: exit -2, seen in
    2 of 5 interrupted runs, issue 22). Here the signal is a ``KeyboardInterrupt`` that is
    caught: exit 130 with one line; SIGTERM is made to do the same. The command's own
    ``main(argv)`` (which handles signals in its own way once it runs) is called unchanged.
    """
    def main(argv=None) -> int:
        import importlib
        import signal
        import sys
        import threading

        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, signal.default_int_handler)
        try:
            return getattr(importlib.import_module(module), attribute)(argv)
        except KeyboardInterrupt:
            print(f'{prog}: interrupted', file=sys.stderr)
            return EXIT_INTERRUPTED
    main.__doc__ = f'Entry point of ``{prog}`` (``{module}.{attribute}``, interruptible).'
    return main
