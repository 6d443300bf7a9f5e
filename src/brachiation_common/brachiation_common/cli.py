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


def terminal_text(doc: str, drop_examples: bool = False) -> str:
    """``doc`` (a numpydoc/reST docstring) as plain text for a terminal.

    Removes the reST markup a reader would see raw: roles (``:class:`~pkg.mod.Name``` → ``Name``,
    ``:func:`f``` → ``f()``), inline literals (double back-quotes), ``*emphasis*`` / ``**strong**``
    marks and the ``::`` of literal blocks (``Examples::`` → ``Examples:``); the text is
    dedented. ``drop_examples`` removes an ``Examples::`` section (its heading and the indented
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
    text = re.sub(r'(\S)::$', r'\1:', text, flags=re.MULTILINE)
    text = re.sub(r'^\s*::$\n?', '', text, flags=re.MULTILINE)
    return re.sub(r'\n{3,}', '\n\n', text)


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
