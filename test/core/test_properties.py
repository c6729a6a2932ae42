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


"""Property-based tests of the core: identities for random valid states, clean errors else.

For random valid states (q within the joint limits, any qd, qdd and wrench) the
seed's identities hold; for random invalid inputs the core raises its own
exception type and never returns a NaN or an infinity.
"""

import functools

from hypothesis import given
from hypothesis import HealthCheck
from hypothesis import settings
from hypothesis import strategies as st
import numpy as np
import pinocchio as pin
import pytest

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from manip_dynamics import Friction
from manip_dynamics.core.errors import DynamicsError

ROBOTS = ('panda', 'ur5')
SETTINGS = settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@functools.lru_cache(maxsize=None)
def model(name):
    """Return a cached core model of an example-robot-data robot."""
    return DynamicsModel.from_robot_name(name)


@st.composite
def valid_states(draw, name):
    """Draw (q within limits, qd, qdd, h_e) for robot ``name``."""
    m = model(name)
    lower, upper = m.position_limits
    unit = draw(st.lists(st.floats(0.0, 1.0), min_size=m.n, max_size=m.n))
    q = lower + np.asarray(unit) * (upper - lower)
    finite = st.floats(-10.0, 10.0, allow_nan=False)
    qd = np.asarray(draw(st.lists(finite, min_size=m.n, max_size=m.n)))
    qdd = np.asarray(draw(st.lists(finite, min_size=m.n, max_size=m.n)))
    h = np.asarray(draw(st.lists(st.floats(-100.0, 100.0), min_size=6, max_size=6)))
    frame = draw(st.sampled_from([m.base_frame, m.end_effector_frame]))
    return q, qd, qdd, h, frame


def bdot(m, q, qd, eps=1e-6):
    """Return dB/dt = sum_k dB/dq_k qd_k by a central difference along qd."""
    return (m.inertia(q + eps * qd) - m.inertia(q - eps * qd)) / (2.0 * eps)


@pytest.mark.parametrize('name', ROBOTS)
def test_identities_hold_for_random_valid_states(name):
    """B SPD, Bdot - 2C skew, C qd = rnea - g, tau = rnea + J^T h_e, T >= 0, all finite."""
    m = model(name)
    pm = m.pinocchio_model
    data = pm.createData()

    @SETTINGS
    @given(valid_states(name))
    def check(state):
        q, qd, qdd, h, frame = state
        terms = m.compute(q, qd, qdd, h_e=h, wrench_frame=frame)
        for value in (terms.B, terms.C, terms.g, terms.tau, terms.external):
            assert np.isfinite(value).all()
        assert_allclose(terms.B, terms.B.T, 1e-12, 'B symmetric')
        assert np.linalg.eigvalsh(terms.B).min() > 0.0, 'B positive definite'
        N = bdot(m, q, qd) - 2.0 * terms.C
        scale = 1.0 + np.abs(terms.C).max()
        assert_allclose(N + N.T, np.zeros_like(N), 1e-5 * scale, 'Bdot - 2C skew')
        g = pin.rnea(pm, data, q, np.zeros(m.n), np.zeros(m.n))
        assert_allclose(terms.g, g, 1e-9, 'g = rnea(q, 0, 0)')
        assert_allclose(terms.coriolis, pin.rnea(pm, data, q, qd, np.zeros(m.n)) - g,
                        1e-9, 'C qd = rnea(q, qd, 0) - g')
        J = m.jacobian(q)
        R, _ = m.frame_placement(q, frame)
        h_base = np.r_[R @ h[:3], R @ h[3:]]
        assert_allclose(terms.tau, pin.rnea(pm, data, q, qd, qdd) + J.T @ h_base, 1e-8,
                        'tau = rnea + J^T h_e')
        assert terms.kinetic >= 0.0
    check()


def bad_vectors(n):
    """Vectors that are not a valid joint vector of length n."""
    wrong_length = st.integers(0, 3 * n).filter(lambda k: k != n).flatmap(
        lambda k: st.lists(st.floats(-1e3, 1e3), min_size=k, max_size=k))
    non_finite = st.tuples(st.integers(0, n - 1),
                           st.sampled_from([np.nan, np.inf, -np.inf])).map(
        lambda bad: [bad[1] if i == bad[0] else 0.1 for i in range(n)])
    return st.one_of(wrong_length, non_finite)


@pytest.mark.parametrize('name', ROBOTS)
def test_invalid_inputs_raise_dynamics_error(name):
    """Any invalid q, qd, qdd or wrench raises DynamicsError; nothing non-finite is returned."""
    m = model(name)
    n = m.n
    bad_wrench = st.one_of(
        st.lists(st.floats(-1.0, 1.0), max_size=12).filter(lambda v: len(v) != 6),
        st.tuples(st.integers(0, 5), st.sampled_from([np.nan, np.inf])).map(
            lambda bad: [bad[1] if i == bad[0] else 1.0 for i in range(6)]))

    @SETTINGS
    @given(st.sampled_from(['q', 'qd', 'qdd', 'h_e']), bad_vectors(n), bad_wrench)
    def check(which, vector, wrench):
        args = {'q': np.zeros(n), 'qd': np.zeros(n), 'qdd': np.zeros(n), 'h_e': None}
        args[which] = wrench if which == 'h_e' else vector
        with pytest.raises(DynamicsError):
            m.compute(**args)
    check()


@SETTINGS
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=9),
       st.floats(allow_nan=True, allow_infinity=True))
def test_invalid_friction_raises_dynamics_error(values, eps):
    """Friction built from arbitrary numbers is either valid (finite, >= 0) or refused."""
    n = 7
    try:
        friction = Friction(values, [0.0] * n if len(values) == n else values, eps,
                            names=[f'j{i}' for i in range(n)])
    except DynamicsError:
        return
    assert len(values) == n and all(np.isfinite(values)) and min(values) >= 0.0
    assert np.isfinite(eps) and eps >= 0.0
    qd = np.linspace(-1.0, 1.0, n)
    assert np.isfinite(friction.torques(qd)).all()
