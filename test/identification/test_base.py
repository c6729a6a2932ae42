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


"""Base parameters: structural, exact, and named by their combinations."""

import os

import numpy as np
import pytest

from checks import assert_allclose
from identification_data import arm
from identification_data import PANDA
from identification_data import REPO
from manip_dynamics.identification.base import base_parameters
from manip_dynamics.identification.base import combination_name
from manip_dynamics.identification.base import random_states
from manip_dynamics.identification.fit import NormalEquations
from manip_dynamics.identification.fit import weighted_least_squares
from manip_dynamics.identification.pipeline import regressor_of
from manip_dynamics.identification.regressor import Regressor
from manip_dynamics.node.config import load_config

UR5 = os.path.join(REPO, 'config', 'ur5.yaml')


@pytest.mark.parametrize('config, inertial', [(PANDA, 43), (UR5, 36)])
def test_base_regressor_reproduces_every_parameter_set(config, inertial):
    """Y_b K pi = Y pi for any pi, at states the decomposition never saw."""
    regressor = regressor_of(load_config([config]))
    base = base_parameters(regressor)
    assert base.size == inertial + 2 * regressor.n
    q, qd, qdd = random_states(regressor, 30, np.random.default_rng(99))
    Y = regressor.stack(q, qd, qdd)
    for seed in range(3):
        pi = np.random.default_rng(seed).standard_normal(regressor.size)
        full = Y @ pi
        assert_allclose(base.columns(Y) @ base.of(pi), full, 1e-9 * np.abs(full).max(),
                        f'base regressor, random pi {seed}')


def test_names_and_unidentifiable_panda():
    """The Panda's classical groups and the parameters no motion moves."""
    base = base_parameters(regressor_of(load_config([PANDA])))
    assert 'Izz_1 + Iyy_2' in base.names
    assert 'Izz_7' in base.names and 'fc_7' in base.names
    assert set(base.unidentifiable) == {'m_1', 'mx_1', 'my_1', 'mz_1', 'Ixx_1', 'Ixy_1',
                                        'Iyy_1', 'Ixz_1', 'Iyz_1', 'm_2', 'mz_2'}


def test_combination_name():
    """Coefficients of one are left out, signs kept."""
    assert combination_name([(1.0, 'Izz_1'), (1.0, 'Iyy_2'), (-0.316, 'm_3')]) == \
        'Izz_1 + Iyy_2 - 0.316 m_3'


def test_base_step_is_exact_on_noise_free_data():
    """Least squares on exact states and torques recovers K pi_true to rounding."""
    truth = arm(seed=2, noise=False)
    nominal = load_config([PANDA])
    regressor = regressor_of(nominal)
    base = base_parameters(regressor)
    true = Regressor(truth.model, truth.friction.sign_epsilon, truth.friction.viscous,
                     truth.friction.coulomb)
    q, qd, qdd = random_states(regressor, 400, np.random.default_rng(5))
    Y = regressor.stack(q, qd, qdd)
    tau = truth.torques(q, qd, qdd)
    equations = NormalEquations(regressor.n, base.size)
    equations.add(base.columns(Y), tau - regressor.known(Y, qdd))
    fit = weighted_least_squares(equations, 1e3, base.names)
    expected = base.of(true.nominal)
    assert_allclose(fit.theta, expected, 1e-9 * np.abs(expected).max(),
                    'identified vs true base parameters')
