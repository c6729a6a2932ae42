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

from checks import assert_allclose
from checks import welded_urdf
from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.payload import merged_inertia
from manip_dynamics.core.payload import payload_inertia
from manip_dynamics.core.robot_model import build_model
from manip_dynamics.core.robot_model import reduce_model
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
MASS = 1.7
COM = (0.02, -0.01, 0.09)
INERTIA = (0.012, 0.001, -0.002, 0.010, 0.0005, 0.008)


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


def test_zero_payload_changes_nothing():
    """A zero payload is the zero inertia."""
    zero = payload_inertia(0.0, [0.0, 0.0, 0.0], [0.0] * 6)
    assert zero.mass == 0.0
    assert_allclose(zero.inertia, np.zeros((3, 3)), 0.0, 'inertia')


@pytest.mark.parametrize('mass, com, inertia, error, needle', [
    (-1.0, COM, INERTIA, InvalidParameterError, 'payload.mass'),
    (float('nan'), COM, INERTIA, InvalidParameterError, 'payload.mass'),
    (1.0, (0.0, 0.0), INERTIA, DimensionError, 'payload.com'),
    (1.0, (0.0, float('inf'), 0.0), INERTIA, InvalidParameterError, 'payload.com'),
    (1.0, COM, INERTIA[:5], DimensionError, 'payload.inertia'),
    (1.0, COM, (0.01, 0.0, 0.0, -0.01, 0.0, 0.01), InvalidParameterError, 'positive definite'),
    (1.0, COM, (0.01, 0.02, 0.0, 0.01, 0.0, 0.01), InvalidParameterError, 'positive definite'),
    (1.0, COM, (0.01, 0.0, 0.0, 0.01, 0.0, 0.05), InvalidParameterError, 'triangle'),
    (0.0, COM, INERTIA, InvalidParameterError, 'zero when payload.mass is 0'),
])
def test_invalid_payloads_are_refused(mass, com, inertia, error, needle):
    """Negative mass, non-physical inertia or wrong sizes raise a named DynamicsError."""
    with pytest.raises(error) as info:
        payload_inertia(mass, com, inertia)
    assert needle in str(info.value)
    assert isinstance(info.value, DynamicsError)


def test_thin_rod_is_the_triangle_limit():
    """A nearly thin rod (I1 = I2, I3 small) sits at the triangle limit and is accepted."""
    payload = payload_inertia(1.0, COM, (0.01, 0.0, 0.0, 0.01, 0.0, 1e-6))
    assert payload.mass == 1.0
