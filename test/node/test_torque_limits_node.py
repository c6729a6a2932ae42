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

"""The URDF's effort limits over DDS: /diagnostics ratios, warnings, clamping, capacity.

The limits are read from the URDF's XML here; the torques from Pinocchio alone (a
reference model without manip_dynamics); the capacity by bisection on a point mass
welded to the hand (test/checks.py), against ~/payload_capacity.
"""

import math
import xml.etree.ElementTree as ElementTree

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
import pinocchio as pin
from std_msgs.msg import Float64

from checks import bisected_capacity
from checks import PANDA_ARM
from checks import reference_model_from_urdf
from checks import welded_urdf
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from ros_harness import joint_state
from ros_harness import Session
from ros_harness import topic

PANDA = list(PANDA_ARM)
URDF = urdf_from_file(urdf_path_from_robot_name('panda'))
LIMITS = np.array([float(j.find('limit').get('effort'))
                   for name in PANDA for j in ElementTree.fromstring(URDF).findall('joint')
                   if j.get('name') == name])
#: Outstretched: a heavy payload at the hand takes joints 2 and 4 over their limits.
REACH = np.array([0.0, 0.9, 0.0, -0.4, 0.0, 1.4, 0.0])
HEAVY = 40.0


def start(namespace, **parameters):
    """Start a Panda node with a fast /diagnostics, subscribed to it and the capacity."""
    values = {'robot_model': 'panda', 'diagnostics_period': 0.2}
    values.update(parameters)
    session = Session(values, namespace=namespace)
    session.probe.subscribe('/diagnostics', DiagnosticArray)
    session.probe.subscribe(topic('payload_capacity', session.ns), Float64)
    session.probe.wait_matched(session.node)
    return session


def tau_reference(q, qd, mass=0.0):
    """tau = rnea(q, qd, 0) of the Panda (with a point mass at the hand), Pinocchio alone."""
    urdf = welded_urdf(URDF, 'panda_hand', mass, (0, 0, 0), (0,) * 6) if mass else URDF
    model = reference_model_from_urdf(urdf, PANDA)
    return pin.rnea(model, model.createData(), q, qd, np.zeros(len(q))).copy()


def limits_status(session, condition, what):
    """Wait for a '<node>: effort limits' status satisfying condition(values, status)."""
    name = f'{session.ns}: effort limits'

    def found():
        for msg in session.probe.received['/diagnostics']:
            for status in msg.status:
                if status.name == name:
                    values = {kv.key: kv.value for kv in status.values}
                    if condition(values, status):
                        return status
        return None
    session.probe.spin_until(found, 10.0, what, session.node)
    return found()


def ratios(values):
    """The per-joint limit ratios of a status, or None before a sample."""
    text = [values[f'limit_ratio.{j}'] for j in PANDA]
    return None if '' in text else np.array([float(t) for t in text])


def test_diagnostics_report_limits_and_ratios_and_warn_over_a_limit():
    """Limits as in the XML; |tau| / limit of the latest sample; WARN when over a limit."""
    session = start('ratios')
    try:
        q = np.array([0.3, -0.6, 0.2, -2.1, 0.4, 1.7, -0.3])
        qd = np.array([0.5, -0.4, 0.6, 0.3, -0.8, 1.0, 1.2])
        session.publish_until_output(joint_state(PANDA, q, qd))
        session.exchange(joint_state(PANDA, q, qd, stamp=(5, 0)))
        expected = np.abs(tau_reference(q, qd)) / LIMITS
        session.probe.received['/diagnostics'].clear()
        status = limits_status(
            session, lambda v, s: ratios(v) is not None and np.allclose(
                ratios(v), expected, rtol=1e-5, atol=1e-9), 'the ratios of the sample')
        values = {kv.key: kv.value for kv in status.values}
        assert [float(values[f'effort_limit.{j}']) for j in PANDA] == list(LIMITS)
        assert status.level == DiagnosticStatus.OK, status.message
        assert values['samples_over_limit'] == '0'
        assert all(r.successful for r in session.set_parameters(payload__mass=HEAVY))
        tau = tau_reference(REACH, np.zeros(7), HEAVY)
        assert (np.abs(tau) > LIMITS).any(), 'the test pose must exceed a limit'
        session.exchange(joint_state(PANDA, REACH, np.zeros(7), stamp=(6, 0)))
        session.probe.received['/diagnostics'].clear()
        status = limits_status(session, lambda v, s: s.level == DiagnosticStatus.WARN,
                               'a WARN status')
        values = {kv.key: kv.value for kv in status.values}
        assert int(values['samples_over_limit']) >= 1
        np.testing.assert_allclose(ratios(values), np.abs(tau) / LIMITS, rtol=1e-5)
        session.probe.spin_until(
            lambda: 'modelled torque over the URDF effort limit: panda_joint' in
            session.node.output(), 10.0, 'the warning', session.node)
    finally:
        assert session.close() == 0, session.node.output()


