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

"""External torques, ~/contact and ~/reset_estimator of a real node over real DDS.

The "robot" holds still at a pose measuring g(q) + J^T h_e + a model error (efforts made
with the core), so each estimate has a closed form: inverse dynamics is exactly that
residual, the momentum observer its first-order step response from its last restart.
The reset service, a runtime switch of the estimator and of observer_gain, ~/contact,
the contact WARN line and /diagnostics are checked against those.
"""

import math

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from ros_harness import joint_state
from ros_harness import Session
from ros_harness import topic

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
Q = np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.7, 0.5])
H = np.array([4.0, -2.0, -20.0, 0.3, 0.1, 0.5])
ERROR = np.linspace(-0.5, 0.7, 7)   # a model error the tare removes [N·m]


def start(namespace, extras, **parameters):
    """Start a Panda node, the probe also subscribed to ``extras`` ((name, type), ...)."""
    values = {'robot_model': 'panda', 'joint_state_timeout': 5.0}
    values.update(parameters)
    session = Session(values, namespace=namespace)
    for name, msg_type in extras:
        session.probe.subscribe(topic(name, session.ns) if name[0] != '/' else name, msg_type)
    session.probe.wait_matched(session.node)
    return session


def send(session, effort, t):
    """Publish one held sample stamped t [s]; return its ~/estimated_external_torques."""
    sec = math.floor(t)
    stamp = (int(sec), int(round((t - sec) * 1e9)))
    session.exchange(joint_state(PANDA, Q, np.zeros(7), effort, stamp=stamp))

    def estimate():
        return [m for m in session.outputs('estimated_external_torques')
                if (m.header.stamp.sec, m.header.stamp.nanosec) == stamp]
    session.probe.spin_until(estimate, 10.0, '~/estimated_external_torques', session.node)
    return np.array(estimate()[-1].effort)


def reset(session):
    """Call ~/reset_estimator; return the response."""
    return session.call(session.service(Trigger, 'reset_estimator'), Trigger.Request())


def step(t, t0, gain, value):
    """The first-order step response (1 - exp(-K (t - t0))) value."""
    return -math.expm1(-gain * (t - t0)) * value


def test_reset_service_and_runtime_estimator_and_gain():
    """Tare of inverse dynamics, switch to the observer and a new gain, observer reset."""
    session = start('reset', (('estimated_external_torques', JointState), ('contact', Bool)),
                    external_torque_estimator='inverse_dynamics',
                    contact={'torque_thresholds': [3.0] * 7})
    try:
        core = DynamicsModel.from_robot_name('panda')
        g = core.gravity_torques(Q)
        ext = core.jacobian(Q).T @ H
        assert np.abs(ext).max() > 6.0
        session.publish_until_output(joint_state(PANDA, Q, np.zeros(7), g + ERROR))
        assert_allclose(send(session, g + ERROR, 100.0), ERROR, 1e-9, 'the model error')
        response = reset(session)
        assert response.success, response.message
        assert response.message.startswith('external torques: inverse-dynamics'), \
            response.message
        assert_allclose(send(session, g + ERROR, 100.01), np.zeros(7), 1e-9, 'after the tare')
        assert_allclose(send(session, g + ERROR + ext, 100.02), ext, 1e-9, 'a push, tared')
        session.probe.spin_until(lambda: any(m.data for m in session.outputs('contact')),
                                 10.0, '~/contact true', session.node)
        results = session.set_parameters(external_torque_estimator='momentum_observer',
                                         observer_gain=20.0)
        assert all(r.successful for r in results), [r.reason for r in results]
        assert_allclose(send(session, g + ERROR + ext, 100.03), np.zeros(7), 1e-9,
                        'the observer starts afresh')
        for t in (100.04, 100.05, 100.07):
            assert_allclose(send(session, g + ERROR + ext, t),
                            step(t, 100.03, 20.0, ERROR + ext), 1e-9, f'observer at {t}')
        response = reset(session)
        assert response.success and 'momentum observer restarts' in response.message
        assert_allclose(send(session, g + ERROR + ext, 100.08), np.zeros(7), 1e-9,
                        'observer reset')
        assert_allclose(send(session, g + ERROR + ext, 100.1),
                        step(100.1, 100.08, 20.0, ERROR + ext), 1e-9, 'after the reset')
        assert 'contact #1' in session.node.output()
    finally:
        assert session.close() == 0, session.node.output()


def status(session, name):
    """Return the values of the latest /diagnostics status ending in ``name``, or None."""
    for msg in reversed(session.probe.received['/diagnostics']):
        for s in msg.status:
            if s.name.endswith(name):
                return {v.key: v.value for v in s.values}
    return None


def test_contact_is_detected_with_nobody_listening():
    """Thresholds set, no subscriber to the estimates: WARN line and /diagnostics count."""
    session = start('listening', (('/diagnostics', DiagnosticArray),),
                    contact={'torque_thresholds': [3.0] * 7}, diagnostics_period=0.1)
    try:
        core = DynamicsModel.from_robot_name('panda')
        g = core.gravity_torques(Q)
        tau = g + core.jacobian(Q).T @ H
        session.publish_until_output(joint_state(PANDA, Q, np.zeros(7), g))
        for k in range(60):   # 60 ms of pushing: 95 % of the step at K_O = 50 1/s
            session.exchange(joint_state(PANDA, Q, np.zeros(7), tau, stamp=(200, k * 10**6)))

        def counted():
            values = status(session, ': external torques')
            return values is not None and values['contact_count'] == '1'
        session.probe.spin_until(counted, 10.0, 'contact_count 1 on /diagnostics', session.node)
        values = status(session, ': external torques')
        assert values['in_contact'] == 'True' and values['contact_detection'] == 'on'
        assert values['last_onset_joints'] == 'panda_joint2, panda_joint4', values
        assert 200.0 < float(values['last_onset_stamp']) < 200.06
        assert 'contact #1' in session.node.output()
    finally:
        assert session.close() == 0, session.node.output()
