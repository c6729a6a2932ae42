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

"""The payload configured every way a user does it, over DDS with a real node.

Start-up from a --params-file with dotted keys, with the nested mapping that
``ros2 param dump`` writes, with a point mass (no inertia), and from ``-p`` on the
command line; at runtime one ``ros2 param set`` (one SetParameters request) per
parameter, in any order; a ``ros2 param dump`` of a node carrying a payload (every
parameter, read through list_parameters / get_parameters and written in the dump's
nested format) restarting a node with every value equal. The payload in use is read
back from the latched ~/payload and checked against the gravity torques and inertia
matrix of a URDF with the payload welded on, loaded by Pinocchio alone.
"""

import os
import tempfile

from geometry_msgs.msg import InertiaStamped
import numpy as np
import pinocchio as pin
from rcl_interfaces.srv import ListParameters
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from std_msgs.msg import String
import yaml

from checks import PANDA_ARM
from checks import reference_model_from_urdf
from checks import welded_urdf
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from manip_dynamics.node.schema import Schema
from ros_harness import joint_state
from ros_harness import matrix
from ros_harness import run_to_exit
from ros_harness import Session
from ros_harness import topic

PANDA = list(PANDA_ARM)
URDF = urdf_from_file(urdf_path_from_robot_name('panda'))
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
MASS, COM, INERTIA = 1.5, [0.01, -0.02, 0.05], [0.004, 0.0002, 0.0, 0.003, 0.0, 0.002]
Q = np.array([0.3, -0.6, 0.2, -2.1, 0.4, 1.7, -0.3])
QD = np.array([0.2, -0.1, 0.3, 0.1, -0.2, 0.4, 0.1])
NONE = (0.0, [0.0] * 3, [0.0] * 6)


def reference(mass, com, inertia):
    """(g, B) at Q of the Panda with the payload welded to panda_hand, by Pinocchio alone."""
    if mass == 0.0:
        model = reference_model_from_urdf(URDF, PANDA)
    else:
        model = reference_model_from_urdf(welded_urdf(URDF, 'panda_hand', mass, com, inertia),
                                          PANDA)
    data = model.createData()
    return pin.computeGeneralizedGravity(model, data, Q).copy(), pin.crba(model, data, Q)


def start(namespace, parameters=None, params_file=None, extra_args=()):
    """Start a node and subscribe, late and latched, to its ~/payload."""
    session = Session(parameters, namespace=namespace, params_file=params_file,
                      extra_args=extra_args)
    # Kept apart from the probe's records, which every exchange clears.
    session.payloads = []
    session.probe.node.create_subscription(InertiaStamped, topic('payload', session.ns),
                                           session.payloads.append, LATCHED)
    session.probe.wait_matched(session.node)
    return session


def shown(msg):
    """Return (mass, com, inertia) of an InertiaStamped."""
    i = msg.inertia
    return (i.m, [i.com.x, i.com.y, i.com.z], [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz])


def payload_message(session, mass, com=None, inertia=None):
    """Wait for a ~/payload showing this payload (com, inertia: any if None); return it."""
    received = session.payloads

    def showing():
        if not received:
            return False
        m, c, i = shown(received[-1])
        return m == mass and (com is None or c == list(com)) and \
            (inertia is None or i == list(inertia))
    session.probe.spin_until(showing, 10.0, f'~/payload showing {mass}, {com}, {inertia}',
                             session.node)
    return received[-1]


def check_payload(session, mass, com, inertia, stamp):
    """~/payload shows the payload, and the node's g and B are those of it welded on."""
    msg = payload_message(session, mass, com if mass else [0.0] * 3,
                          inertia if mass else [0.0] * 6)
    assert msg.header.frame_id == 'panda_hand'
    g, B = reference(mass, com, inertia)
    out = session.exchange(joint_state(PANDA, Q, QD, stamp=stamp))
    np.testing.assert_allclose(out['gravity_torques'].effort, g, atol=1e-10)
    np.testing.assert_allclose(matrix(out['inertia_matrix'], 7), B, atol=1e-10)


def params_file(document):
    """Write a --params-file YAML document; return its path."""
    handle, path = tempfile.mkstemp(suffix='.yaml')
    with os.fdopen(handle, 'w') as stream:
        yaml.safe_dump(document, stream)
    return path


def test_start_up_with_dotted_keys():
    """payload.mass, payload.com, payload.inertia as dotted keys: validated together."""
    session = start('dotted', {'robot_model': 'panda', 'payload.mass': MASS,
                               'payload.com': COM, 'payload.inertia': INERTIA})
    try:
        check_payload(session, MASS, COM, INERTIA, (1, 0))
    finally:
        assert session.close() == 0, session.node.output()


