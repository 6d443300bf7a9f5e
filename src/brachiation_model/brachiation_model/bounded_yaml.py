"""YAML files read with bounded size, depth and alias expansion (ROS-free: PyYAML only).

Every YAML file a user hands to the suite (scenarios, ``--params-file``) is read through
:func:`load_bounded_yaml`. ``yaml.safe_load`` alone is safe from code execution, not from size:
an *alias bomb* (``a: &a [x, x, ...]``, ``b: &b [*a, *a, ...]``, ... nine levels of nine) is a
1 kB file whose expanded tree has 9⁹ ≈ 4·10⁸ nodes. PyYAML shares the aliased objects, so
loading it is cheap, but the first consumer that walks the tree (validation, ``json.dumps`` of
the parameters) expands it: ``brachiation-run`` held 2.5 GB and hung (issue 22).

Limits (each a :class:`YamlLimitError` naming the file):

- the file is at most ``max_bytes`` (1 MiB; the largest shipped file is a few kB);
- the tree, *counted with every alias expanded*, has at most ``max_nodes`` nodes (100 000):
  ``w(node) = 1 + Σ w(child)``, an alias weighing what its anchor weighs, computed on the
  composed node graph (shared nodes are weighed once each, so the count itself is cheap);
- nesting at most ``max_depth`` (100) levels; a recursive alias (``&a [*a]``) is refused.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

__all__ = ['MAX_BYTES', 'MAX_DEPTH', 'MAX_NODES', 'YamlFileError', 'YamlLimitError',
           'load_bounded_yaml', 'parse_bounded_yaml']

MAX_BYTES = 1 << 20
MAX_NODES = 100_000
MAX_DEPTH = 100


class YamlFileError(ValueError):
    """A YAML file that cannot be read or parsed; the text names the file and the reason."""


class YamlLimitError(YamlFileError):
    """A YAML file beyond a size, depth or alias-expansion limit (module docstring)."""


def _expanded_size(root: yaml.Node, max_nodes: int, max_depth: int) -> int:
    """Nodes of the tree under ``root`` with every alias expanded (iterative: no recursion)."""
    weight: dict[int, int] = {}
    in_progress: set[int] = set()
    stack = [(root, 0, False)]
    while stack:
        node, depth, children_done = stack.pop()
        key = id(node)
        if depth > max_depth:
            raise YamlLimitError(f'nested deeper than {max_depth} levels')
        if children_done:
            if isinstance(node, yaml.SequenceNode):
                children = node.value
            else:
                children = [part for pair in node.value for part in pair]
            total = 1 + sum(weight[id(child)] for child in children)
            in_progress.discard(key)
            weight[key] = total
            if total > max_nodes:
                raise YamlLimitError(f'more than {max_nodes} values once its aliases are '
                                     'expanded (an alias bomb?)')
            continue
        if key in weight:
            continue
        if key in in_progress:
            raise YamlLimitError('a recursive alias (an anchor used inside itself)')
        if isinstance(node, yaml.ScalarNode):
            weight[key] = 1
            continue
        in_progress.add(key)
        stack.append((node, depth, True))
        children = node.value if isinstance(node, yaml.SequenceNode) else \
            [part for pair in node.value for part in pair]
        for child in children:
            if id(child) in in_progress:
                raise YamlLimitError('a recursive alias (an anchor used inside itself)')
            if id(child) not in weight:
                stack.append((child, depth + 1, False))
    return weight[id(root)]


def parse_bounded_yaml(text: str | bytes, max_nodes: int = MAX_NODES,
                       max_depth: int = MAX_DEPTH) -> Any:
    """``yaml.safe_load(text)`` after checking the composed tree against the limits.

    Raises
    ------
    YamlLimitError
        Beyond ``max_nodes`` (aliases expanded) or ``max_depth``, or a recursive alias.
    yaml.YAMLError
        Not valid YAML (the caller names the file).
    """
    loader = yaml.SafeLoader(text)
    try:
        try:
            node = loader.get_single_node()
        except RecursionError:
            raise YamlLimitError(f'nested deeper than {max_depth} levels') from None
        if node is None:
            return None
        _expanded_size(node, max_nodes, max_depth)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def load_bounded_yaml(path: Path | str, max_bytes: int = MAX_BYTES, **limits) -> Any:
    """Read and parse the YAML file ``path`` within the limits of the module docstring.

    Raises
    ------
    YamlFileError
        Unreadable, not valid YAML (with the line), or beyond a limit; the text starts with
        the path.
    """
    path = Path(path)
    try:
        with path.open('rb') as stream:
            data = stream.read(max_bytes + 1)
    except OSError as error:
        raise YamlFileError(f'{path}: {error.strerror or error}') from None
    if len(data) > max_bytes:
        raise YamlLimitError(f'{path}: larger than {max_bytes} bytes')
    try:
        return parse_bounded_yaml(data, **limits)
    except YamlLimitError as error:
        raise YamlLimitError(f'{path}: {error}') from None
    except yaml.YAMLError as error:
        where = getattr(error, 'problem_mark', None)
        line = f' (line {where.line + 1})' if where is not None else ''
        raise YamlFileError(f'{path}: not valid YAML{line}: '
                            f'{getattr(error, "problem", None) or error}') from None
