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
