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

"""Tests of manip_dynamics.core.friction: F_v qd + F_s sign(qd), exact or tanh-smoothed.

The expected torques are written out per joint from the definition, with
sign(0) = 0 for the exact sign, and the friction term is checked inside
:meth:`DynamicsModel.compute`, joint by joint, in the model's joint order.
"""

import math

from hypothesis import given
from hypothesis import settings
import hypothesis.strategies as st
import numpy as np
import pytest

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from manip_dynamics import Friction
from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import InvalidParameterError

NAMES = ('j1', 'j2', 'j3')


def sign(x):
    """Return -1, 0 or 1: the sign of a real number, with sign(0) = 0."""
    return (x > 0.0) - (x < 0.0)


def test_viscous_friction_is_proportional_to_velocity():
    """With F_s = 0 the torque is F_v qd, joint by joint."""
    friction = Friction([0.5, 2.0, 0.0], [0.0, 0.0, 0.0])
    qd = np.array([-3.0, 0.25, 7.0])
    assert_allclose(friction.torques(qd), [-1.5, 0.5, 0.0], 1e-15, 'F_v qd')
    assert_allclose(friction.torques(2.0 * qd), 2.0 * friction.torques(qd), 1e-15, 'linear')


def test_coulomb_friction_uses_the_exact_sign_with_sign_of_zero_zero():
    """With sign_epsilon = 0 the Coulomb torque is F_s sign(qd): constant, 0 at rest."""
    friction = Friction([0.0] * 7, [1.5] * 7)
    qd = np.array([-4.0, -1e-12, -0.0, 0.0, 1e-300, 1e-12, 4.0])
    assert_allclose(friction.torques(qd), [-1.5, -1.5, 0.0, 0.0, 1.5, 1.5, 1.5], 0.0,
                    'F_s sign(qd)')


def test_viscous_and_coulomb_add_up():
    """Both together: F_v qd + F_s sign(qd)."""
    friction = Friction([0.5, 2.0, 1.0], [0.3, 0.0, 2.0], names=NAMES)
    qd = np.array([-2.0, 1.0, 0.0])
    assert_allclose(friction.torques(qd), [-1.3, 2.0, 0.0], 1e-15, 'F_v qd + F_s sign(qd)')


def test_tanh_smoothing_with_sign_epsilon():
    """sign_epsilon > 0 replaces sign(qd) with tanh(qd / sign_epsilon): smooth and odd."""
    eps = 0.05
    friction = Friction([0.0], [2.0], sign_epsilon=eps)
    for qd, expected in ((0.0, 0.0), (eps, 2.0 * math.tanh(1.0)), (-eps, -2.0 * math.tanh(1.0)),
                         (0.5 * eps, 2.0 * math.tanh(0.5)), (10.0, 2.0)):
        assert_allclose(friction.torques(np.array([qd])), [expected], 1e-12,
                        f'smoothed Coulomb at qd = {qd}')
    # Near rest the smoothed torque is a steep line of slope F_s / eps, not a jump.
    slope = (friction.torques(np.array([1e-7])) - friction.torques(np.array([-1e-7]))) / 2e-7
    assert_allclose(slope, [2.0 / eps], 1e-6, 'slope at qd = 0')


def test_smoothing_keeps_viscous_part_exact():
    """Smoothing only touches the Coulomb part: the viscous part stays F_v qd."""
    friction = Friction([3.0, 1.0], [0.0, 0.0], sign_epsilon=0.2)
    assert_allclose(friction.torques(np.array([0.1, -0.4])), [0.3, -0.4], 1e-15, 'F_v qd')


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 50.0), st.floats(0.0, 20.0),
                          st.floats(-1e3, 1e3, allow_subnormal=False)),
                min_size=1, max_size=8))
def test_exact_friction_matches_definition_for_any_coefficients(rows):
    """For any coefficients and velocities, tau_i = F_v,i qd_i + F_s,i sign(qd_i)."""
    viscous, coulomb, qd = (np.array(column) for column in zip(*rows))
    expected = [fv * v + fs * sign(v) for fv, fs, v in rows]
    assert_allclose(Friction(viscous, coulomb).torques(qd), expected, 1e-12, 'friction')


def test_zero_friction_is_inactive():
    """Friction.zero(n) is inactive and gives zero torque; any coefficient activates it."""
    zero = Friction.zero(4)
    assert not zero.active
    assert_allclose(zero.torques(np.array([1.0, -2.0, 3.0, 0.0])), np.zeros(4), 0.0, 'zero')
    assert Friction([0.0, 0.1], [0.0, 0.0]).active
    assert Friction([0.0, 0.0], [0.0, 0.1]).active


