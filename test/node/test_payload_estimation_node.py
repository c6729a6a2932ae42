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

"""~/estimate_payload: a simulated arm holds poses with a payload the node lacks.

The measured efforts in joint_states come from Pinocchio alone, on a URDF with the
payload welded to the hand (test/payload_poses.py), with sensor noise; between poses
the arm moves with its exact dynamics. The node must recover the payload to within a
few percent of its mass and millimetres of its CoM, answer with ``ros2 param set``
lines that, sent one request each as a user pasting them would, make the node carry
it, and refuse (success false, saying what is missing) when the samples cannot
determine it: too few, one orientation, all moving, no efforts, stamps that stand still.
In-process (test/node/inprocess.py): the samples go to the node's joint_states callback,
the requests to its service callbacks, thousands in well under a second.
"""

import numpy as np
from std_srvs.srv import Trigger
import yaml

from inprocess import InProcessNode
from payload_poses import ABOUT_VERTICAL
from payload_poses import messages
from payload_poses import PayloadArm
from payload_poses import SIX_POSES

TRUE_MASS, TRUE_COM = 1.2, (0.02, -0.01, 0.08)
TRUE_INERTIA = (0.004, 0.0, 0.0, 0.004, 0.0, 0.002)


def start(context, **parameters):
    """A Panda node in this process."""
    return InProcessNode(context, robot_model='panda', **parameters)


def trigger(node, name):
    """Call one of the node's Trigger services; return the response."""
    return node.call(f'~/{name}', Trigger.Request())


def arm(seed=0):
    """The simulated Panda carrying the payload the node does not know."""
    return PayloadArm(TRUE_MASS, TRUE_COM, TRUE_INERTIA, seed=seed)


def check_estimate(node, response):
    """The response and ~/estimated_payload give the true mass (2 %) and CoM (2 mm)."""
    assert response.success, response.message
    estimated = node.messages('~/estimated_payload')
    assert estimated, 'nothing published on ~/estimated_payload'
    msg = estimated[-1]
    assert msg.header.frame_id == 'panda_hand'
    i = msg.inertia
    assert abs(i.m - TRUE_MASS) <= 0.02 * TRUE_MASS, i.m
    np.testing.assert_allclose([i.com.x, i.com.y, i.com.z], TRUE_COM, atol=2e-3)
    assert [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz] == [0.0] * 6
    assert f'mass {i.m:.4f} kg' in response.message, response.message
    return msg


def paste_param_set_lines(node, text):
    """Send each `ros2 param set <node> <name> <value>` line of text as its own request."""
    lines = [line for line in text.splitlines() if line.startswith('ros2 param set')]
    assert len(lines) == 3, text
    for line in lines:
        _, _, _, name_of_node, name, value = line.split(' ', 5)
        assert name_of_node == node.node.get_fully_qualified_name(), line
        parsed = yaml.safe_load(value.strip("'"))  # what the ros2 CLI does with a value
        (result,) = node.set_parameters(**{name.replace('.', '__'): parsed})
        assert result.successful, (line, result.reason)


def test_estimate_recovers_an_unknown_payload_and_its_snippet_applies_it(context):
    """Six held orientations: mass and CoM recovered; pasting the answer configures it."""
    node = start(context)
    try:
        sent = node.feed(messages(arm().tour(SIX_POSES)))
        assert sent > 2000
        response = trigger(node, 'estimate_payload')
        msg = check_estimate(node, response)
        fqn = node.node.get_fully_qualified_name()
        assert f'ros2 param set {fqn} payload.mass' in response.message
        assert f'{fqn}:\n  ros__parameters:\n    payload: {{mass: ' in response.message
        assert node.get_parameters('payload.mass') == [0.0], 'it must not apply itself'
        again = trigger(node, 'estimate_payload')
        assert not again.success and 'too few quasi-static samples' in again.message, \
            again.message
        paste_param_set_lines(node, response.message)
        assert node.get_parameters('payload.mass')[0] == round(msg.inertia.m, 4)
        # the node now carries it: the residual of the same poses is near zero, and a
        # new estimate finds the same payload (configured + what is left: about 0)
        node.feed(messages(arm(seed=1).tour(SIX_POSES[::-1])))
        check_estimate(node, trigger(node, 'estimate_payload'))
    finally:
        node.close()


