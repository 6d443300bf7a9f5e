"""One declaration per setting: description, unit, range and default live on the dataclass field.

Every configuration object of the suite (:class:`~brachiation_model.RobotParams`, the simulator's,
the filter's and the controller's configs, and each node's own settings) is a frozen dataclass
whose fields are created with :func:`declared`. Everything else is derived from that one place:

- the ROS parameters of the nodes (``ParameterSpec`` s with descriptors and ranges,
  :mod:`brachiation_common.parameters`), and the mapping from parameter values back to the config;
- the generated ``config/<node>.yaml`` and ``docs/parameters.md``;
- the type coercion of :func:`coerce_declared` (from the field's annotation: ``bool``, ``int``,
  ``float``, ``Tuple[float, ...]``, an ``enum``, a nested config) and the generic checks of
  :func:`check_declared` (finite, range, choices, length), so the range written in the
  declaration is the range the core enforces; :func:`validate_declared` runs both, and is the
  one place a config's ``__post_init__`` validates its declared fields;
- the one unknown-key check, :func:`check_known_keys`, of every mapping turned into a config.

"No limit" has one spelling in the whole suite: ``0`` (e.g. ``max_angle_error: 0``,
``end_time: 0``), documented in the field's description.

ROS-free: the standard library only.
"""
from __future__ import annotations

import dataclasses
import enum
import functools
import math
import numbers
import typing
from typing import Any, Callable, Iterable, Iterator, Optional, Sequence

__all__ = ['Declaration', 'GivenValues', 'given_field', 'is_given', 'declared', 'declared_as', 'declaration_of', 'declared_fields', 'check_declared',
           'coerce_declared', 'validate_declared', 'check_field', 'check_known_keys',
           'ros_default', 'parameter_fields', 'group_prefix', 'parameter_defaults',
           'config_from_values', 'config_from_mapping',
           'checked_replace']

_KEY = 'brachiation_declaration'


@dataclasses.dataclass(frozen=True)
class Declaration:
    """What a user needs to know about one setting.

    Attributes
    ----------
    description : str
        One line, shown by ``ros2 param describe`` and in ``docs/parameters.md``.
    unit : str
        SI unit (``'rad'``, ``'N*m'``, ``'-'`` for dimensionless).
    low, high : float, optional
        Inclusive range of a scalar, or of every entry of a vector.
    choices : tuple of str, optional
        Allowed values of a string / enum setting.
    length : int, optional
        Number of entries of a vector setting; ``0``: a vector whose length the config checks
        itself (e.g. one entry per actuator of the robot at hand).
    exclusive_low : bool
        ``low`` itself is not allowed (``> low`` instead of ``>= low``).
    parameter : bool
        False for settings that are not exposed as ROS parameters (set only from code).
    ros_name : str, optional
        Parameter name when it differs from the field name (e.g. a nested group ``model``).
    ros_none : Any
        ROS value that stands for a ``None`` default (ROS parameters have no null).
    """

    description: str
    unit: str = '-'
    low: Optional[float] = None
    high: Optional[float] = None
    choices: Optional[tuple] = None
    length: Optional[int] = None
    exclusive_low: bool = False
    parameter: bool = True
    ros_name: Optional[str] = None
    ros_none: Any = None


def declared(default: Any = dataclasses.MISSING, *, description: str, unit: str = '-',
             default_factory: Any = dataclasses.MISSING, low: Optional[float] = None,
             high: Optional[float] = None, choices: Optional[Sequence[str]] = None,
             length: Optional[int] = None, exclusive_low: bool = False, parameter: bool = True,
             ros_name: Optional[str] = None, ros_none: Any = None) -> Any:
    """A dataclass field carrying its :class:`Declaration` in ``field.metadata``."""
    meta = {_KEY: Declaration(description, unit, low, high,
                              None if choices is None else tuple(choices), length,
                              exclusive_low, parameter, ros_name, ros_none)}
    return dataclasses.field(default=default, default_factory=default_factory, metadata=meta)


def declared_as(cls, name: str) -> Any:
    """A field declared exactly as the field ``name`` of the dataclass ``cls`` (default,
    description, unit, range): for a setting a second config exposes under the same name, so it
    is still declared once (e.g. the controller node's estimate limits, on ``EstimateLimits``)."""
    field = next(f for f in dataclasses.fields(cls) if f.name == name)
    return dataclasses.field(default=field.default, default_factory=field.default_factory,
                             metadata=field.metadata)