def test_start_up_with_the_nested_form_ros2_param_dump_writes():
    """The nested mapping under /dynamics_node: ros__parameters:, integers as YAML writes."""
    path = params_file({'/nested/dynamics_node': {'ros__parameters': {
        'robot_model': 'panda', 'payload': {'mass': 2, 'com': COM, 'inertia': INERTIA}}}})
    session = start('nested', params_file=path)
    try:
        check_payload(session, 2.0, COM, INERTIA, (2, 0))
    finally:
        assert session.close() == 0, session.node.output()


def test_start_up_with_a_point_mass():
    """Mass and CoM only (inertia left at zeros): a point mass, accepted and applied."""
    session = start('point', {'payload': {'mass': MASS, 'com': COM}})
    try:
        check_payload(session, MASS, COM, [0.0] * 6, (3, 0))
    finally:
        assert session.close() == 0, session.node.output()


def test_start_up_from_the_command_line():
    """-p payload.mass:=... -p payload.com:=... on the command line, no file."""
    session = start('cli', extra_args=['-p', f'payload.mass:={MASS}',
                                       '-p', f'payload.com:={COM}',
                                       '-p', f'payload.inertia:={INERTIA}'])
    try:
        check_payload(session, MASS, COM, INERTIA, (4, 0))
    finally:
        assert session.close() == 0, session.node.output()


def test_start_up_refuses_a_body_that_is_not_physical():
    """A moment larger than the other two together: exit 1 naming payload.inertia."""
    code, output, _ = run_to_exit({'payload': {'mass': 1.0, 'com': COM,
                                               'inertia': [0.01, 0.0, 0.0, 0.01, 0.0, 0.05]}})
    assert code == 1, output
    assert 'configuration error: payload.inertia' in output, output
    code, output, _ = run_to_exit({'payload': {'mass': -1.0}})
    assert code == 1 and 'payload.mass' in output, output


def set_one(session, name, value):
    """One SetParameters request with one parameter, as `ros2 param set` sends."""
    (result,) = session.set_parameters(**{name.replace('.', '__'): value})
    return result


def test_single_sets_in_any_order():
    """Mass first, inertia first, removing by mass 0 and setting it again all work."""
    session = start('orders', {'robot_model': 'panda'})
    try:
        check_payload(session, *NONE, (10, 0))
        # mass first: a point mass at the origin, then its CoM, then its inertia
        assert set_one(session, 'payload.mass', MASS).successful
        check_payload(session, MASS, [0.0] * 3, [0.0] * 6, (11, 0))
        assert set_one(session, 'payload.com', COM).successful
        assert set_one(session, 'payload.inertia', INERTIA).successful
        check_payload(session, MASS, COM, INERTIA, (12, 0))
        # mass 0 removes it; com and inertia are kept for later
        assert set_one(session, 'payload.mass', 0.0).successful
        check_payload(session, *NONE, (13, 0))
        assert session.get_parameters('payload.com', 'payload.inertia') == [COM, INERTIA]
        assert set_one(session, 'payload.mass', 0.7).successful
        check_payload(session, 0.7, COM, INERTIA, (14, 0))
        # inertia first from no payload: kept (even if not physical) until a mass is set
        assert set_one(session, 'payload.mass', 0.0).successful
        rod = [0.0, 0.0, 0.0, 0.02, 0.0, 0.02]
        assert set_one(session, 'payload.inertia', rod).successful
        assert set_one(session, 'payload.com', [0.0, 0.0, 0.1]).successful
        check_payload(session, *NONE, (15, 0))
        assert set_one(session, 'payload.mass', 0.9).successful
        check_payload(session, 0.9, [0.0, 0.0, 0.1], rod, (16, 0))
        # a request is judged by the payload it leaves
        assert set_one(session, 'payload.mass', 0.0).successful
        bad = [0.01, 0.0, 0.0, 0.01, 0.0, 0.05]
        assert set_one(session, 'payload.inertia', bad).successful
        refused = set_one(session, 'payload.mass', 1.0)
        assert not refused.successful and 'payload.inertia' in refused.reason, refused.reason
        assert set_one(session, 'payload.inertia', INERTIA).successful
        assert set_one(session, 'payload.mass', 1.0).successful
        check_payload(session, 1.0, [0.0, 0.0, 0.1], INERTIA, (17, 0))
        refused = set_one(session, 'payload.inertia', bad)
        assert not refused.successful and 'triangle' in refused.reason, refused.reason
        check_payload(session, 1.0, [0.0, 0.0, 0.1], INERTIA, (18, 0))
    finally:
        assert session.close() == 0, session.node.output()


