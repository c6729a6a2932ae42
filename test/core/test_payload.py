# Copyright 2026 manip_dynamics contributors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Payload: validation, and the merge checked against a URDF with the payload welded on."""

import numpy as np
import pinocchio as pin
import pytest
import yaml

from checks import assert_allclose
from checks import PANDA_ARM
from checks import reference_model_from_urdf
from checks import welded_urdf
from manip_dynamics import DynamicsModel
from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.payload import combine_point_masses
from manip_dynamics.core.payload import merged_inertia
from manip_dynamics.core.payload import NO_PAYLOAD
from manip_dynamics.core.payload import param_set_snippet
from manip_dynamics.core.payload import payload_inertia
from manip_dynamics.core.payload import validate_payload
from manip_dynamics.core.payload import yaml_snippet
from manip_dynamics.core.robot_model import build_model
from manip_dynamics.core.robot_model import reduce_model
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name

PANDA = list(PANDA_ARM)
MASS = 1.7
COM = (0.02, -0.01, 0.09)
INERTIA = (0.012, 0.001, -0.002, 0.010, 0.0005, 0.008)
ZEROS = (0.0,) * 6


@pytest.fixture(scope='module')
def panda_urdf():
    """The Panda URDF text."""
    return urdf_from_file(urdf_path_from_robot_name('panda'))


def test_merge_matches_a_welded_urdf(panda_urdf):
    """Adding the payload to the hand's body equals a URDF link welded to panda_hand."""
    plain = reduce_model(build_model(panda_urdf), PANDA)
    welded = reduce_model(build_model(welded_urdf(panda_urdf, 'panda_hand', MASS, COM,
                                                  INERTIA)), PANDA)
    frame = plain.frames[plain.getFrameId('panda_hand')]
    joint = frame.parentJoint
    plain.inertias[joint] = merged_inertia(plain.inertias[joint], frame.placement,
                                           payload_inertia(MASS, COM, INERTIA))
    rng = np.random.default_rng(3)
    d1, d2 = plain.createData(), welded.createData()
    for _ in range(5):
        q, v, a = rng.uniform(-1, 1, (3, 7))
        assert_allclose(pin.crba(plain, d1, q), pin.crba(welded, d2, q), 1e-12, 'B')
        assert_allclose(pin.rnea(plain, d1, q, v, a), pin.rnea(welded, d2, q, v, a), 1e-10,
                        'rnea')
        assert_allclose(pin.computeGeneralizedGravity(plain, d1, q),
                        pin.computeGeneralizedGravity(welded, d2, q), 1e-10, 'g')


@pytest.mark.parametrize('inertia', [ZEROS, INERTIA], ids=['point_mass', 'rigid_body'])
def test_set_payload_equals_a_welded_urdf_in_every_term(panda_urdf, inertia):
    """set_payload (a point mass too) gives B, C and g of Pinocchio on the welded URDF."""
    model = DynamicsModel.from_urdf(panda_urdf, joints=PANDA)
    model.set_payload(MASS, COM, inertia)
    assert model.payload == (MASS, COM, inertia)
    reference = reference_model_from_urdf(
        welded_urdf(panda_urdf, 'panda_hand', MASS, COM, inertia), PANDA)
    data = reference.createData()
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, qd = rng.uniform(-1.5, 1.5, (2, 7))
        terms = model.compute(q, qd)
        assert_allclose(terms.B, pin.crba(reference, data, q), 1e-12, 'B')
        assert_allclose(terms.C, pin.computeCoriolisMatrix(reference, data, q, qd), 1e-11,
                        'C')
        assert_allclose(terms.g, pin.computeGeneralizedGravity(reference, data, q), 1e-11,
                        'g')


def test_point_mass_is_valid_and_a_zero_payload_changes_nothing():
    """A point mass is a physical payload; mass 0 is the zero inertia."""
    point = payload_inertia(MASS, COM, ZEROS)
    assert point.mass == MASS
    assert_allclose(point.lever, COM, 0.0, 'com')
    assert_allclose(point.inertia, np.zeros((3, 3)), 0.0, 'inertia about the CoM')
    zero = payload_inertia(0.0, [0.0, 0.0, 0.0], ZEROS)
    assert zero.mass == 0.0
    assert_allclose(zero.inertia, np.zeros((3, 3)), 0.0, 'inertia')


