"""Shipped robot descriptions (``config/robots/*.yaml``) as :class:`PlanarTree` models.

A description names a URDF (``urdf:``, relative to the YAML file) or a serial chain of uniform
rods (``chain:``), plus what a URDF does not carry: gravity, the actuated joints, damping and
torque-limit overrides, extra sites (e.g. a gripper at a link tip), the grippers and bars, the bar
spacing and the robot's published figures. Each YAML states the source of every number.
``load_robot('ricmonk')`` reads the shipped file; a path to a ``.yaml`` or a ``.urdf`` works too.
PyYAML is imported only here (the model's dynamics need only numpy).
"""
from __future__ import annotations

import dataclasses
import functools
from pathlib import Path
from typing import Optional, Union

from .errors import ModelParameterError
from .planar_builders import serial_chain
from .planar_tree import PlanarTree
from .planar_urdf import load_urdf

__all__ = ['RobotDescription', 'ROBOTS_DIR', 'cached_robot', 'load_robot', 'robot_description_text',
           'shipped_robots']

ROBOTS_DIR = Path(__file__).resolve().parents[3] / 'config' / 'robots'
"""``config/robots`` of the source tree (the editable install's checkout)."""
_KEYS = {'name', 'urdf', 'chain', 'gravity', 'actuated', 'effort_limits', 'damping', 'sites',
         'grippers', 'bars', 'bar_spacing', 'published', 'controller', 'estimator', 'rest'}


@dataclasses.dataclass(frozen=True)
class RobotDescription:
    """A robot: its model plus the facts a controller or planner needs beside it.

    Attributes
    ----------
    name : str
    tree : PlanarTree
    grippers : dict
        ``{'grasping': site, 'free': site}`` (site names of ``tree``).
    bars : tuple of str
        Sites of the ladder's bars fixed to the base (may be empty).
    bar_spacing : float or None
        [m].
    published : dict
        The robot's published figures (swing durations [s], energy [J], cost of transport).
    source : Path
        The YAML (or URDF) it was read from.
    tuning : dict
        ``{'controller': {...}, 'estimator': {...}}``: the robot's defaults for the controller's
        and the filter's settings (the YAML's ``controller:`` / ``estimator:`` sections; each
        replaces a setting left at the paper's default).
    urdf : Path or None
        The URDF the model was read from (None for a ``chain:`` description).
    rest : tuple of float
        A guess of the hanging rest pose [rad] (the YAML's ``rest:``, default all 0: a URDF robot
        hangs straight down at its zero pose); :meth:`rest_angles` refines it.
    """

    name: str
    tree: PlanarTree
    grippers: dict
    bars: tuple
    bar_spacing: Optional[float]
    published: dict
    source: Path
    tuning: dict = dataclasses.field(default_factory=dict)
    rest: tuple = ()
    urdf: Optional[Path] = None

    def rest_angles(self):
        """The passive equilibrium nearest :attr:`rest` with the actuated joints as there [rad]:
        the robot hanging at rest (the default setpoint and initial estimate of the nodes)."""
        import numpy as np
        guess = np.array(self.rest, dtype=float) if self.rest else np.zeros(self.tree.n)
        return self.tree.passive_equilibrium(guess)


def shipped_robots() -> tuple:
    """Names of the descriptions in :data:`ROBOTS_DIR`."""
    return tuple(sorted(p.stem for p in ROBOTS_DIR.glob('*.yaml')))


def load_robot(robot: Union[str, Path]) -> RobotDescription:
    """The robot named ``robot`` (a shipped name, a ``.yaml`` description or a ``.urdf``).

    Raises
    ------
    ModelParameterError
        If the name is unknown, the file unreadable, or a key unknown or malformed.
    """
    path = Path(robot)
    if path.suffix == '.urdf':
        tree = load_urdf(path)
        return RobotDescription(tree.name, tree, {}, (), None, {}, path, urdf=path)
    if path.suffix != '.yaml':
        path = ROBOTS_DIR / f'{robot}.yaml'
        if not path.is_file():
            raise ModelParameterError(
                f'unknown robot {robot!r}; shipped: {", ".join(shipped_robots())} '
                '(or give a path to a .yaml description or a .urdf)')
    from brachiation_model.bounded_yaml import YamlFileError, load_bounded_yaml

    try:
        spec = load_bounded_yaml(path)   # bounded size, depth and alias expansion
    except YamlFileError as error:
        raise ModelParameterError(f'cannot read robot description {error}') from None
    if not isinstance(spec, dict):
        raise ModelParameterError(f'{path.name}: expected a mapping of robot keys, got '
                                  f'{type(spec).__name__}')
    unknown = set(spec) - _KEYS
    if unknown:
        raise ModelParameterError(f'{path.name}: unknown key(s) {sorted(unknown)}')
    gravity = float(spec.get('gravity', 9.81))
    if ('urdf' in spec) == ('chain' in spec):
        raise ModelParameterError(f'{path.name}: give exactly one of urdf: or chain:')
    if 'urdf' in spec:
        tree = load_urdf(path.parent / spec['urdf'], gravity=gravity,
                         actuated=spec.get('actuated'), damping=spec.get('damping'),
                         effort_limits=spec.get('effort_limits'))
    else:
        chain = dict(spec['chain'])
        tree = serial_chain(chain.pop('lengths'), chain.pop('masses'), chain.pop('damping'),
                            chain.pop('actuated'), chain.pop('effort_limits', None),
                            gravity=gravity, inertias=chain.pop('inertias', None),
                            name=spec.get('name', path.stem))
        if chain:
            raise ModelParameterError(f'{path.name}: unknown chain key(s) {sorted(chain)}')
    for site, where in (spec.get('sites') or {}).items():
        body, origin = tree.sites[where['link']]
        dx, dy = where['offset']
        tree.sites[site] = (body, (origin[0] + float(dx), origin[1] + float(dy)))
    grippers = dict(spec.get('grippers') or {})
    bars = tuple(spec.get('bars') or ())
    for site in list(grippers.values()) + list(bars):
        if site not in tree.sites:
            raise ModelParameterError(f'{path.name}: no site {site!r} in the model')
    spacing = spec.get('bar_spacing')
    return RobotDescription(spec.get('name', path.stem), tree, grippers, bars,
                            None if spacing is None else float(spacing),
                            dict(spec.get('published') or {}), path,
                            {key: dict(spec.get(key) or {}) for key in ('controller', 'estimator')},
                            tuple(float(v) for v in spec.get('rest') or ()),
                            path.parent / spec['urdf'] if 'urdf' in spec else None)


@functools.lru_cache(maxsize=32)
def cached_robot(robot: str) -> RobotDescription:
    """:func:`load_robot`, read and compiled once per name in a process (the model is immutable
    in use: :class:`~brachiation_model.RobotParams` of every node refers to it by name)."""
    return load_robot(robot)


def robot_description_text(params) -> str:
    """The URDF text of ``params.robot`` (for ``robot_description``); '' for a ``chain:`` robot."""
    urdf = cached_robot(params.robot).urdf
    return '' if urdf is None else urdf.read_text(encoding='utf-8')