#: A non-default value of every runtime parameter, set one request each.
RUNTIME_VALUES = {
    'gravity': [0.1, -0.2, -9.7],
    'friction.viscous': [0.3, 0.2, 0.2, 0.1, 0.1, 0.05, 0.05],
    'friction.coulomb': [0.5, 0.5, 0.4, 0.4, 0.3, 0.2, 0.1],
    'friction.sign_epsilon': 0.05,
    'wrench_timeout': 2.5,
    'acceleration_source': 'differentiate',
    'acceleration_filter_cutoff': 30.0,
    'external_torque_estimator': 'inverse_dynamics',
    'observer_gain': 20.0,
    'contact.torque_thresholds': [5.0, 5.0, 4.0, 4.0, 2.0, 2.0, 1.0],
    'contact.release_ratio': 0.4,
    'contact.force_threshold': 3.0,
    'wrench_estimate_damping': 0.02,
    'wrench_estimate_directions': ['force.x', 'force.y', 'force.z'],
    'estimated_wrench_frame': 'end_effector',
    'command_excludes_gravity': True,
    'command_clamp_to_limits': True,
    'joint_state_timeout': 1.5,
    'payload.inertia': INERTIA,
    'payload.com': COM,
    'payload.mass': 1.25,
    'payload_estimation.window': 45.0,
}


def dump(session):
    """Emulate `ros2 param dump`: every parameter, nested by '.', under the node's name."""
    client = session.service(ListParameters, 'list_parameters')
    names = sorted(session.call(client, ListParameters.Request()).result.names)
    values = session.get_parameters(*names)
    tree = {}
    for name, value in zip(names, values):
        *path, leaf = name.split('.')
        node = tree
        for part in path:
            node = node.setdefault(part, {})
        node[leaf] = value
    return dict(zip(names, values)), {session.ns: {'ros__parameters': tree}}


def away_from_default(spec):
    """Return a valid value of a scalar runtime parameter other than its default."""
    if spec.type == 'bool':
        return not spec.default
    if spec.type == 'string':
        return next(c for c in spec.validator('one_of<>')[0] if c != spec.default)
    assert spec.type == 'double', f'{spec.name}: give it a value in RUNTIME_VALUES'
    bounds = spec.validator('bounds<>')
    upper = bounds[1] if bounds else 2.0 * spec.default + 1.0
    return float(spec.default + 0.5 * (min(upper, spec.default + 2.0) - spec.default))


def runtime_values():
    """RUNTIME_VALUES, and a value away from its default for every other runtime one."""
    schema = Schema()
    values = dict(RUNTIME_VALUES)
    for name in schema.runtime_names:
        if name not in values:
            values[name] = away_from_default(schema.spec(name))
    return values


def test_param_dump_round_trip_restores_every_parameter():
    """Dump a node carrying a payload, restart from the dump: every value is the same."""
    RUNTIME_VALUES = runtime_values()  # noqa: N806 - the module's, completed
    first = start('dump', {'robot_model': 'panda', 'armature': [0.1] * 7,
                           'command_joints': PANDA[::-1], 'diagnostics_period': 0.5,
                           'locked_joint_positions.panda_finger_joint1': 0.02,
                           'publish_jacobian': False})
    try:
        for name, value in RUNTIME_VALUES.items():
            result = set_one(first, name, value)
            assert result.successful, (name, result.reason)
        payload_message(first, 1.25, COM, INERTIA)
        values, document = dump(first)
    finally:
        assert first.close() == 0, first.node.output()
    for name, value in RUNTIME_VALUES.items():
        assert values[name] == value, name
    handle, path = tempfile.mkstemp(suffix='.yaml')
    with os.fdopen(handle, 'w') as stream:
        yaml.dump(document, stream, default_flow_style=False)  # as ros2 param dump does
    second = start('dump', params_file=path)
    try:
        restored, _ = dump(second)
        assert sorted(restored) == sorted(values)
        for name in values:
            assert restored[name] == values[name], (name, restored[name], values[name])
        payload_message(second, 1.25, COM, INERTIA)
    finally:
        assert second.close() == 0, second.node.output()


def test_payload_published_when_a_model_arrives_on_the_topic():
    """No ~/payload before a model; a robot_description brings one, in its frame."""
    session = start('arrives', {'use_robot_description_topic': True,
                                'payload': {'mass': 0.8, 'com': [0.0, 0.0, 0.02]}})
    try:
        session.probe.spin_until(lambda: 'waiting for the robot_description' in
                                 session.node.output(), 10.0, 'waiting log', session.node)
        assert not session.payloads, 'a payload message before any model'
        description = session.probe.publisher('/arrives/robot_description', String, LATCHED)
        description.publish(String(data=URDF))
        msg = payload_message(session, 0.8, [0.0, 0.0, 0.02], [0.0] * 6)
        assert msg.header.frame_id == 'panda_hand'
    finally:
        assert session.close() == 0, session.node.output()