@pytest.mark.parametrize('com, inertia', [
    (COM, INERTIA),
    ((0.5, 0.2, -0.1), (0.01, 0.0, 0.0, -0.01, 0.0, 0.01)),   # not physical, kept for later
    ((0.0, 0.0, 0.0), (0.01, 0.0, 0.0, 0.01, 0.0, 0.05)),     # triangle violated
])
def test_zero_mass_is_no_payload_whatever_com_and_inertia_hold(panda_urdf, com, inertia):
    """mass 0 means no payload: com and inertia are not an error and are not attached."""
    assert validate_payload(0.0, com, inertia) == NO_PAYLOAD
    model = DynamicsModel.from_urdf(panda_urdf, joints=PANDA)
    q = np.linspace(-1.0, 1.0, 7)
    bare = model.compute(q, np.ones(7))
    model.set_payload(MASS, COM, INERTIA)
    model.set_payload(0.0, com, inertia)
    assert model.payload == NO_PAYLOAD
    again = model.compute(q, np.ones(7))
    assert_allclose(again.B, bare.B, 0.0, 'B')
    assert_allclose(again.g, bare.g, 0.0, 'g')


@pytest.mark.parametrize('mass, com, inertia, error, needles', [
    (-1.0, COM, INERTIA, InvalidParameterError, ('payload.mass', '>= 0')),
    (float('nan'), COM, INERTIA, InvalidParameterError, ('payload.mass', 'finite')),
    ('heavy', COM, INERTIA, InvalidParameterError, ('payload.mass',)),
    (1.0, (0.0, 0.0), INERTIA, DimensionError, ('payload.com', 'expected length 3')),
    (0.0, (0.0, 0.0), INERTIA, DimensionError, ('payload.com', 'expected length 3')),
    (1.0, (0.0, float('inf'), 0.0), INERTIA, NonFiniteError, ('payload.com', 'index 1')),
    (0.0, (0.0, float('nan'), 0.0), INERTIA, NonFiniteError, ('payload.com', 'index 1')),
    (1.0, COM, INERTIA[:5], DimensionError, ('payload.inertia', 'expected length 6')),
    (0.0, COM, INERTIA[:5], DimensionError, ('payload.inertia', 'expected length 6')),
    (1.0, COM, (0.01, 0.0, 0.0, float('nan'), 0.0, 0.01), NonFiniteError,
     ('payload.inertia', 'index 3')),
    (1.0, COM, (0.01, 0.0, 0.0, -0.01, 0.0, 0.01), InvalidParameterError,
     ('payload.inertia', 'positive semi-definite')),
    (1.0, COM, (0.01, 0.02, 0.0, 0.01, 0.0, 0.01), InvalidParameterError,
     ('payload.inertia', 'positive semi-definite')),
    (1.0, COM, (0.01, 0.0, 0.0, 0.01, 0.0, 0.05), InvalidParameterError,
     ('payload.inertia', 'triangle')),
    (1.0, COM, (0.0, 0.0, 0.0, 0.0, 0.0, 1e-4), InvalidParameterError,
     ('payload.inertia', 'triangle')),
])
def test_invalid_payloads_are_refused(mass, com, inertia, error, needles):
    """Bad mass, sizes, non-finite values or (with mass > 0) non-physical inertia raise."""
    with pytest.raises(error) as info:
        validate_payload(mass, com, inertia)
    for needle in needles:
        assert needle in str(info.value)
    assert isinstance(info.value, DynamicsError)


