#!/usr/bin/env python3
"""Write config/<node>.yaml from the nodes' declared parameter specs (defaults + descriptions).

Run after changing a node's defaults: ``.venv/bin/python scripts/gen_node_configs.py``. The tests
check that each YAML file equals the declared defaults, so the files never drift from the code.
"""
from __future__ import annotations

import importlib
import json
from pathlib import Path

NODES = {
    'sim_node': ('brachiation_sim.sim_node', 'brachiation_sim'),
    'estimator_node': ('brachiation_estimator.estimator_node', 'brachiation_estimator'),
    'controller_node': ('brachiation_control.controller_node', 'brachiation_control'),
}
CONFIG_DIR = Path(__file__).resolve().parents[1] / 'config'


def _yaml_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, float):
        text = repr(value)
        mantissa, _, exponent = text.partition('e')
        # YAML 1.1 (PyYAML) reads 1e-08 as a string: always write a decimal point.
        return f'{mantissa}.0e{exponent}' if exponent and '.' not in mantissa else text
    if isinstance(value, list):
        return '[' + ', '.join(_yaml_value(v) for v in value) + ']'
    return str(value)


def render(node_name: str, specs) -> str:
    """YAML text: ``node_name: ros__parameters:`` with groups nested, each line commented."""
    module, package = NODES[node_name]
    lines = [f'# Parameters of {node_name} ({package}), generated from its declared defaults by',
             '# scripts/gen_node_configs.py. Usage:',
             f'#   {node_name} --ros-args --params-file config/{node_name.split("_")[0]}.yaml',
             '# Edit a copy to change values; bad values stop the node with a message naming them.',
             f'{node_name}:', '  ros__parameters:']
    open_groups: list[str] = []
    for spec in specs:
        *groups, leaf = spec.name.split('.')
        common = 0
        while common < min(len(groups), len(open_groups)) and groups[common] == open_groups[common]:
            common += 1
        open_groups = open_groups[:common]
        for group in groups[common:]:
            lines.append('    ' + '  ' * len(open_groups) + f'{group}:')
            open_groups.append(group)
        indent = '    ' + '  ' * len(groups)
        lines.append(f'{indent}{leaf}: {_yaml_value(spec.default)}  # {spec.description}')
    return '\n'.join(lines) + '\n'


def main() -> None:
    for node_name, (module, _) in NODES.items():
        specs = importlib.import_module(module).PARAMETER_SPECS
        path = CONFIG_DIR / f'{node_name.split("_")[0]}.yaml'
        path.write_text(render(node_name, specs))
        print(f'wrote {path}')


if __name__ == '__main__':
    main()
