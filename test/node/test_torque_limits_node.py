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

"""The URDF's effort limits: /diagnostics ratios, warnings, clamping, payload capacity.

The limits are read from the URDF's XML here; the torques from Pinocchio alone (a
reference model without manip_dynamics); the capacity by bisection on a point mass
welded to the hand (test/checks.py), against ~/payload_capacity. In-process
(test/node/inprocess.py).
"""

import math
import xml.etree.ElementTree as ElementTree

from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
import pinocchio as pin

from checks import bisected_capacity
from checks import PANDA_ARM
from checks import reference_model_from_urdf
from checks import welded_urdf
from inprocess import InProcessNode
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from manip_dynamics.node.interface import OUTPUTS
from ros_harness import joint_state

PANDA = list(PANDA_ARM)
URDF = urdf_from_file(urdf_path_from_robot_name('panda'))
LIMITS = np.array([float(j.find('limit').get('effort'))
                   for name in PANDA for j in ElementTree.fromstring(URDF).findall('joint')
                   if j.get('name') == name])
#: Outstretched: a heavy payload at the hand takes joints 2 and 4 over their limits.
REACH = np.array([0.0, 0.9, 0.0, -0.4, 0.0, 1.4, 0.0])
HEAVY = 40.0


def start(context, **parameters):
    """A Panda node with every output subscribed."""
    values = {'robot_model': 'panda'}
    values.update(parameters)
    return InProcessNode(context, subscribed=[o.name for o in OUTPUTS], **values)


def tau_reference(q, qd, mass=0.0):
    """tau = rnea(q, qd, 0) of the Panda (with a point mass at the hand), Pinocchio alone."""
    urdf = welded_urdf(URDF, 'panda_hand', mass, (0, 0, 0), (0,) * 6) if mass else URDF
    model = reference_model_from_urdf(urdf, PANDA)
    return pin.rnea(model, model.createData(), q, qd, np.zeros(len(q))).copy()


def limits_status(node):
    """Return the '<node>: effort limits' status of /diagnostics now, and its values."""
    name = f'{node.node.get_fully_qualified_name()}: effort limits'
    status = next(s for s in node.diagnostics().status if s.name == name)
    return status, {kv.key: kv.value for kv in status.values}


def ratios(values):
    """The per-joint limit ratios of a status, or None before a sample."""
    text = [values[f'limit_ratio.{j}'] for j in PANDA]
    return None if '' in text else np.array([float(t) for t in text])


def test_diagnostics_report_limits_and_ratios_and_warn_over_a_limit(context):
    """Limits as in the XML; |tau| / limit of the latest sample; WARN when over a limit."""
    node = start(context)
    log = node.record_log()
    try:
        q = np.array([0.3, -0.6, 0.2, -2.1, 0.4, 1.7, -0.3])
        qd = np.array([0.5, -0.4, 0.6, 0.3, -0.8, 1.0, 1.2])
        node.sample(joint_state(PANDA, q, qd, stamp=(5, 0)))
        status, values = limits_status(node)
        np.testing.assert_allclose(ratios(values), np.abs(tau_reference(q, qd)) / LIMITS,
                                   rtol=1e-5, atol=1e-9)
        assert [float(values[f'effort_limit.{j}']) for j in PANDA] == list(LIMITS)
        assert status.level == DiagnosticStatus.OK, status.message
        assert values['samples_over_limit'] == '0'
        assert all(r.successful for r in node.set_parameters(payload__mass=HEAVY))
        tau = tau_reference(REACH, np.zeros(7), HEAVY)
        assert (np.abs(tau) > LIMITS).any(), 'the test pose must exceed a limit'
        node.sample(joint_state(PANDA, REACH, np.zeros(7), stamp=(6, 0)))
        status, values = limits_status(node)
        assert status.level == DiagnosticStatus.WARN, status.message
        assert int(values['samples_over_limit']) >= 1
        np.testing.assert_allclose(ratios(values), np.abs(tau) / LIMITS, rtol=1e-5)
        assert log.has('modelled torque over the URDF effort limit: panda_joint'), log.lines
    finally:
        node.close()


def test_clamping_effort_command_to_the_limits(context):
    """command_clamp_to_limits clips each joint to +-limit (command order), and counts."""
    order = PANDA[::-1]
    node = start(context, command_joints=order, payload__mass=HEAVY)
    try:
        tau = tau_reference(REACH, np.zeros(7), HEAVY)
        index = [PANDA.index(j) for j in order]
        out = node.sample(joint_state(PANDA, REACH, np.zeros(7), stamp=(1, 0)))
        np.testing.assert_allclose(out['~/effort_command'].data, tau[index], atol=1e-8)
        assert all(r.successful for r in node.set_parameters(
            command_clamp_to_limits=True))
        for k in range(3):
            out = node.sample(joint_state(PANDA, REACH, np.zeros(7), stamp=(2, k)))
            np.testing.assert_allclose(out['~/effort_command'].data,
                                       np.clip(tau, -LIMITS, LIMITS)[index], atol=1e-8)
            np.testing.assert_allclose(out['~/torques'].effort, tau, atol=1e-8)  # unclamped
        _, values = limits_status(node)
        assert values['clamp_to_limits'] == 'True'
        assert values['clamped_samples'] == '3', values
        # within the limits nothing is clamped or counted
        light = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
        assert all(r.successful for r in node.set_parameters(payload__mass=0.0))
        out = node.sample(joint_state(PANDA, light, np.zeros(7), stamp=(3, 0)))
        np.testing.assert_allclose(out['~/effort_command'].data,
                                   tau_reference(light, np.zeros(7))[index], atol=1e-8)
        _, values = limits_status(node)
        assert values['clamped_samples'] == '3', values
    finally:
        node.close()


def test_payload_capacity_matches_bisection_on_a_welded_point_mass(context):
    """~/payload_capacity at several poses, without and with a configured payload."""
    node = start(context)
    try:
        rng = np.random.default_rng(21)
        poses = [REACH] + [rng.uniform([-2.0, -1.2, -2.0, -2.8, -2.0, 0.2, -2.0],
                                       [2.0, 1.2, 2.0, -0.5, 2.0, 3.0, 2.0]) for _ in range(3)]
        for configured in (0.0, 1.0):
            if configured:
                assert all(r.successful for r in node.set_parameters(
                    payload__mass=configured))
            for k, q in enumerate(poses):
                expected = bisected_capacity(URDF, PANDA, 'panda_hand', LIMITS, q) - configured
                assert expected > 0.0
                out = node.sample(joint_state(PANDA, q, np.zeros(7), stamp=(10, k)))
                assert math.isclose(out['~/payload_capacity'].data, expected, rel_tol=1e-7), \
                    (out['~/payload_capacity'].data, expected, q)
    finally:
        node.close()
