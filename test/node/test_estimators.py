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

"""The external-torque estimators behind one protocol (node/estimators.py), without ROS.

The schema offers exactly the registered estimators; each one follows the protocol the
node calls (configure, update into a buffer, restart, reset, status); the observer skips
repeated and older stamps and restarts only when the stamps keep going back.
"""

import types

import numpy as np
import pytest

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from manip_dynamics.core.friction import Friction
from manip_dynamics.node.estimators import ESTIMATORS
from manip_dynamics.node.estimators import ObserverEstimator
from manip_dynamics.node.schema import Schema

PARAMS = types.SimpleNamespace(observer_gain=50.0, joint_state_timeout=0.5)


def test_the_schema_offers_exactly_the_registered_estimators():
    """external_torque_estimator's one_of list is the registry's names."""
    spec = Schema().spec('external_torque_estimator')
    assert set(spec.validator('one_of<>')[0]) == set(ESTIMATORS)
    assert spec.default in ESTIMATORS


@pytest.fixture(scope='module')
def held():
    """Terms of the Panda held still at a pose, and tau_meas with 5 N·m on joint 2."""
    model = DynamicsModel.from_robot_name('panda')
    q = np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.7, 0.5])
    terms = model.compute(q, np.zeros(7), friction=Friction.zero(7))
    external = np.zeros(7)
    external[1] = 5.0
    return terms, terms.tau + external, external


@pytest.mark.parametrize('name', sorted(ESTIMATORS))
def test_every_estimator_follows_the_protocol(held, name):
    """configure, update into the caller's buffer, restart, reset (a phrase), status."""
    terms, tau_meas, external = held
    estimator = ESTIMATORS[name](7)
    assert estimator.name == name
    estimator.configure(PARAMS)
    out = np.full(7, np.nan)
    for k in range(200):
        estimator.update(0.001 * k, terms, tau_meas, out)
    assert np.isfinite(out).all()
    assert_allclose(out, external, 1e-3, f'{name}: the held push after 0.2 s')
    estimator.restart('model')
    phrase = estimator.reset()
    assert isinstance(phrase, str) and phrase
    estimator.update(0.3, terms, tau_meas, out)
    assert_allclose(out, np.zeros(7), 1e-12, f'{name}: the tare zeroes the estimate')
    assert isinstance(estimator.status(), dict) and estimator.status()


def test_the_observer_skips_repeated_and_older_stamps_and_restarts_on_a_reset_clock(held):
    """Equal or older stamps keep the estimate; OLDER_LIMIT older ones in a row restart."""
    terms, tau_meas, _ = held
    observer = ObserverEstimator(7)
    observer.configure(PARAMS)
    out = np.zeros(7)
    for k in range(50):
        observer.update(10.0 + 0.001 * k, terms, tau_meas, out)
    before = out.copy()
    observer.update(10.049, terms, tau_meas, out)
    assert observer.last_skip == 'same_stamp' and observer.last_restart is None
    observer.update(10.0, terms, tau_meas, out)
    assert observer.last_skip == 'older_stamp'
    assert_allclose(out, before, 0.0, 'skipped samples keep the estimate')
    observer.update(10.050, terms, tau_meas, out)
    assert observer.last_skip is None and observer.last_restart is None
    for k in range(ObserverEstimator.OLDER_LIMIT):
        observer.update(1.0 + 0.001 * k, terms, tau_meas, out)
    assert observer.last_restart == 'stamp', 'a clock reset restarts the observer'
    assert not out.any()
