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


"""The regressor with friction and the known part, against the node's own route."""

import numpy as np
import pytest

from checks import assert_allclose
from identification_data import PANDA
from manip_dynamics.identification.regressor import Regressor
from manip_dynamics.identification.regressor import sign_model
from manip_dynamics.node.config import load_config

SHUFFLED = ['panda_joint3', 'panda_joint1', 'panda_joint7', 'panda_joint2', 'panda_joint4',
            'panda_joint6', 'panda_joint5']


def states(count, seed):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-1.5, 1.5, (count, 7)), rng.uniform(-1, 1, (count, 7)),
            rng.uniform(-3, 3, (count, 7)))


@pytest.mark.parametrize('overrides', [
    {},
    {'payload.mass': 0.9, 'payload.com': [0.01, -0.02, 0.08],
     'payload.inertia': [0.002, 0.0, 0.0, 0.003, 0.0, 0.001], 'armature': [0.3] * 7,
     'joints': SHUFFLED, 'friction.viscous': [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7],
     'friction.coulomb': [0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1], 'friction.sign_epsilon': 0.05,
     'gravity': [0.5, -0.2, -9.7]},
])
def test_regressor_times_nominal_is_the_node_torque(overrides):
    """Y pi_nominal + tau_known equals DynamicsModel.compute's tau (RNEA + friction)."""
    config = load_config([PANDA], overrides=overrides)
    friction = config.friction
    regressor = Regressor(config.model, friction.sign_epsilon, friction.viscous,
                          friction.coulomb)
    q, qd, qdd = states(20, 0)
    qd[0, 2] = 0.0  # sign(0) = 0 of the exact model
    Y = regressor.stack(q, qd, qdd)
    expected = np.array([config.model.compute(q[k], qd[k], qdd[k], friction=friction).tau
                         for k in range(20)])
    assert_allclose(regressor.torques(Y, regressor.nominal, qdd), expected, 1e-11,
                    'regressor route vs compute')


def test_payload_is_known_not_a_link():
    """The links' nominal parameters do not include a configured payload."""
    bare = Regressor(load_config([PANDA]).model)
    loaded = Regressor(load_config([PANDA], overrides={'payload.mass': 2.0}).model)
    assert_allclose(loaded.nominal, bare.nominal, 1e-12, 'links without the payload')
    assert loaded.payload[0] == pytest.approx(2.0)
    q, qd, qdd = states(3, 1)
    Y = loaded.stack(q, qd, qdd)
    assert np.abs(loaded.known(Y, qdd)).max() > 1.0


def test_sign_model():
    """The Coulomb column follows the node's sign model."""
    qd = np.array([-1.0, -0.01, 0.0, 0.01, 1.0])
    assert_allclose(sign_model(qd, 0.0), [-1, -1, 0, 1, 1], 0.0, 'exact sign')
    assert_allclose(sign_model(qd, 0.02), np.tanh(qd / 0.02), 0.0, 'tanh')


def test_column_names():
    """Columns are named per joint in joint order, links then friction."""
    regressor = Regressor(load_config([PANDA], overrides={'joints': SHUFFLED}).model)
    names = regressor.names
    assert names[:10] == ('m_1', 'mx_1', 'my_1', 'mz_1', 'Ixx_1', 'Ixy_1', 'Iyy_1', 'Ixz_1',
                          'Iyz_1', 'Izz_1')
    assert names[70:72] == ('fv_1', 'fv_2') and names[-1] == 'fc_7'
    # Body 1 is the one of the first listed joint (panda_joint3 here).
    assert regressor.nominal[0] == pytest.approx(3.228604)