def test_coefficients_are_copied_and_read_only():
    """The caller's arrays are copied, and the stored coefficients cannot be changed."""
    viscous = np.array([1.0, 2.0])
    friction = Friction(viscous, [0.5, 0.5])
    viscous[0] = 100.0
    assert_allclose(friction.viscous, [1.0, 2.0], 0.0, 'viscous after the caller changed it')
    with pytest.raises(ValueError):
        friction.viscous[0] = 5.0
    with pytest.raises(ValueError):
        friction.coulomb[1] = 5.0


def test_equality_compares_every_coefficient():
    """Two frictions are equal exactly when all coefficients and sign_epsilon are equal."""
    base = Friction([1.0, 2.0], [0.5, 0.5])
    assert base == Friction(np.array([1.0, 2.0]), (0.5, 0.5))
    assert base != Friction([1.0, 2.0], [0.5, 0.6])
    assert base != Friction([1.0, 2.5], [0.5, 0.5])
    assert base != Friction([1.0, 2.0], [0.5, 0.5], sign_epsilon=0.1)
    assert 'sign_epsilon=0.0' in repr(base)


# -- in the equation of motion ------------------------------------------------------


def test_friction_term_in_compute_follows_joint_names_order():
    """compute(friction=...) adds F_v qd + F_s sign(qd) to tau, in joint_names order."""
    joints = ['panda_joint6', 'panda_joint1', 'panda_joint3', 'panda_joint2',
              'panda_joint7', 'panda_joint5', 'panda_joint4']
    model = DynamicsModel.from_robot_name('panda', joints=joints)
    viscous = np.zeros(7)
    coulomb = np.zeros(7)
    viscous[joints.index('panda_joint3')] = 4.0
    coulomb[joints.index('panda_joint7')] = 1.5
    friction = Friction(viscous, coulomb, names=model.joint_names)
    q = np.array([0.4, 0.2, -0.3, 0.1, 0.5, 0.6, -1.7])
    qd = np.array([1.0, -1.0, 0.5, 2.0, -0.25, 0.0, 3.0])
    without = model.compute(q, qd)
    terms = model.compute(q, qd, friction=friction)
    expected = np.zeros(7)
    expected[2] = 4.0 * 0.5    # panda_joint3, viscous
    expected[4] = -1.5         # panda_joint7, Coulomb with qd < 0
    assert_allclose(terms.friction, expected, 1e-15, 'friction term')
    assert_allclose(terms.tau - without.tau, expected, 1e-12, 'tau with - without friction')


def test_friction_of_the_wrong_size_in_compute_raises():
    """A Friction sized for another number of joints is refused, naming friction."""
    model = DynamicsModel.from_robot_name('ur5')
    with pytest.raises(DimensionError) as info:
        model.compute(np.zeros(6), np.ones(6), friction=Friction([0.1] * 7, [0.0] * 7))
    assert str(info.value) == 'friction: expected length 6, got 7'


# -- errors -------------------------------------------------------------------------


@pytest.mark.parametrize('which', ['viscous', 'coulomb'])
def test_wrong_length_coefficients_raise(which):
    """Coefficients of the wrong length raise DimensionError naming them and the joints."""
    good = [0.1, 0.2, 0.3]
    values = {'viscous': good, 'coulomb': good}
    values[which] = [0.1, 0.2]
    with pytest.raises(DimensionError) as info:
        Friction(values['viscous'], values['coulomb'], names=NAMES)
    assert str(info.value) == (f'friction.{which}: expected length 3 (one per joint: '
                               f"['j1', 'j2', 'j3']), got 2")


@pytest.mark.parametrize('which', ['viscous', 'coulomb'])
@pytest.mark.parametrize('bad', [-0.5, np.nan, np.inf])
def test_negative_or_non_finite_coefficient_raises(which, bad):
    """A negative, NaN or infinite coefficient raises InvalidParameterError naming the joint."""
    values = {'viscous': [0.1, 0.2, 0.3], 'coulomb': [0.1, 0.2, 0.3]}
    values[which] = [0.1, bad, 0.3]
    with pytest.raises(InvalidParameterError) as info:
        Friction(values['viscous'], values['coulomb'], names=NAMES)
    message = str(info.value)
    assert message.startswith(f'friction.{which}[1] (j2): must be finite and >= 0'), message


def test_non_numeric_coefficients_raise():
    """Coefficients that are not numbers raise InvalidParameterError naming them."""
    with pytest.raises(InvalidParameterError, match='friction.viscous: must be a list of numbers'):
        Friction(['a', 'b'], [0.0, 0.0])


@pytest.mark.parametrize('eps', [-0.1, np.nan, np.inf, 'fast'])
def test_invalid_sign_epsilon_raises(eps):
    """sign_epsilon must be a finite number >= 0."""
    with pytest.raises(InvalidParameterError) as info:
        Friction([0.1], [0.1], sign_epsilon=eps)
    assert str(info.value).startswith('friction.sign_epsilon: must be finite and >= 0')