def test_clamping_effort_command_to_the_limits():
    """command_clamp_to_limits clips each joint to +-limit (command order), and counts."""
    order = PANDA[::-1]
    session = start('clamp', command_joints=order, payload={'mass': HEAVY})
    try:
        tau = tau_reference(REACH, np.zeros(7), HEAVY)
        index = [PANDA.index(j) for j in order]
        session.publish_until_output(joint_state(PANDA, REACH, np.zeros(7)))
        out = session.exchange(joint_state(PANDA, REACH, np.zeros(7), stamp=(1, 0)))
        np.testing.assert_allclose(out['effort_command'].data, tau[index], atol=1e-8)
        assert all(r.successful for r in session.set_parameters(
            command_clamp_to_limits=True))
        for k in range(3):
            out = session.exchange(joint_state(PANDA, REACH, np.zeros(7), stamp=(2, k)))
            np.testing.assert_allclose(out['effort_command'].data,
                                       np.clip(tau, -LIMITS, LIMITS)[index], atol=1e-8)
            np.testing.assert_allclose(out['torques'].effort, tau, atol=1e-8)  # unclamped
        session.probe.received['/diagnostics'].clear()
        status = limits_status(session, lambda v, s: True, 'a status')
        values = {kv.key: kv.value for kv in status.values}
        assert values['clamp_to_limits'] == 'True'
        assert values['clamped_samples'] == '3', values
        # within the limits nothing is clamped or counted
        light = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
        assert all(r.successful for r in session.set_parameters(payload__mass=0.0))
        out = session.exchange(joint_state(PANDA, light, np.zeros(7), stamp=(3, 0)))
        np.testing.assert_allclose(out['effort_command'].data,
                                   tau_reference(light, np.zeros(7))[index], atol=1e-8)
        session.probe.received['/diagnostics'].clear()
        status = limits_status(session, lambda v, s: True, 'a status')
        assert {kv.key: kv.value for kv in status.values}['clamped_samples'] == '3'
    finally:
        assert session.close() == 0, session.node.output()


def test_payload_capacity_matches_bisection_on_a_welded_point_mass():
    """~/payload_capacity at several poses, without and with a configured payload."""
    session = start('capacity')
    try:
        rng = np.random.default_rng(21)
        session.publish_until_output(joint_state(PANDA, REACH, np.zeros(7)))
        poses = [REACH] + [rng.uniform([-2.0, -1.2, -2.0, -2.8, -2.0, 0.2, -2.0],
                                       [2.0, 1.2, 2.0, -0.5, 2.0, 3.0, 2.0]) for _ in range(3)]
        for configured in (0.0, 1.0):
            if configured:
                assert all(r.successful for r in session.set_parameters(
                    payload__mass=configured))
            for k, q in enumerate(poses):
                expected = bisected_capacity(URDF, PANDA, 'panda_hand', LIMITS, q) - configured
                assert expected > 0.0
                capacity = session.outputs('payload_capacity')
                session.exchange(joint_state(PANDA, q, np.zeros(7), stamp=(10, k)))
                session.probe.spin_until(
                    lambda: capacity and math.isclose(capacity[-1].data, expected,
                                                      rel_tol=1e-7),
                    10.0, f'~/payload_capacity {expected} kg at {q}', session.node)
    finally:
        assert session.close() == 0, session.node.output()
