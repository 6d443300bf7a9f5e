"""Argument parsers of the command-line tools, all alike: a description and worked examples; and
the rendering of a docstring for a terminal (``--help`` of the commands and the nodes)."""
from __future__ import annotations

import argparse
import re
from typing import Sequence

# :role:`target` and :role:`text <target>`, with an optional leading ``~`` (show the last part).
_ROLE = re.compile(r':(?:py:)?(?P<role>[a-z]+):`(?P<body>[^`]+)`')
_LITERAL = re.compile(r'``(?P<text>[^`]+)``')
_EMPHASIS = re.compile(r'(?<![\w*])\*\*?(?P<text>[^*\s][^*]*?)\*\*?(?![\w*])')
_EXAMPLES_HEADING = re.compile(r'^\s*Examples?\s*::?\s*$')


def _role(match: re.Match) -> str:
    body = match.group('body')
    explicit = re.fullmatch(r'(?P<text>.+?)\s*<(?P<target>[^>]+)>', body)
    if explicit:
        return explicit.group('text')
    if body.startswith('~'):
        body = body[1:].rsplit('.', 1)[-1]
    body = body.lstrip('.')
    if match.group('role') in ('func', 'meth') and not body.endswith(')'):
        body += '()'
    return body


def terminal_text(doc: str, drop_examples: bool = False, width: int | None = 100) -> str:
    """``doc`` (a numpydoc/reST docstring) as plain text for a terminal.

    Removes the reST markup a reader would see raw: roles (``:class:`~pkg.mod.Name``` → ``Name``,
    ``:func:`f``` → ``f()``), inline literals (double back-quotes), ``*emphasis*`` / ``**strong**``
    marks and the ``::`` of literal blocks (``Examples::`` → ``Examples:``); the text is
    dedented and its paragraphs re-filled to ``width`` columns (None: lines kept as they are). ``drop_examples`` removes an ``Examples::`` section (its heading and the indented
    block after it), for a ``--help`` that prints its own examples.
    """
    lines = _dedent(doc).splitlines()
    if drop_examples:
        kept, skipping = [], False
        for line in lines:
            if _EXAMPLES_HEADING.match(line):
                skipping = True
                continue
            if skipping and (not line.strip() or line.startswith((' ', '\t'))):
                continue
            skipping = False
            kept.append(line)
        lines = kept
    text = '\n'.join(lines).strip()
    text = _ROLE.sub(_role, text)
    text = _LITERAL.sub(lambda m: m.group('text'), text)
    text = _EMPHASIS.sub(lambda m: m.group('text'), text)
    literal = re.compile(r'(\S)::$', flags=re.MULTILINE)
    if width is not None:
        text = _reflow(text, [m.start() for m in literal.finditer(text)], width)
    text = literal.sub(r'\1:', text)
    text = re.sub(r'^\s*::$\n?', '', text, flags=re.MULTILINE)
    return re.sub(r'\n{3,}', '\n\n', text)


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _reflow(text: str, literal_starts: Sequence[int], width: int = 100) -> str:
    """Paragraphs re-filled to ``width`` after the markup was removed (shorter, ragged lines),
    keeping each paragraph's first-line and hanging indents; headings (a line above ``---``),
    list items and the literal block after a ``::`` line are kept as they are."""
    import textwrap

    lines = text.split('\n')
    offsets, position = [], 0
    for line in lines:
        offsets.append(position)
        position += len(line) + 1
    literal_lines = {k + 1 for k, start in enumerate(offsets)
                     for s in literal_starts if start <= s < start + len(lines[k]) + 1}
    out, paragraph, in_literal, literal_indent = [], [], False, 0

    def flush() -> None:
        if paragraph:
            first = ' ' * _indent(paragraph[0])
            rest = ' ' * (_indent(paragraph[1]) if len(paragraph) > 1 else _indent(paragraph[0]))
            out.append(textwrap.fill(' '.join(line.strip() for line in paragraph), width,
                                     initial_indent=first, subsequent_indent=rest,
                                     break_on_hyphens=False, break_long_words=False))
            paragraph.clear()

    for k, line in enumerate(lines):
        if k in literal_lines:
            flush()
            in_literal, literal_indent = True, _indent(lines[k - 1])
        if in_literal and (not line.strip() or _indent(line) > literal_indent):
            out.append(line)
            continue
        in_literal = False
        following = lines[k + 1] if k + 1 < len(lines) else ''
        if not line.strip() or re.fullmatch(r'\s*[-=~]{3,}\s*', following) or \
                re.fullmatch(r'\s*[-=~]{3,}\s*', line):
            flush()
            out.append(line)
            continue
        starts_item = re.match(r'\s*([-*] |\d+\. )', line) is not None
        if paragraph and (starts_item or _indent(line) < _indent(paragraph[-1])
                          and len(paragraph) > 1 or _indent(line) < _indent(paragraph[0])):
            flush()
        paragraph.append(line)
        if line.rstrip().endswith('::'):
            flush()
    flush()
    return '\n'.join(out)


