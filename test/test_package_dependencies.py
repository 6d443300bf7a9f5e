"""Every import of every package is declared in its package.xml (what rosdep users rely on).

The check reads the package's modules with ``ast`` (imports inside functions too), maps each
imported top-level module to its rosdep key and compares with the ``*depend`` entries; undeclared
imports and declared-but-unused dependencies both fail, so the files stay exact.
"""
import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / 'src'
PYTHON_PACKAGES = sorted(p.name for p in SRC.iterdir()
                         if (p / 'setup.py').is_file() and (p / 'package.xml').is_file())

# Imported module -> rosdep key (ROS packages are their own key).
ROSDEP_KEYS = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib', 'rosbags': 'python3-rosbags-pip', 'PIL': 'python3-pil',
    'tqdm': 'python3-tqdm', 'dask': 'python3-dask', 'distributed': 'python3-distributed',
    'mcap_ros2': 'python3-mcap-ros2-support-pip', 'urdf_parser_py': 'python3-urdf-parser-py',
    'imageio_ffmpeg': 'python3-imageio-ffmpeg-pip', 'mujoco': 'python3-mujoco-pip',
    'mcap': 'python3-mcap-pip', 'numba': 'python3-numba', 'casadi': 'python3-casadi-pip',
}
# Provided by every ament_python package's own runtime (no key of its own).
IMPLICIT = {'setuptools', 'ament_index_python'}
# Used without an import statement: message classes loaded by name, .msg files read from the
# package's share directory (bagio, recorder).
RUNTIME_ONLY = {'brachiation_experiments': {'brachiation_msgs'}}


def _imports(package: Path) -> set:
    found = set()
    for path in (package / package.name).rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split('.')[0])
    stdlib = set(sys.stdlib_module_names)
    return {name for name in found if name not in stdlib and name != package.name} - IMPLICIT


def _declared(package: Path) -> set:
    root = ET.parse(package / 'package.xml').getroot()
    tags = ('depend', 'exec_depend', 'build_depend')
    return {element.text.strip() for tag in tags for element in root.iter(tag)}


@pytest.mark.parametrize('name', PYTHON_PACKAGES)
def test_package_xml_declares_exactly_what_the_code_imports(name):
    package = SRC / name
    needed = {ROSDEP_KEYS.get(module, module) for module in _imports(package)}
    needed |= RUNTIME_ONLY.get(name, set())
    declared = _declared(package)
    assert not needed - declared, f'{name}/package.xml lacks {sorted(needed - declared)}'
    assert not declared - needed, f'{name}/package.xml declares unused {sorted(declared - needed)}'