def test_estimate_adds_to_a_wrongly_configured_payload(context):
    """The result is the payload to configure: the configured one plus what is missing."""
    node = start(context, payload__mass=0.5, payload__com=[0.0, 0.03, 0.02])
    try:
        node.feed(messages(arm(seed=2).tour(SIX_POSES)))
        check_estimate(node, trigger(node, 'estimate_payload'))
    finally:
        node.close()


def test_refusals_say_what_is_missing(context):
    """Too few samples, one orientation, only motion, no efforts, no stamps: refused."""
    node = start(context)
    try:
        simulated = arm(seed=3)
        node.feed(messages(simulated.hold(SIX_POSES[0], 0.05, 200.0, 10.0)))
        response = trigger(node, 'estimate_payload')
        assert not response.success
        assert 'too few quasi-static samples' in response.message, response.message
        node.feed(messages(simulated.tour(ABOUT_VERTICAL, t0=20.0)))
        response = trigger(node, 'estimate_payload')
        assert not response.success
        assert '1 distinct end-effector orientations of the 3 needed' in response.message, \
            response.message
        moving = []
        for k, (start_pose, end_pose) in enumerate(zip(SIX_POSES, SIX_POSES[1:])):
            moving += list(simulated.move(start_pose, end_pose, 0.6, 200.0, 40.0 + 0.6 * k))
        node.feed(messages(moving))
        response = trigger(node, 'estimate_payload')
        assert not response.success
        assert 'too few quasi-static samples: 0' in response.message, response.message
        assert 'were moving' in response.message, response.message
        node.feed(messages(simulated.tour(SIX_POSES, t0=60.0), efforts=False))
        response = trigger(node, 'estimate_payload')
        assert not response.success
        assert 'no joint_states with efforts' in response.message, response.message
        frozen = list(messages(simulated.tour(SIX_POSES[:3], t0=80.0)))
        for msg in frozen:  # a clock that stands still (stamp 0 would be the receive time)
            msg.header.stamp.sec, msg.header.stamp.nanosec = 80, 0
        node.feed(frozen)
        response = trigger(node, 'estimate_payload')
        assert not response.success
        assert 'header stamps do not advance' in response.message, response.message
        assert not node.messages('~/estimated_payload'), 'nothing published on a refusal'
    finally:
        node.close()


def test_reset_estimator_and_model_changes_restart_it(context):
    """~/reset_estimator, a payload or gravity change, and the window forget samples."""
    node = start(context)
    try:
        simulated = arm(seed=4)
        sent = node.feed(messages(simulated.tour(SIX_POSES, t0=10.0)))
        reset = trigger(node, 'reset_estimator')
        assert reset.success, reset.message
        assert f'payload estimator: restarted ({sent} samples with efforts forgotten)' in \
            reset.message, reset.message  # every sample with efforts reached it
        response = trigger(node, 'estimate_payload')
        assert not response.success and 'on ~/reset_estimator' in response.message, \
            response.message
        for k, (name, value) in enumerate((('payload__mass', 0.3),
                                           ('gravity', [0.0, 0.0, -9.8]))):
            node.feed(messages(simulated.tour(SIX_POSES, t0=30.0 + 20.0 * k)))
            assert all(r.successful for r in node.set_parameters(**{name: value}))
            response = trigger(node, 'estimate_payload')
            assert not response.success, response.message
            changed = name.split('__')[0]
            assert f'when {changed} changed' in response.message, response.message
        # a change that leaves the residual alone keeps the samples
        node.feed(messages(simulated.tour(SIX_POSES, t0=70.0)))
        assert all(r.successful for r in node.set_parameters(wrench_timeout=1.0))
        assert trigger(node, 'estimate_payload').success
        # only the last `window` seconds of stamps count: 2 s hold one or two poses
        assert all(r.successful for r in node.set_parameters(
            payload_estimation__window=2.0))
        node.feed(messages(simulated.tour(SIX_POSES, t0=90.0)))
        response = trigger(node, 'estimate_payload')
        assert not response.success and 'distinct end-effector orientations' in \
            response.message, response.message
    finally:
        node.close()
