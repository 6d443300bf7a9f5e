"""RobotParams: defaults, validation, variants (scaled / replace / from_mapping), caching."""

import copy
import dataclasses
import math
import pickle

import pytest

from brachiation_model import ModelError, ModelParameterError, RobotParams


def test_defaults_match_paper_and_uniform_rod_inertia():
    p = RobotParams()
    assert (p.m1, p.m2, p.m3) == (1.0, 1.0, 0.5)
    assert (p.l1, p.l2, p.l3) == (1.0, 1.0, 0.5)
    assert (p.b1, p.b2, p.b3) == (0.1, 0.1, 0.1)
    assert p.g == 9.81
    assert p.I1 == pytest.approx(1.0 / 12.0, abs=1e-15)
    assert p.I2 == pytest.approx(1.0 / 12.0, abs=1e-15)
    assert p.I3 == pytest.approx(0.5 * 0.25 / 12.0, abs=1e-15)


def test_default_inertia_follows_given_mass_and_length():
    p = RobotParams(m2=3.0, l2=2.0)
    assert p.I2 == pytest.approx(3.0 * 4.0 / 12.0)
    assert RobotParams(I2=0.7).I2 == 0.7


def test_values_coerced_to_float():
    p = RobotParams(m1=2, l1=1, I1=1, torque_limits=(20, 30))
    values = [v for v in p.as_dict().values() if not isinstance(v, (tuple, str))]   # robot: a name
    assert all(type(v) is float for v in values + list(p.torque_limits)), p.as_dict()


_BAD = [
    ('m1', 0.0), ('m2', -1.0), ('m3', math.nan), ('m1', math.inf),
    ('l1', 0.0), ('l2', -0.5), ('l3', math.nan),
    ('I1', 0.0), ('I2', -1e-3), ('I3', math.inf),
    ('b1', -0.1), ('b2', math.nan), ('b3', -math.inf),
    ('g', 0.0), ('g', -9.81), ('g', math.nan),
    ('torque_limits', (200.0, 0.0)), ('torque_limits', (200.0,)), ('torque_limits', (1.0, math.nan)),
    ('m1', 'heavy'), ('b1', None), ('g', True),
]


@pytest.mark.parametrize('field,value', _BAD)
def test_bad_value_raises_naming_field(field, value):
    with pytest.raises(ModelParameterError) as info:
        RobotParams(**{field: value})
    assert field in str(info.value), str(info.value)
    assert isinstance(info.value, ValueError) and isinstance(info.value, ModelError)


@pytest.mark.parametrize('kwargs', [dict(l3=1.5), dict(l2=0.4), dict(l1=0.3, l3=0.4)])
def test_l3_must_not_exceed_l1_or_l2(kwargs):
    with pytest.raises(ModelParameterError, match='l3'):
        RobotParams(**kwargs)


def test_zero_friction_allowed():
    p = RobotParams(b1=0.0, b2=0, b3=0.0)
    assert (p.b1, p.b2, p.b3) == (0.0, 0.0, 0.0)


def test_from_mapping_and_as_dict_round_trip():
    p = RobotParams(m1=1.2, I3=0.02, b2=0.0)
    q = RobotParams.from_mapping(p.as_dict())
    assert q == p
    assert RobotParams.from_mapping({}) == RobotParams()
    assert RobotParams.from_mapping({'m1': 2.0, 'I1': None}).I1 == pytest.approx(2.0 / 12.0)


def test_from_mapping_unknown_key_named():
    with pytest.raises(ModelParameterError, match='mass1'):
        RobotParams.from_mapping({'mass1': 1.0})
    with pytest.raises(ModelParameterError):
        RobotParams.from_mapping([('m1', 1.0)])


def test_replace_validates_and_rejects_unknown():
    p = RobotParams()
    assert p.replace(b1=0.3).b1 == 0.3
    assert p.replace(b1=0.3).m1 == p.m1
    with pytest.raises(ModelParameterError, match='m1'):
        p.replace(m1=-1.0)
    with pytest.raises(ModelParameterError, match='bogus'):
        p.replace(bogus=1.0)
    # Resolved inertias are kept; None re-derives the uniform-rod default.
    assert p.replace(l1=0.8).I1 == p.I1
    assert p.replace(l1=0.8, I1=None).I1 == pytest.approx(0.64 / 12.0)


def test_scaled_inertia_and_mass():
    p = RobotParams()
    q = p.scaled(inertia_scale=(1.6, 1.1, 1.0))
    assert (q.I1, q.I2, q.I3) == pytest.approx((1.6 * p.I1, 1.1 * p.I2, p.I3))
    assert (q.m1, q.m2, q.m3) == (p.m1, p.m2, p.m3)
    r = p.scaled(mass_scale=(2.0, 1.0, 0.5))
    assert (r.m1, r.m2, r.m3) == pytest.approx((2.0, 1.0, 0.25))
    # Mass scaling keeps the uniform-rod inertia consistent: I = m l^2 / 12 with the new mass.
    for i, (m, length) in enumerate(((r.m1, r.l1), (r.m2, r.l2), (r.m3, r.l3)), start=1):
        assert getattr(r, f'I{i}') == pytest.approx(m * length ** 2 / 12.0)
    both = p.scaled(inertia_scale=(1.5, 1.5, 1.5), mass_scale=(2.0, 2.0, 2.0))
    assert both.I1 == pytest.approx(3.0 * p.I1)
    assert p.scaled() == p


@pytest.mark.parametrize('kwargs,name', [
    (dict(inertia_scale=(1.0, 1.0)), 'inertia_scale'),
    (dict(inertia_scale=(1.0, -1.0, 1.0)), 'inertia_scale'),
    (dict(mass_scale=(1.0, 1.0, math.nan)), 'mass_scale'),
    (dict(mass_scale=3.0), 'mass_scale'),
])
def test_scaled_rejects_bad_scales(kwargs, name):
    with pytest.raises(ModelParameterError, match=name):
        RobotParams().scaled(**kwargs)


def test_frozen_hashable_picklable_and_cached():
    p = RobotParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.m1 = 2.0
    assert hash(p) == hash(RobotParams())
    assert p._dyn is p._dyn  # computed once
    q = pickle.loads(pickle.dumps(p))
    assert q == p and q._dyn == p._dyn
    assert copy.deepcopy(p) == p
    assert p.replace(m1=2.0)._dyn != p._dyn  # variants do not share the cache
