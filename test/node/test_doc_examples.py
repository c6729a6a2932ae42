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

"""The worked examples of the docs are what the node answers today.

Each example is recomputed with a dynamics_node in this process (its callbacks called
directly) on the scenario the page describes, and compared with the page's text; a failure
prints the text to paste.
"""

import os
import re

import numpy as np
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from manip_dynamics.node.dynamics_node import DynamicsNode
from payload_poses import messages
from payload_poses import PayloadArm
from payload_poses import SIX_POSES

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def code_block_after(page, marker):
    """Return the first fenced code block after ``marker`` in a doc page."""
    with open(os.path.join(REPO, 'doc', page), encoding='utf-8') as stream:
        text = stream.read()
    start = text.index(marker)
    return re.search(r'```\n(.*?)```', text[start:], re.S).group(1)


def panda_node(context, namespace='/'):
    """A dynamics_node on config/panda.yaml's robot whose publishers record nothing."""
    node = DynamicsNode(context=context, namespace=namespace, parameter_overrides=[
        Parameter('robot_model', value='panda')])
    for publisher in node.topics.values():
        publisher.publish = lambda msg: None
    return node


def test_the_payload_estimate_of_doc_payload(context):
    """doc/payload.md's worked example: six poses held 1 s, 1 kHz, the response's message."""
    node = panda_node(context)
    try:
        arm = PayloadArm(1.2, [0.02, -0.01, 0.08], [0.0] * 6, seed=0)
        for msg in messages(arm.tour(SIX_POSES, hold=1.0, move=1.0, rate=1000.0)):
            node._on_joint_state(msg)
        success, message = node.payload.estimate()
    finally:
        node.destroy_node()
    assert success, message
    documented = code_block_after('payload.md', 'Worked example')
    assert message.strip() == documented.strip(), f'doc/payload.md should read:\n{message}'


def minus(value, digits=2):
    """Format a number as the docs do: a true minus sign."""
    return f'{value:.{digits}f}'.replace('-', '−')


def test_the_worked_push_of_doc_external_torques(context):
    """doc/external_torques.md's worked push: the Panda at rest pressed down with 20 N from
    stamp 100.000 s, at 1 kHz after 10 samples at rest: the table and the onset line."""
    node = panda_node(context, '/push')
    out = {}
    for topic, publisher in node.outputs.publishers.items():
        publisher.publish = lambda msg, t=topic: out.__setitem__(t, msg)
        if topic in ('~/estimated_external_torques', '~/estimated_wrench', '~/contact'):
            publisher.get_subscription_count = lambda: 1
    warnings = []
    node.log.logger = type('Log', (), {'warning': lambda self, text: warnings.append(text),
                                       '__getattr__': lambda self, name: print})()
    try:
        node.set_parameters([Parameter('contact.torque_thresholds', value=[3.0] * 7)])
        model = node.server.served.model
        q = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785])
        g = model.gravity_torques(q)
        push = model.jacobian(q).T @ np.array([0.0, 0.0, -20.0, 0.0, 0.0, 0.0])
        rows = []
        for k in range(-10, 100):
            msg = JointState(name=list(model.joint_names), position=list(q),
                             velocity=[0.0] * 7, effort=list(g + (push if k >= 0 else 0.0)))
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(
                100_000_000_000 + k * 1_000_000, 1_000_000_000)
            node.outputs.refresh()
            out.clear()
            node._on_joint_state(msg)
            if k + 1 in (1, 10, 20, 60, 100):
                e = out['~/estimated_external_torques'].effort
                force = out['~/estimated_wrench'].wrench.force.z
                rows.append((k + 1, e[1], e[3], out['~/contact'].data, force))
    finally:
        node.destroy_node()
    with open(os.path.join(REPO, 'doc', 'external_torques.md'), encoding='utf-8') as stream:
        text = stream.read()
    jth = ', '.join('0' if abs(v) < 5e-3 else minus(v) for v in push)
    assert f'`Jᵀ h_e = [{jth}]` N·m' in text, f'Jᵀ h_e = [{jth}]'
    for n, e2, e4, contact, force in rows:
        row = re.search(rf'^\| {n}(st|th) \(100\.{n - 1:03d} s[^|]*\| (.*) \|$', text, re.M)
        assert row, f'doc/external_torques.md has no row for the {n}th sample'
        expected = (f'{minus(e2)} | {minus(e4)} | {str(contact).lower()} | '
                    f'{minus(force)} N')
        assert row.group(2) == expected, f'{n}th sample: the row should read | {expected} |'
    onset = [w for w in warnings if w.startswith('contact #1')]
    assert onset, warnings
    line = onset[0]
    assert line in text.replace('[WARN] [...] [dynamics_node]: ', ''), \
        f'the onset line should read: {line}'