def test_refused_payload_leaves_the_model_unchanged(panda_urdf):
    """A refused set_payload keeps the previous payload and terms."""
    model = DynamicsModel.from_urdf(panda_urdf, joints=PANDA)
    model.set_payload(MASS, COM, ZEROS)
    q = np.linspace(-1.0, 1.0, 7)
    before = model.gravity_torques(q)
    with pytest.raises(InvalidParameterError):
        model.set_payload(2.0, COM, (0.01, 0.0, 0.0, 0.01, 0.0, 0.05))
    assert model.payload == (MASS, COM, ZEROS)
    assert_allclose(model.gravity_torques(q), before, 0.0, 'g')


@pytest.mark.parametrize('inertia', [
    (0.01, 0.0, 0.0, 0.01, 0.0, 1e-6),     # nearly a thin rod along z
    (0.01, 0.0, 0.0, 0.01, 0.0, 0.0),      # a thin rod along z: I3 = 0, I1 = I2
    (0.005, 0.005, 0.0, 0.005, 0.0, 0.01),  # the same rod along (1, -1, 0)/sqrt(2)
    (0.01, 0.0, 0.0, 0.01, 0.0, 0.02),     # a flat disc: I1 + I2 = I3 exactly
])
def test_triangle_limits_are_accepted(inertia):
    """Thin rods and flat plates sit on the triangle limit (within the tolerance): physical."""
    assert validate_payload(1.0, COM, inertia).inertia == inertia


def test_combine_point_masses():
    """m = m0 + m1 and c = (m0 c0 + m1 c1) / m; a vanishing total gives zeros."""
    m, c = combine_point_masses(1.0, (0.1, 0.0, 0.0), 3.0, (0.0, 0.2, -0.4))
    assert m == 4.0
    assert_allclose(c, [0.025, 0.15, -0.3], 1e-15, 'com')
    m, c = combine_point_masses(2.0, (0.1, 0.0, 0.0), -0.5, (0.1, 0.0, 0.4))
    assert_allclose(c, [0.1, 0.0, -0.4 / 3.0], 1e-15, 'com after removing mass')
    assert combine_point_masses(1.0, COM, -1.0, COM)[0] == 0.0


def test_snippets_parse_back_to_the_payload():
    """The YAML block and the ros2 param set values parse (as YAML) to the same doubles."""
    payload = (1.23456, (0.0201723, -0.0000004, 0.08), ZEROS)
    block = yaml.safe_load(yaml_snippet('arm/dynamics_node', payload))
    values = block['/arm/dynamics_node']['ros__parameters']['payload']
    assert values == {'mass': 1.2346, 'com': [0.0202, 0.0, 0.08], 'inertia': [0.0] * 6}
    assert all(isinstance(x, float) for x in [values['mass']] + values['com'])
    lines = param_set_snippet('/dynamics_node', payload).splitlines()
    assert [line.split()[4] for line in lines] == [
        'payload.inertia', 'payload.com', 'payload.mass']  # mass last: valid in any state
    for line in lines:
        assert line.startswith('ros2 param set /dynamics_node payload.')
    parsed = {line.split()[4]: yaml.safe_load(line.split(' ', 5)[5].strip("'"))
              for line in lines}
    assert parsed == {'payload.mass': 1.2346, 'payload.com': [0.0202, 0.0, 0.08],
                      'payload.inertia': [0.0] * 6}
    assert isinstance(parsed['payload.mass'], float)
    small = (4e-7, 0.0, -5e-8, 3e-7, 0.0, 2.5e-7)   # a small part's inertia [kg·m^2]
    whole = yaml.safe_load(yaml_snippet('n', (2.0, (0.0, 0.0, 0.1), small)))
    values = whole['/n']['ros__parameters']['payload']
    assert values == {'mass': 2.0, 'com': [0.0, 0.0, 0.1], 'inertia': list(small)}
    assert all(isinstance(x, float) for x in [values['mass']] + values['inertia'])
    i = 0.0123456789
    rounded = yaml.safe_load(yaml_snippet('n', (1.0, COM, (i, 0.0, 0.0, i, 0.0, i))))
    assert rounded['/n']['ros__parameters']['payload']['inertia'] == \
        [0.0123457, 0.0, 0.0, 0.0123457, 0.0, 0.0123457]
