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

"""Only the terms asked for: every TermPlan gives the full computation's numbers.

compute_into with a plan fills the planned terms with the same values as compute()
(to 1e-12; tau by one RNEA pass instead of the sum of B qdd, C qd and g), leaves the
others untouched, and runs only the Pinocchio passes the plan needs.
"""

import itertools
from unittest import mock

import numpy as np
import pinocchio as pin
import pytest

from checks import assert_allclose
from checks import planar_arm_urdf
from checks import PLANAR_GRAVITY
from manip_dynamics import DynamicsModel
from manip_dynamics import DynamicsTerms
from manip_dynamics import Friction
from manip_dynamics.core import terms as terms_module
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.terms import TERM_NAMES
from manip_dynamics.core.terms import TermPlan

ARRAY_TERMS = ('B', 'C', 'g', 'coriolis', 'friction', 'tau')
PLANS = [frozenset(p) for p in (
    {'tau'}, {'B'}, {'C'}, {'g'}, {'coriolis'}, {'friction'}, {'kinetic'}, {'potential'},
    {'J'}, {'tau', 'g'}, {'tau', 'B'}, {'tau', 'C'}, {'tau', 'J'}, {'kinetic', 'potential'},
    {'tau', 'B', 'C'}, set(TERM_NAMES) - {'J'}, set(TERM_NAMES))]


def models():
    """The Panda, the UR5 with a shuffled joint order, and the planar arm."""
    ur5 = DynamicsModel.from_robot_name('ur5')
    shuffled = list(ur5.joint_names)[::-1]
    return [DynamicsModel.from_robot_name('panda', armature=[0.1] * 7),
            DynamicsModel.from_robot_name('ur5', joints=shuffled),
            DynamicsModel.from_urdf(planar_arm_urdf(), gravity=PLANAR_GRAVITY)]


@pytest.fixture(scope='module', params=range(3), ids=['panda', 'ur5_shuffled', 'planar'])
def model(request):
    """One of :func:`models`."""
    return models()[request.param]


def sentinel(n):
    """DynamicsTerms whose arrays hold NaN: what a plan leaves out stays NaN."""
    out = DynamicsTerms.empty(n)
    for name in ARRAY_TERMS:
        getattr(out, name).fill(np.nan)
    out.kinetic = out.potential = np.nan
    return out


def states(model, count=4, seed=0):
    """Random (q, qd, qdd, h_e or None) within +-1.2 rad, half of them with a wrench."""
    rng = np.random.default_rng(seed)
    n = model.n
    return [(rng.uniform(-1.2, 1.2, n), rng.normal(0, 1, n), rng.normal(0, 2, n),
             rng.normal(0, 5, 6) if k % 2 else None) for k in range(count)]


@pytest.mark.parametrize('wanted', PLANS, ids=lambda p: '+'.join(sorted(p)))
def test_planned_terms_equal_the_full_computation(model, wanted):
    """Each planned term equals compute()'s to 1e-12; the unplanned ones are untouched."""
    friction = Friction(np.full(model.n, 0.3), np.full(model.n, 0.5), names=model.joint_names)
    plan = TermPlan(wanted)
    for q, qd, qdd, h in states(model):
        frame = model.end_effector_frame if h is not None else None
        full = model.compute(q, qd, qdd, h, frame, friction)
        out = model.compute_into(sentinel(model.n), q, qd, qdd, h, frame, friction, plan)
        computed = {'B': plan.B, 'C': plan.C, 'g': plan.g, 'coriolis': plan.coriolis,
                    'friction': plan.friction, 'tau': plan.tau}
        for name in ARRAY_TERMS:
            value = getattr(out, name)
            if computed[name]:
                scale = 1.0 + np.abs(getattr(full, name)).max()
                assert_allclose(value, getattr(full, name), 1e-12 * scale,
                                f'{sorted(wanted)} {name}')
            else:
                assert np.isnan(value).all(), f'{sorted(wanted)}: {name} computed unasked'
        for name, planned in (('kinetic', plan.kinetic), ('potential', plan.potential)):
            if planned:
                assert abs(getattr(out, name) - getattr(full, name)) <= \
                    1e-12 * (1.0 + abs(getattr(full, name))), name
            else:
                assert np.isnan(getattr(out, name)), f'{name} computed unasked'
        # always written: the state, the applied wrench and J^T h_e
        assert_allclose(out.q, full.q, 0.0, 'q')
        assert_allclose(out.qd, full.qd, 0.0, 'qd')
        assert_allclose(out.external, full.external, 1e-12, 'external')
        assert_allclose(out.h_e, full.h_e, 0.0, 'h_e')
        if plan.J or h is not None:
            assert_allclose(out.J, model.jacobian(q), 1e-12, 'J')
        else:
            assert out.J is None