def _dedent(doc: str) -> str:
    """A docstring dedented as :func:`inspect.cleandoc` does (first line kept as it is)."""
    import inspect

    return inspect.cleandoc(doc or '')


def command_parser(prog: str, module_doc: str, examples: Sequence[tuple[str, str]],
                   note: str = '') -> argparse.ArgumentParser:
    """An ``ArgumentParser`` for ``prog`` whose ``--help`` ends with examples.

    Parameters
    ----------
    prog : str
        Command name, e.g. ``brachiation-run``.
    module_doc : str
        The command module's docstring; its first paragraph, rendered by :func:`terminal_text`, is
        the description.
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
        prog=prog, description=terminal_text(_dedent(module_doc).split('\n\n')[0]),
        epilog='\n'.join(lines), formatter_class=argparse.RawDescriptionHelpFormatter)


EXIT_INTERRUPTED = 130   # 128 + SIGINT, what a shell reports for a command stopped by Ctrl-C


_SIGNALLED: list = []   # SIGINT/SIGTERM received since an interruptible entry started


def interrupted() -> bool:
    """True once a SIGINT or SIGTERM reached this process's :func:`interruptible_entry`.

    A command's own stop handling (``StopRequest``, ``run_nodes``) starts from this, so a
    signal that came before it took over (and that a library swallowed) still stops it.
    """
    return bool(_SIGNALLED)



def _flag_and_raise(signum, _frame) -> None:
    _SIGNALLED.append(signum)
    raise KeyboardInterrupt


def interruptible_entry(prog: str, module: str, attribute: str = 'main'):
    """A console-script entry point that imports ``module`` only once it is running.

    The entry points of the long commands (``brachiation-run``, ``-record``, ``-benchmark``)
    and of the nodes import rclpy, numpy and the compiled kernels: seconds on a loaded machine.
    A SIGINT raised there as a ``KeyboardInterrupt`` used to end the process *from* the signal
    (exit -2, seen in 2 of 5 interrupted runs, issue 22), or was swallowed by library code
    (a bare ``except``), so the command then ran to its end (a lockstep run, exit 0 after 27 s)
    or never stopped (a node). Here a SIGINT or SIGTERM during the import ends the process at
    once, exit 130 with one line, raising nothing into the importing code: nothing exists yet
    that needs a clean-up (no node, no bag, no child; imports write no file but atomically),
    and a machine at load 40 made a mere flag wait 20 s for the import to end. After it,
    until the command installs its own handling, a signal raises ``KeyboardInterrupt`` (and
    sets the flag, which the command's handling starts from): exit 130 too. The command's own
    ``main(argv)`` is called unchanged.
    """
    def main(argv=None) -> int:
        import importlib
        import os
        import signal
        import sys
        import threading

        def exit_now(_signum, _frame):
            os.write(2, f'{prog}: interrupted\n'.encode())
            os._exit(EXIT_INTERRUPTED)

        in_main = threading.current_thread() is threading.main_thread()
        if in_main:
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, exit_now)
        try:
            command = getattr(importlib.import_module(module), attribute)
            if interrupted():
                raise KeyboardInterrupt
            if in_main:
                for sig in (signal.SIGINT, signal.SIGTERM):
                    signal.signal(sig, _flag_and_raise)
            return command(argv)
        except KeyboardInterrupt:
            print(f'{prog}: interrupted', file=sys.stderr)
            return EXIT_INTERRUPTED
    main.__doc__ = f'Entry point of ``{prog}`` (``{module}.{attribute}``, interruptible).'
    main.interruptible_target = f'{module}:{attribute}'   # what test_reliability_signals checks
    return main
