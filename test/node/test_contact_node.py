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

"""External torques, ~/contact and ~/reset_estimator of the node, against closed forms.

The "robot" holds still at a pose measuring g(q) + J^T h_e + a model error (efforts made
with the core), so each estimate has a closed form: inverse dynamics is exactly that
residual, the momentum observer its first-order step response from its last restart.
The reset service, a runtime switch of the estimator and of observer_gain, ~/contact,
the contact WARN line and /diagnostics are checked against those. In-process
(test/node/inprocess.py).
"""

import math

import numpy as np
from std_srvs.srv import Trigger

from checks import assert_allclose
from inprocess import InProcessNode
from manip_dynamics import DynamicsModel
from ros_harness import joint_state

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
Q = np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.7, 0.5])
H = np.array([4.0, -2.0, -20.0, 0.3, 0.1, 0.5])
ERROR = np.linspace(-0.5, 0.7, 7)   # a model error the tare removes [N·m]


def start(context, extras, **parameters):
    """A Panda node, ``extras`` (output names) subscribed."""
    values = {'robot_model': 'panda', 'joint_state_timeout': 5.0}
    values.update(parameters)
    return InProcessNode(context, subscribed=extras, **values)


def send(node, effort, t):
    """Run one held sample stamped t [s]; return its ~/estimated_external_torques."""
    sec = math.floor(t)
    out = node.sample(joint_state(PANDA, Q, np.zeros(7), effort,
                                  stamp=(int(sec), int(round((t - sec) * 1e9)))))
    return np.array(out['~/estimated_external_torques'].effort)


def reset(node):
    """Call ~/reset_estimator; return the response."""
    return node.call('~/reset_estimator', Trigger.Request())


def step(t, t0, gain, value):
    """The first-order step response (1 - exp(-K (t - t0))) value."""
    return -math.expm1(-gain * (t - t0)) * value


def test_reset_service_and_runtime_estimator_and_gain(context):
    """Tare of inverse dynamics, switch to the observer and a new gain, observer reset."""
    node = start(context, ('~/estimated_external_torques', '~/contact'),
                 external_torque_estimator='inverse_dynamics',
                 contact__torque_thresholds=[3.0] * 7)
    log = node.record_log()
    try:
        core = DynamicsModel.from_robot_name('panda')
        g = core.gravity_torques(Q)
        ext = core.jacobian(Q).T @ H
        assert np.abs(ext).max() > 6.0
        assert_allclose(send(node, g + ERROR, 100.0), ERROR, 1e-9, 'the model error')
        response = reset(node)
        assert response.success, response.message
        assert response.message.startswith('external torques: inverse-dynamics'), \
            response.message
        assert_allclose(send(node, g + ERROR, 100.01), np.zeros(7), 1e-9, 'after the tare')
        node.published.clear()
        assert_allclose(send(node, g + ERROR + ext, 100.02), ext, 1e-9, 'a push, tared')
        assert dict(node.published)['~/contact'].data, '~/contact is not true'
        results = node.set_parameters(external_torque_estimator='momentum_observer',
                                      observer_gain=20.0)
        assert all(r.successful for r in results), [r.reason for r in results]
        assert_allclose(send(node, g + ERROR + ext, 100.03), np.zeros(7), 1e-9,
                        'the observer starts afresh')
        for t in (100.04, 100.05, 100.07):
            assert_allclose(send(node, g + ERROR + ext, t),
                            step(t, 100.03, 20.0, ERROR + ext), 1e-9, f'observer at {t}')
        response = reset(node)
        assert response.success and 'momentum observer restarts' in response.message
        assert_allclose(send(node, g + ERROR + ext, 100.08), np.zeros(7), 1e-9,
                        'observer reset')
        assert_allclose(send(node, g + ERROR + ext, 100.1),
                        step(100.1, 100.08, 20.0, ERROR + ext), 1e-9, 'after the reset')
        assert log.has('contact #1'), log.lines
    finally:
        node.close()


def status(node, name):
    """Return the values of the /diagnostics status ending in ``name`` now."""
    for s in node.diagnostics().status:
        if s.name.endswith(name):
            return {v.key: v.value for v in s.values}
    raise AssertionError(f'no status {name}')


def test_contact_is_detected_with_nobody_listening(context):
    """Thresholds set, no subscriber to the estimates: WARN line and /diagnostics count."""
    node = start(context, (), contact__torque_thresholds=[3.0] * 7)
    log = node.record_log()
    try:
        core = DynamicsModel.from_robot_name('panda')
        tau = core.gravity_torques(Q) + core.jacobian(Q).T @ H
        for k in range(60):   # 60 ms of pushing: 95 % of the step at K_O = 50 1/s
            out = node.sample(joint_state(PANDA, Q, np.zeros(7), tau, stamp=(200, k * 10**6)))
            assert set(out) == {'~/torques'}, 'published what nobody listens to'
        values = status(node, ': external torques')
        assert values['contact_count'] == '1', values
        assert values['in_contact'] == 'True' and values['contact_detection'] == 'on'
        assert values['last_onset_joints'] == 'panda_joint2, panda_joint4', values
        assert 200.0 < float(values['last_onset_stamp']) < 200.06
        assert log.has('contact #1'), log.lines
    finally:
        node.close()
