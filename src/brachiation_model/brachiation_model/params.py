"""Physical parameters of the 3-link brachiation robot.

:class:`RobotParams` is a frozen dataclass: a value object that can be shared between the plant,
the observer and the controller (each may hold a *different* instance, e.g. a perturbed plant and a
nominal model, which is how the paper's robustness study in Table 2 is run).

The constants that the equations of motion need (sums of mass/length/inertia products) are computed
once per instance, lazily, and cached on the instance (:func:`functools.cached_property`
stores into the instance ``__dict__``, which a frozen non-slots dataclass allows). The hot-path
functions in :mod:`brachiation_model.dynamics` read only that cached tuple.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from typing import Any, Mapping, Optional, Sequence

from .declaration import check_declared, check_known_keys, declared
from .errors import ModelParameterError

TORQUE_LIMITS = (200.0, 300.0)
"""Actuator limits |T1|, |T2| [N m] of the paper's robot (Sec. 5): the one place they are written."""
PAPER = 'paper'
"""``RobotParams.robot`` of the paper's robot: the hand-derived model of this package."""

__all__ = ['RobotParams', 'TORQUE_LIMITS']

_MASSES = ('m1', 'm2', 'm3')
_LENGTHS = ('l1', 'l2', 'l3')
_INERTIAS = ('I1', 'I2', 'I3')
_FRICTIONS = ('b1', 'b2', 'b3')