def declaration_of(field: dataclasses.Field) -> Optional[Declaration]:
    """The field's declaration, or None for an undeclared field."""
    return field.metadata.get(_KEY)


def declared_fields(cls_or_obj) -> Iterator[tuple[dataclasses.Field, Declaration]]:
    """``(field, declaration)`` of every declared field, in declaration order."""
    for field in dataclasses.fields(cls_or_obj):
        decl = declaration_of(field)
        if decl is not None:
            yield field, decl


def _default(field: dataclasses.Field) -> Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    raise TypeError(f'field {field.name} has no default')


def ros_default(field: dataclasses.Field, decl: Declaration) -> Any:
    """The field's default as a ROS parameter value (bool, int, float, str or list)."""
    value = _default(field)
    if value is None:
        return decl.ros_none
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, (tuple, list)):
        return [v.item() if hasattr(v, 'item') else v for v in value]
    if hasattr(value, 'tolist'):       # numpy arrays (kept out of the imports: stdlib only)
        return value.tolist()
    return value


def _check_scalar(name: str, value: Any, decl: Declaration, fail: Callable) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise fail(name, f'must be a real number, got {value!r}')
    if math.isnan(value) or (math.isinf(value) and decl.high != math.inf):
        raise fail(name, f'must be finite, got {value!r}')
    if decl.low is not None:
        if value < decl.low or (decl.exclusive_low and value == decl.low):
            sign = '>' if decl.exclusive_low else '>='
            raise fail(name, f'must be {sign} {decl.low:g} {decl.unit}, got {value!r}')
    if decl.high is not None and value > decl.high:
        raise fail(name, f'must be <= {decl.high:g} {decl.unit}, got {value!r}')


def _check_value(name: str, value: Any, decl: Declaration, fail: Callable) -> None:
    """One coerced value against its declaration (choices, length and range)."""
    if decl.choices is not None:
        raw = value.value if isinstance(value, enum.Enum) else value
        if raw not in decl.choices:
            raise fail(name, f'must be one of {list(decl.choices)}, got {raw!r}')
        return
    if decl.length is not None:
        if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
            raise fail(name, f'must be a sequence of {decl.length} numbers, got {value!r}')
        if decl.length and len(value) != decl.length:
            raise fail(name, f'must have {decl.length} entries, got {len(value)}')
        for i, item in enumerate(value):
            _check_scalar(f'{name}[{i}]', item, decl, fail)
        return
    if (decl.low is not None or decl.high is not None) and value is not None:
        _check_scalar(name, value, decl, fail)


def check_declared(obj, fail: Callable[[str, str], Exception]) -> None:
    """Check every declared scalar / vector / choice field of ``obj`` against its declaration.

    Parameters
    ----------
    obj : dataclass instance
        Its fields hold already-coerced values (floats, tuples of floats, strings / enums).
    fail : callable ``fail(field_name, reason) -> Exception``
        Builds the caller's typed error (e.g. ``ControllerConfigError``), which is raised.
    """
    for field, decl in declared_fields(obj):
        _check_value(field.name, getattr(obj, field.name), decl, fail)


@functools.lru_cache(maxsize=None)
def _field_types(cls) -> dict:
    """``{field name: annotation}`` of the dataclass ``cls``, resolved (cached per class)."""
    return typing.get_type_hints(cls)


def _is_bool(value: Any) -> bool:
    """A Python or a numpy bool (numpy is kept out of the imports: stdlib only)."""
    return isinstance(value, bool) or type(value).__name__ == 'bool_'


def _coerce_scalar(name: str, value: Any, kind: type, fail: Callable) -> Any:
    if kind is bool:
        if not _is_bool(value):
            raise fail(name, f'must be a bool, got {value!r}')
        return bool(value)
    if kind is int:
        if _is_bool(value) or not isinstance(value, numbers.Integral):
            raise fail(name, f'must be an int, got {value!r}')
        return int(value)
    if _is_bool(value) or not isinstance(value, numbers.Real):
        raise fail(name, f'must be a real number, got {value!r}')
    return float(value)


