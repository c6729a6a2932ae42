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


"""Physically consistent parameters: the pseudo-inertia test and the SDP."""

import cvxpy as cp
import numpy as np
import pytest

from checks import assert_allclose
from identification_data import arm
from identification_data import PANDA
from manip_dynamics.identification import consistent
from manip_dynamics.identification.base import base_parameters
from manip_dynamics.identification.base import random_states
from manip_dynamics.identification.errors import IdentificationError
from manip_dynamics.identification.pipeline import regressor_of
from manip_dynamics.identification.regressor import Regressor
from manip_dynamics.node.config import load_config


def body(mass, com, moments, rotation=np.eye(3)):
    """Ten parameters (about the frame origin) of a body given at its CoM."""
    c = np.asarray(com, dtype=float)
    at_com = rotation @ np.diag(moments) @ rotation.T
    inertia = at_com + mass * (c @ c * np.eye(3) - np.outer(c, c))
    return np.array([mass, *(mass * c), inertia[0, 0], inertia[0, 1], inertia[1, 1],
                     inertia[0, 2], inertia[1, 2], inertia[2, 2]])


@pytest.mark.parametrize('moments, ok', [((0.1, 0.2, 0.25), True), ((0.1, 0.1, 0.25), False),
                                         ((-0.01, 0.2, 0.2), False), ((0.1, 0.2, 0.31), False)])
def test_pseudo_inertia_is_positive_definite_exactly_for_consistent_bodies(moments, ok):
    """J > 0 <=> mass > 0, inertia at the CoM > 0, strict triangle inequalities."""
    rotation = np.linalg.qr(np.random.default_rng(0).standard_normal((3, 3)))[0]
    params = body(2.0, (0.1, -0.05, 0.2), moments, rotation)
    assert (np.linalg.eigvalsh(consistent.pseudo_inertia(params))[0] > 0.0) == ok
    assert (not consistent.link_problems(params)) == ok
    assert consistent.link_problems(body(-1.0, (0, 0, 0), (1, 1, 1)))


@pytest.fixture(scope='module')
def exact():
    """Base parameters of the true arm with the weight of precise data."""
    nominal = load_config([PANDA])
    regressor = regressor_of(nominal)
    base = base_parameters(regressor)
    truth = arm(seed=1, noise=False)
    true = Regressor(truth.model, 0.0, truth.friction.viscous, truth.friction.coulomb)
    q, qd, qdd = random_states(regressor, 300, np.random.default_rng(2))
    W = base.columns(regressor.stack(q, qd, qdd)).reshape(-1, base.size)
    return regressor, base, true.nominal, W.T @ W / 1e-4


def test_exact_base_parameters_are_reproduced_by_consistent_links(exact):
    """theta of a consistent arm comes back, and the undetermined body 1 stays nominal."""
    regressor, base, truth, A = exact
    theta = base.of(truth)
    fit = consistent.consistent_parameters(base.K, theta, A, regressor.nominal, regressor.n)
    assert fit.status == cp.OPTIMAL
    assert_allclose(base.of(fit.pi), theta, 2e-5 * np.abs(theta).max(), 'K pi vs theta')
    for i in range(regressor.n):
        assert not consistent.link_problems(fit.pi[10 * i:10 * i + 10]), f'link {i + 1}'
    # No motion moves m_1 .. Iyz_1: the prior keeps them at the nominal link's.
    assert_allclose(fit.pi[0] / regressor.nominal[0], 1.0, 0.01, 'body 1 mass / nominal')


def test_inconsistent_base_parameters_give_consistent_links(exact):
    """A least-squares result no real arm has is projected onto consistent links."""
    regressor, base, truth, A = exact
    pi = truth.copy()
    pi[20] = -0.5  # link 3 with a negative mass: its base combinations move
    theta = base.of(pi)
    fit = consistent.consistent_parameters(base.K, theta, A, regressor.nominal, regressor.n)
    for i in range(regressor.n):
        assert not consistent.link_problems(fit.pi[10 * i:10 * i + 10]), f'link {i + 1}'
    assert fit.misfit > 1.0


def test_no_solution_is_an_error(exact, monkeypatch):
    """A solver that does not reach an optimum fails; nothing inconsistent comes back."""
    regressor, base, truth, A = exact

    def solve(self, *args, **kwargs):
        self._status = cp.INFEASIBLE

    monkeypatch.setattr(cp.Problem, 'solve', solve)
    monkeypatch.setattr(cp.Problem, 'status', property(lambda self: self._status))
    with pytest.raises(IdentificationError, match='no physically consistent fit') as info:
        consistent.consistent_parameters(base.K, base.of(truth), A, regressor.nominal,
                                         regressor.n)
    assert not info.value.input_error