def _real(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise :class:`ModelParameterError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ModelParameterError(
            f'{name} must be a real number, got {value!r} ({type(value).__name__})')
    value = float(value)
    if not math.isfinite(value):
        raise ModelParameterError(f'{name} must be finite, got {value!r}')
    return value


def _scale_triple(name: str, scale: Sequence[float], count: int = 3) -> tuple:
    """Validate a ``count``-sequence (default 3) of positive finite scale factors."""
    try:
        items = tuple(scale)
    except TypeError:
        raise ModelParameterError(
            f'{name} must be a sequence of {count} positive numbers, got {scale!r}') from None
    if len(items) != count:
        raise ModelParameterError(
            f'{name} must have {count} entries, got {len(items)}: {scale!r}')
    out = []
    for i, s in enumerate(items):
        s = _real(f'{name}[{i}]', s)
        if s <= 0.0:
            raise ModelParameterError(f'{name}[{i}] must be > 0, got {s!r}')
        out.append(s)
    return tuple(out)



def _unknown(key: str, reason: str) -> ModelParameterError:
    return ModelParameterError(f'robot parameter {key!r}: {reason}')

@dataclasses.dataclass(frozen=True)
class RobotParams:
    """Physical parameters of the planar 3-link brachiation robot (SI units).

    Link 1 hangs from the gripper pivot; links 2 and 3 both hinge at the distal end of link 1.
    Every link has its centre of mass at half its length.

    Parameters
    ----------
    m1, m2, m3 : float
        Link masses [kg], > 0. Defaults 1, 1, 0.5 (paper, Sec. 5).
    l1, l2, l3 : float
        Link lengths [m], > 0, with ``l1 >= l3`` and ``l2 >= l3`` (paper, Sec. 2).
        Defaults 1, 1, 0.5.
    I1, I2, I3 : float or None
        Moments of inertia about each link's centre of mass [kg m^2], > 0. ``None`` (default)
        means a uniform slender rod, ``I_i = m_i l_i^2 / 12``. The paper gives no values.
    b1, b2, b3 : float
        Viscous friction coefficients of joints 1..3 [N m s], >= 0. Default 0.1 each.
    g : float
        Gravitational acceleration [m/s^2], > 0, acting along -y. Default 9.81.
    torque_limits : tuple of 2 float
        Actuator limits ``|T1| <= torque_limits[0]``, ``|T2| <= torque_limits[1]`` [N m] (paper:
        200, 300). Part of the robot, so the simulator, the estimator and the controller read
        them from the one ``model`` group of parameters. Another robot has one entry per
        actuator; the paper's default ``(200, 300)`` then stands for that robot's own limits.
    robot : str
        Which robot: ``'paper'`` (default: the hand-derived model of
        :mod:`brachiation_model.dynamics`, from ``m1`` ... ``g`` above), a shipped description
        of ``config/robots`` (``'acromonk'``, ``'ricmonk'``, ``'two_link'``, ``'five_link'``) or a
        path to a ``.yaml`` description or a planar ``.urdf``
        (:func:`brachiation_model.robots.load_robot`). Any other robot is a generic
        :class:`~brachiation_model.planar_tree.PlanarTree` (:attr:`tree`) with its own masses,
        lengths, friction and gravity: ``m1`` ... ``g`` are then not used.

    Raises
    ------
    ModelParameterError
        If any value is not a finite real number or violates the constraints above; the message
        names the field and the value.

    Notes
    -----
    Instances are immutable and hashable. Use :meth:`replace`, :meth:`scaled` or
    :meth:`from_mapping` to build variants. The inertias are resolved to floats at construction,
    so ``replace(l1=2.0)`` keeps the old ``I1``; pass ``I1=None`` explicitly to re-derive the
    uniform-rod default from the new mass and length.
    """

    m1: float = declared(1.0, description='mass of link 1', unit='kg', low=0.0,
                         exclusive_low=True)
    m2: float = declared(1.0, description='mass of link 2', unit='kg', low=0.0,
                         exclusive_low=True)
    m3: float = declared(0.5, description='mass of link 3 (the passive body)', unit='kg',
                         low=0.0, exclusive_low=True)
    l1: float = declared(1.0, description='length of link 1 (gripper pivot to joints 2, 3)',
                         unit='m', low=0.0, exclusive_low=True)
    l2: float = declared(1.0, description='length of link 2', unit='m', low=0.0,
                         exclusive_low=True)
    l3: float = declared(0.5, description='length of link 3 (<= l1, l2)', unit='m', low=0.0,
                         exclusive_low=True)
    I1: Optional[float] = declared(None, description='inertia of link 1 about its CoM; 0: '
                                   'uniform rod m1*l1^2/12', unit='kg*m^2', low=0.0, ros_none=0.0)
    I2: Optional[float] = declared(None, description='inertia of link 2 about its CoM; 0: '
                                   'uniform rod m2*l2^2/12', unit='kg*m^2', low=0.0, ros_none=0.0)
    I3: Optional[float] = declared(None, description='inertia of link 3 about its CoM; 0: '
                                   'uniform rod m3*l3^2/12', unit='kg*m^2', low=0.0, ros_none=0.0)
    b1: float = declared(0.1, description='viscous friction of joint 1', unit='N*m*s', low=0.0)
    b2: float = declared(0.1, description='viscous friction of joint 2', unit='N*m*s', low=0.0)
    b3: float = declared(0.1, description='viscous friction of joint 3 (passive)', unit='N*m*s',
                         low=0.0)
    g: float = declared(9.81, description='gravitational acceleration (along -y)', unit='m/s^2',
                        low=0.0, exclusive_low=True)
    torque_limits: tuple = declared(TORQUE_LIMITS, description='actuator limits |T1|, |T2| '
                                    '(paper: 200, 300; another robot: one per actuator, the '
                                    'default standing for its own); every node clips to them',
                                    unit='N*m', low=0.0, exclusive_low=True, length=0)
    robot: str = declared(PAPER, description="the robot: 'paper' (these m1..g), a shipped one "
                          "('acromonk', 'ricmonk', 'two_link', 'five_link') or a path to a .yaml "
                          "description or a planar .urdf (then m1..g are not used)")

    def __post_init__(self) -> None:
        """Resolve default inertias, coerce to float and validate every field."""
        set_ = object.__setattr__
        for name in _MASSES + _LENGTHS:
            value = _real(name, getattr(self, name))
            if value <= 0.0:
                raise ModelParameterError(f'{name} must be > 0, got {value!r}')
            set_(self, name, value)
        for i, name in enumerate(_INERTIAS):
            value = getattr(self, name)
            if value is None:
                m = getattr(self, _MASSES[i])
                length = getattr(self, _LENGTHS[i])
                value = m * length * length / 12.0   # uniform slender rod about its CoM
            value = _real(name, value)
            if value <= 0.0:
                raise ModelParameterError(f'{name} must be > 0, got {value!r}')
            set_(self, name, value)
        for name in _FRICTIONS:
            value = _real(name, getattr(self, name))
            if value < 0.0:
                raise ModelParameterError(f'{name} must be >= 0, got {value!r}')
            set_(self, name, value)
        value = _real('g', self.g)
        if value <= 0.0:
            raise ModelParameterError(f'g must be > 0, got {value!r}')
        set_(self, 'g', value)
        try:
            limits = tuple(float(v) for v in self.torque_limits)
        except (TypeError, ValueError):
            raise ModelParameterError(
                f'torque_limits must be 2 positive numbers, got {self.torque_limits!r}') from None
        if not isinstance(self.robot, str) or not self.robot:
            raise ModelParameterError(f'robot must be a non-empty string, got {self.robot!r}')
        if self.robot != PAPER and limits == TORQUE_LIMITS:
            limits = tuple(float(v) for v in self.tree.effort_limits)
        if len(limits) != self.input_dim:
            raise ModelParameterError(
                f'torque_limits must have {self.input_dim} entries (one per actuator of robot '
                f'{self.robot!r}), got {len(limits)}')
        set_(self, 'torque_limits', limits)
        check_declared(self, lambda name, reason: ModelParameterError(f'{name} {reason}'))
        if self.l3 > self.l1:
            raise ModelParameterError(
                f'l3 must be <= l1 (paper assumption), got l3={self.l3!r} > l1={self.l1!r}')
        if self.l3 > self.l2:
            raise ModelParameterError(
                f'l3 must be <= l2 (paper assumption), got l3={self.l3!r} > l2={self.l2!r}')

    # ------------------------------------------------------------------ constructors / variants
    @classmethod
    def field_names(cls) -> tuple:
        """Names of all parameter fields, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> 'RobotParams':
        """Build parameters from a mapping (e.g. a YAML section or ROS parameters).

        Missing keys take their defaults; ``I_i: None`` selects the uniform-rod inertia.

        Raises
        ------
        ModelParameterError
            If ``mapping`` is not a mapping, contains a key that is not a field (the message names
            the key), or any value is invalid.
        """
        if not isinstance(mapping, Mapping):
            raise ModelParameterError(
                f'RobotParams.from_mapping expects a mapping, got {type(mapping).__name__}')
        check_known_keys(mapping, cls.field_names(), _unknown)
        return cls(**dict(mapping))

    def replace(self, **fields: Any) -> 'RobotParams':
        """Return a copy with some fields changed (validated like the constructor).

        Raises
        ------
        ModelParameterError
            If a keyword is not a field (the message names it) or a value is invalid.
        """
        check_known_keys(fields, self.field_names(), _unknown)
        return dataclasses.replace(self, **fields)

    def scaled(self, inertia_scale: Sequence[float] = (1.0, 1.0, 1.0),
               mass_scale: Sequence[float] = (1.0, 1.0, 1.0),
               length_scale: Sequence[float] = (1.0, 1.0, 1.0),
               friction_scale: Sequence[float] = (1.0, 1.0, 1.0),
               torque_limit_scale: Sequence[float] = (1.0, 1.0)) -> 'RobotParams':
        """Return a perturbed copy, e.g. for the paper's Table 2 robustness study.

        ``m_i -> s^m_i m_i``, ``l_i -> s^l_i l_i``, ``I_i -> s^I_i s^m_i (s^l_i)^2 I_i``,
        ``b_i -> s^b_i b_i`` and ``T_max,j -> s^T_j T_max,j``: scaling a link's mass at fixed
        geometry scales its density, hence its inertia about the CoM by the same factor, and
        scaling its length at fixed mass stretches the mass distribution, which scales the inertia
        by the square (for the uniform-rod default both keep ``I_i = m_i l_i^2 / 12`` exactly);
        ``inertia_scale`` then multiplies the inertia on top of that. Gravity is unchanged.
        Table 2's "+40 %" is ``scaled(inertia_scale=(1.4, 1.4, 1.4))``. With every factor 1 the
        copy equals ``self`` bit for bit.

        Parameters
        ----------
        inertia_scale, mass_scale, length_scale, friction_scale : sequence of 3 floats
            Positive factors for links (joints) 1, 2, 3.
        torque_limit_scale : sequence of 2 floats
            Positive factors on the actuator limits ``|T1|``, ``|T2|``.

        Raises
        ------
        ModelParameterError
            If a scale sequence does not have its count of positive finite entries, or the
            scaled lengths break ``l3 <= l1, l2``.
        """
        si = _scale_triple('inertia_scale', inertia_scale)
        sm = _scale_triple('mass_scale', mass_scale)
        sl = _scale_triple('length_scale', length_scale)
        sb = _scale_triple('friction_scale', friction_scale)
        st = _scale_triple('torque_limit_scale', torque_limit_scale, count=2)
        return dataclasses.replace(
            self,
            m1=self.m1 * sm[0], m2=self.m2 * sm[1], m3=self.m3 * sm[2],
            l1=self.l1 * sl[0], l2=self.l2 * sl[1], l3=self.l3 * sl[2],
            I1=self.I1 * sm[0] * si[0] * sl[0] ** 2, I2=self.I2 * sm[1] * si[1] * sl[1] ** 2,
            I3=self.I3 * sm[2] * si[2] * sl[2] ** 2,
            b1=self.b1 * sb[0], b2=self.b2 * sb[1], b3=self.b3 * sb[2],
            torque_limits=(self.torque_limits[0] * st[0], self.torque_limits[1] * st[1]))

    def as_dict(self) -> dict:
        """Return all (resolved) fields as a plain ``dict`` (floats; ``torque_limits`` a tuple)."""
        return {name: getattr(self, name) for name in self.field_names()}

    # ------------------------------------------------------------------ the robot's sizes
    @property
    def tree(self):
        """The generic model (:class:`~brachiation_model.planar_tree.PlanarTree`) of
        :attr:`robot`, or ``None`` for the paper's robot (its hand-derived model is used).

        Raises
        ------
        ModelParameterError
            If :attr:`robot` names no shipped robot and no readable description.
        """
        if self.robot == PAPER:
            return None
        from .robots import cached_robot      # PyYAML and the URDF reader only when needed
        return cached_robot(self.robot).tree

    @property
    def state_dim(self) -> int:
        """Length ``2N`` of the state ``[q0, dq0, q1, dq1, ...]`` (6 for the paper's robot)."""
        return 6 if self.robot == PAPER else self.tree.state_dim

    @property
    def input_dim(self) -> int:
        """Number ``M`` of actuated joints (2 for the paper's robot)."""
        return 2 if self.robot == PAPER else self.tree.m

    @property
    def joint_names(self) -> tuple:
        """Joint names in state order (the URDF's for a URDF robot)."""
        return ('joint1', 'joint2', 'joint3') if self.robot == PAPER else self.tree.joint_names

    @property
    def actuated_joints(self) -> tuple:
        """Indices of the actuated joints, in input order."""
        return (0, 1) if self.robot == PAPER else self.tree.actuated

    @property
    def passive_joints(self) -> tuple:
        """Indices of the passive joints (the paper's robot: joint 3, index 2)."""
        return (2,) if self.robot == PAPER else self.tree.passive

    @property
    def angle_indices(self) -> tuple:
        """Indices of the joint angles in the state: ``(0, 2, ..., 2N - 2)``."""
        return tuple(range(0, self.state_dim, 2))

    @property
    def rate_indices(self) -> tuple:
        """Indices of the joint rates in the state: ``(1, 3, ..., 2N - 1)``."""
        return tuple(range(1, self.state_dim, 2))

    # ------------------------------------------------------------------ cached derived constants
    @functools.cached_property
    def _dyn(self) -> tuple:
        """Constants of the equations of motion, computed once per instance.

        ``(p1, a2, a3, h2, h3, d2, d3, g1, g2, g3, b1, b2, b3)`` with

        - ``M11 = p1 + a2 cos(th2) + a3 cos(th3)``, ``M12 = d2 + h2 cos(th2)``,
          ``M13 = d3 + h3 cos(th3)``, ``M22 = d2``, ``M33 = d3`` (``h_i = a_i / 2``);
        - ``G1 = -(g1 cos th1 + g2 cos(th1+th2) + g3 cos(th1+th3))``, ``G2 = -g2 cos(th1+th2)``,
          ``G3 = -g3 cos(th1+th3)``.
        """
        m1, m2, m3 = self.m1, self.m2, self.m3
        l1, l2, l3 = self.l1, self.l2, self.l3
        p1 = (m1 * l1 * l1 / 4.0 + self.I1 + m2 * (l1 * l1 + l2 * l2 / 4.0) + self.I2
              + m3 * (l1 * l1 + l3 * l3 / 4.0) + self.I3)
        a2 = m2 * l1 * l2
        a3 = m3 * l1 * l3
        d2 = m2 * l2 * l2 / 4.0 + self.I2
        d3 = m3 * l3 * l3 / 4.0 + self.I3
        g1 = self.g * (m1 / 2.0 + m2 + m3) * l1
        g2 = self.g * m2 * l2 / 2.0
        g3 = self.g * m3 * l3 / 2.0
        return (p1, a2, a3, 0.5 * a2, 0.5 * a3, d2, d3, g1, g2, g3, self.b1, self.b2, self.b3)