def _coerce(name: str, value: Any, kind: Any, fail: Callable) -> Any:
    """``value`` as the annotation ``kind`` says, or ``fail(name, reason)`` raised."""
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if origin is typing.Union and type(None) in args:          # Optional[X]
        if value is None:
            return None
        rest = [arg for arg in args if arg is not type(None)]
        return _coerce(name, value, rest[0], fail) if len(rest) == 1 else value
    if kind in (bool, int, float):
        return _coerce_scalar(name, value, kind, fail)
    if origin is tuple and args:                               # Tuple[float, ...], Tuple[int, int]
        if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
            raise fail(name, f'must be a sequence of numbers, got {value!r}')
        item = args[0]
        if item not in (bool, int, float):
            return tuple(value)
        return tuple(_coerce_scalar(name, v, item, lambda key, reason, i=i: fail(
            key, f'entry {i} {reason}')) for i, v in enumerate(value))
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        try:
            return kind(value)
        except ValueError:
            raise fail(name, f'must be one of {[m.value for m in kind]}, '
                             f'got {value!r}') from None
    if isinstance(kind, type) and dataclasses.is_dataclass(kind):
        if not isinstance(value, kind):
            raise fail(name, f'must be a {kind.__name__}, got {type(value).__name__}')
    return value                                               # Any, str, bare tuple: as given


def coerce_declared(obj, fail: Callable[[str, str], Exception]) -> None:
    """Coerce every declared field of the frozen dataclass ``obj`` to its annotation, in place.

    ``bool`` takes a Python or numpy bool; ``int`` an integral number (not a bool); ``float`` a
    real number (not a bool), stored as ``float``; ``Tuple[float, ...]`` / ``Tuple[int, ...]`` a
    sequence of those, stored as a tuple; an ``enum.Enum`` its value; a nested dataclass must be
    an instance of it; ``Optional[X]`` also takes ``None``. Other annotations (``Any``, ``str``)
    are left to :func:`check_declared` and the config's own checks.

    Raises
    ------
    Exception
        ``fail(field_name, reason)`` for the first value of the wrong type.
    """
    kinds = _field_types(type(obj))
    for field, _ in declared_fields(obj):
        value = getattr(obj, field.name)
        coerced = _coerce(field.name, value, kinds.get(field.name, Any), fail)
        if coerced is not value:
            object.__setattr__(obj, field.name, coerced)


def validate_declared(obj, fail: Callable[[str, str], Exception]) -> None:
    """:func:`coerce_declared` then :func:`check_declared`: a config's whole declared validation."""
    coerce_declared(obj, fail)
    check_declared(obj, fail)


def check_field(cls, name: str, value: Any, fail: Callable[[str, str], Exception]) -> Any:
    """``value`` coerced and checked as the declared field ``name`` of the dataclass ``cls``.

    For a value on its way into a config, e.g. a scenario key that becomes a simulator setting:
    the same coercion (:func:`coerce_declared`) and checks (:func:`check_declared`) as the
    config's own, so the range is written once, in the declaration.

    Raises
    ------
    Exception
        ``fail(name, reason)``.
    """
    decl = next(d for f, d in declared_fields(cls) if f.name == name)
    value = _coerce(name, value, _field_types(cls).get(name, Any), fail)
    _check_value(name, value, decl, fail)
    return value


def check_known_keys(keys: Iterable, known: Iterable, fail: Callable[[str, str], Exception],
                     where: str = '') -> None:
    """Raise ``fail(where + key, reason)`` for the first key (in sorted order) not in ``known``.

    The one unknown-key check of the suite: config mappings, :meth:`replace`, robot parameters
    and scenario sections all call it, so a typo reads the same everywhere.
    """
    known = set(known)
    unknown = sorted(str(key) for key in keys if key not in known)
    if unknown:
        raise fail(f'{where}{unknown[0]}', f'unknown key; expected one of {sorted(known)}')


def parameter_fields(cls, prefix: str = ''):
    """``(field, declaration, parameter name, nested class or None)`` of every parameter field.

    A nested dataclass field is a group: its fields are named ``<name>.<field>``, or flat (no
    group) when its declaration's ``ros_name`` is ``''``.
    """
    for field, decl in declared_fields(cls):
        if not decl.parameter:
            continue
        default = _default(field)
        nested = type(default) if dataclasses.is_dataclass(default) else None
        if nested is not None and decl.ros_name == '':
            yield field, decl, prefix, nested
            continue
        yield field, decl, prefix + (decl.ros_name or field.name), nested


def group_prefix(name: str, decl: Declaration, prefix: str) -> str:
    """Parameter-name prefix of the fields of a nested group: ``name.``, or ``prefix`` when the
    group is flat (``ros_name=''``)."""
    return prefix if decl.ros_name == '' else name + '.'