def test_the_full_plan_is_compute_bit_for_bit(model):
    """With every term planned, tau is summed as compute() sums it: identical values."""
    friction = Friction(np.full(model.n, 0.2), np.full(model.n, 0.1), 0.05)
    plan = TermPlan(set(TERM_NAMES) - {'J'})
    for q, qd, qdd, h in states(model, seed=1):
        full = model.compute(q, qd, qdd, h, None, friction)
        out = model.compute_into(DynamicsTerms.empty(model.n), q, qd, qdd, h, None, friction,
                                 plan)
        for name in ARRAY_TERMS:
            np.testing.assert_array_equal(getattr(out, name), getattr(full, name), name)


def test_tau_alone_is_one_rnea_pass_and_friction_and_wrench(model):
    """Only tau planned: no crba, Coriolis matrix, gravity or energy pass runs."""
    calls = []

    class Counting:
        def __getattr__(self, name):
            fn = getattr(pin, name)
            if callable(fn):
                def counted(*args, **kwargs):
                    calls.append(name)
                    return fn(*args, **kwargs)
                return counted
            return fn
    q, qd, qdd, h = states(model, 1, seed=2)[0]
    out = DynamicsTerms.empty(model.n)
    with mock.patch.object(terms_module, 'pin', Counting()):
        model.compute_into(out, q, qd, qdd, None, None, None, TermPlan({'tau'}))
    assert calls == ['rnea'], calls
    calls.clear()
    with mock.patch.object(terms_module, 'pin', Counting()):
        model.compute_into(out, q, qd, qdd, None, None, None, TermPlan(set(TERM_NAMES)))
    assert sorted(calls) == sorted(['crba', 'computeCoriolisMatrix',
                                    'computeGeneralizedGravity', 'computePotentialEnergy']), \
        calls


def test_prerequisites_are_planned():
    """The kinetic energy plans B; C qd plans C; tau is summed only when B and C are there."""
    assert TermPlan({'kinetic'}).B
    assert TermPlan({'coriolis'}).C
    assert not TermPlan({'tau'}).summed
    assert not TermPlan({'tau', 'B'}).summed
    summed = TermPlan({'tau', 'B', 'C'})
    assert summed.summed and summed.g and summed.coriolis
    assert TermPlan({'friction'}).friction and not TermPlan({'B'}).friction
    assert TermPlan({'tau'}) == TermPlan(['tau']) and hash(TermPlan({'tau'})) == \
        hash(TermPlan(('tau',)))
    with pytest.raises(InvalidParameterError, match='Bdot'):
        TermPlan({'Bdot'})


def test_every_term_name_is_some_output_of_a_plan():
    """Each of TERM_NAMES switches something on (no dead names; J^T h_e is always on)."""
    flags = ('B', 'C', 'g', 'coriolis', 'friction', 'tau', 'kinetic', 'potential', 'J')
    for name in set(TERM_NAMES) - {'external'}:
        plan = TermPlan({name})
        assert any(getattr(plan, f) for f in flags), name
    for a, b in itertools.combinations(set(TERM_NAMES) - {'external'}, 2):
        assert TermPlan({a}) != TermPlan({b})


def test_one_joint_matrices_keep_their_shapes():
    """One joint: J is 6 x 1 (eigenpy returns a 6 x 1 matrix as a vector), B and C 1 x 1."""
    model = DynamicsModel.from_robot_name('panda', joints=['panda_joint1'])
    q = np.array([0.4])
    assert model.jacobian(q).shape == (6, 1)
    terms = model.compute(q, np.array([0.3]), h_e=np.array([0.0, 5.0, 0.0, 0.0, 0.0, 0.0]))
    assert terms.B.shape == (1, 1) and terms.C.shape == (1, 1)
    # J^T h_e with the 6 x 1 Jacobian: the force along y at the hand turns joint 1.
    assert_allclose(terms.external, model.jacobian(q).T @ [0.0, 5.0, 0.0, 0.0, 0.0, 0.0],
                    atol=1e-12)