def parameter_defaults(cls, prefix: str = '') -> dict:
    """``{parameter name: ROS default}`` of every declared parameter of ``cls`` (groups flattened)."""
    values = {}
    for field, decl, name, nested in parameter_fields(cls, prefix):
        if nested is not None:
            values.update(parameter_defaults(nested, group_prefix(name, decl, prefix)))
        else:
            values[name] = ros_default(field, decl)
    return values


class GivenValues(dict):
    """Parameter values ``{name: value}`` that know which names were given explicitly
    (:attr:`given`: by an override, a params file, a scenario), as opposed to declared defaults.
    :func:`config_from_values` passes the given fields on to a config with a ``given`` field."""

    def __init__(self, values, given) -> None:
        super().__init__(values)
        self.given = frozenset(given)


def given_field():
    """The ``given`` field of a config: the names of the fields set explicitly, or None (not
    known: a config built in Python, where a value differing from its default counts as given).
    Not a parameter, not compared."""
    return dataclasses.field(default=None, compare=False, repr=False)


def is_given(config, name: str, default: Any) -> bool:
    """Whether the field ``name`` of ``config`` was set explicitly: in ``config.given`` when
    that is known, else when its value differs from ``default`` (tuples compared as tuples).
    A robot's tuning replaces only the fields that were not (an explicit value equal to the
    paper's default stays)."""
    if config.given is not None:
        return name in config.given
    value = getattr(config, name)
    if isinstance(default, tuple) and value is not None and not isinstance(value, str):
        try:
            return tuple(value) != default
        except TypeError:
            return True
    return value != default


def config_from_values(cls, values: dict, prefix: str = '', **fixed: Any):
    """Build ``cls`` from parameter values keyed by parameter name (the inverse of the above).

    Missing names take their declared defaults; lists become tuples; the declaration's
    ``ros_none`` becomes ``None``; groups are built recursively; ``fixed`` fields are passed as
    they are. The config validates itself and raises its own typed error.
    """
    kwargs: dict = {}
    given = getattr(values, 'given', None)
    if given is not None and any(f.name == 'given' for f in dataclasses.fields(cls)):
        kwargs['given'] = frozenset(
            [field.name for field, _, name, nested in parameter_fields(cls, prefix)
             if nested is None and name in given] + list(fixed))
    for field, decl, name, nested in parameter_fields(cls, prefix):
        if field.name in fixed:
            continue
        if nested is not None:
            kwargs[field.name] = config_from_values(nested, values,
                                                    group_prefix(name, decl, prefix))
            continue
        if name not in values:
            continue
        value = values[name]
        if decl.ros_none is not None and value == decl.ros_none:
            value = None
        elif isinstance(value, list):
            value = tuple(value)
        kwargs[field.name] = value
    kwargs.update(fixed)
    return cls(**kwargs)


def checked_replace(obj, changes: dict, fail: Callable[[str, str], Exception]):
    """A validated copy of the dataclass ``obj`` with ``changes``; unknown names raise ``fail``."""
    check_known_keys(changes, (field.name for field in dataclasses.fields(obj)), fail)
    if getattr(obj, 'given', None) is not None and 'given' not in changes:
        changes = {**changes, 'given': obj.given | frozenset(changes)}
    return dataclasses.replace(obj, **changes)


def config_from_mapping(cls, mapping, fail: Callable[[str, str], Exception]):
    """Build the dataclass ``cls`` from a mapping of field names (a YAML section, a dict).

    Missing keys take their defaults; a nested dataclass field may be given as a mapping.

    Raises
    ------
    Exception
        ``fail(key, reason)`` for a non-mapping, an unknown key, or an invalid nested mapping;
        the config's own error for an invalid value.
    """
    if not hasattr(mapping, 'items'):
        raise fail('<config>', f'expected a mapping, got {type(mapping).__name__}')
    fields = {field.name: field for field in dataclasses.fields(cls)}
    check_known_keys(mapping, fields, fail)
    kwargs = {'given': frozenset(mapping)} if 'given' in fields and 'given' not in mapping else {}
    for key, value in mapping.items():
        default = _default(fields[key])
        if dataclasses.is_dataclass(default) and hasattr(value, 'items'):
            try:
                value = config_from_mapping(type(default), value, fail)
            except ValueError as error:
                raise fail(key, str(error)) from error
        kwargs[key] = value
    return cls(**kwargs)
