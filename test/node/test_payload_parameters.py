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

"""The payload configured every way a user does it, on a node built from a command line.

Start-up from a --params-file with dotted keys, with the nested mapping that
``ros2 param dump`` writes, with a point mass (no inertia), and from ``-p`` on the
command line; at runtime one ``ros2 param set`` (one SetParameters request) per
parameter, in any order; a ``ros2 param dump`` of a node carrying a payload (every
parameter, read through list_parameters / get_parameters and written in the dump's
nested format) restarting a node with every value equal. The payload in use is read
back from ~/payload and checked against the gravity torques and inertia matrix of a
URDF with the payload welded on, loaded by Pinocchio alone. In-process: the node reads
its command line as the console script does (test/node/inprocess.py), the parameter
requests go to its service callbacks; ~/payload's latching over DDS is
test_dynamics_node.py's.
"""

import os
import tempfile

import numpy as np
import pinocchio as pin
import yaml

from checks import PANDA_ARM
from checks import reference_model_from_urdf
from checks import welded_urdf
from inprocess import command_line_node
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from manip_dynamics.node.schema import Schema
from ros_harness import joint_state
from ros_harness import matrix
from ros_harness import write_params

PANDA = list(PANDA_ARM)
URDF = urdf_from_file(urdf_path_from_robot_name('panda'))
OUTPUTS = ('~/gravity_torques', '~/inertia_matrix')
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


def start(parameters=None, params_file=None, args=()):
    """Build a node from a command line: a params file of ``parameters``, ``args``."""
    argv = list(args)
    if parameters is not None:
        argv += ['--params-file', write_params(parameters, node_name='/**/dynamics_node')]
    if params_file is not None:
        argv += ['--params-file', params_file]
    return command_line_node(argv, subscribed=OUTPUTS)


def shown(msg):
    """Return (mass, com, inertia) of an InertiaStamped."""
    i = msg.inertia
    return (i.m, [i.com.x, i.com.y, i.com.z], [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz])


def payload_message(node, mass, com=None, inertia=None):
    """Check that the last ~/payload shows this payload (com, inertia: any if None)."""
    received = node.messages('~/payload')
    assert received, 'no ~/payload published'
    m, c, i = shown(received[-1])
    assert m == mass and (com is None or c == list(com)) and \
        (inertia is None or i == list(inertia)), (m, c, i)
    return received[-1]


def check_payload(node, mass, com, inertia, stamp):
    """~/payload shows the payload, and the node's g and B are those of it welded on."""
    msg = payload_message(node, mass, com if mass else [0.0] * 3,
                          inertia if mass else [0.0] * 6)
    assert msg.header.frame_id == 'panda_hand'
    g, B = reference(mass, com, inertia)
    out = node.sample(joint_state(PANDA, Q, QD, stamp=stamp))
    np.testing.assert_allclose(out['~/gravity_torques'].effort, g, atol=1e-10)
    np.testing.assert_allclose(matrix(out['~/inertia_matrix'], 7), B, atol=1e-10)


#: Where this module's params files go; removed when the test process ends.
PARAMS_FILES = tempfile.TemporaryDirectory(prefix='manip_dynamics_test_')


def params_file(document):
    """Write a --params-file YAML document; return its path."""
    handle, path = tempfile.mkstemp(suffix='.yaml', dir=PARAMS_FILES.name)
    with os.fdopen(handle, 'w') as stream:
        yaml.safe_dump(document, stream)
    return path


def test_start_up_with_dotted_keys():
    """payload.mass, payload.com, payload.inertia as dotted keys: validated together."""
    with start({'robot_model': 'panda', 'payload.mass': MASS, 'payload.com': COM,
                'payload.inertia': INERTIA}) as node:
        check_payload(node, MASS, COM, INERTIA, (1, 0))


def test_start_up_with_the_nested_form_ros2_param_dump_writes():
    """The nested mapping under /dynamics_node: ros__parameters:, integers as YAML writes."""
    path = params_file({'/nested/dynamics_node': {'ros__parameters': {
        'robot_model': 'panda', 'payload': {'mass': 2, 'com': COM, 'inertia': INERTIA}}}})
    with start(params_file=path, args=['-r', '__ns:=/nested']) as node:
        check_payload(node, 2.0, COM, INERTIA, (2, 0))


def test_start_up_with_a_point_mass():
    """Mass and CoM only (inertia left at zeros): a point mass, accepted and applied."""
    with start({'payload': {'mass': MASS, 'com': COM}}) as node:
        check_payload(node, MASS, COM, [0.0] * 6, (3, 0))


def test_start_up_from_the_command_line():
    """-p payload.mass:=... -p payload.com:=... on the command line, no file."""
    with start(args=['-p', f'payload.mass:={MASS}', '-p', f'payload.com:={COM}',
                     '-p', f'payload.inertia:={INERTIA}']) as node:
        check_payload(node, MASS, COM, INERTIA, (4, 0))


def set_one(node, name, value):
    """One SetParameters request with one parameter, as `ros2 param set` sends."""
    (result,) = node.set_parameters(**{name.replace('.', '__'): value})
    return result


def test_single_sets_in_any_order():
    """Mass first, inertia first, removing by mass 0 and setting it again all work."""
    with start({'robot_model': 'panda'}) as node:
        check_payload(node, *NONE, (10, 0))
        # mass first: a point mass at the origin, then its CoM, then its inertia
        assert set_one(node, 'payload.mass', MASS).successful
        check_payload(node, MASS, [0.0] * 3, [0.0] * 6, (11, 0))
        assert set_one(node, 'payload.com', COM).successful
        assert set_one(node, 'payload.inertia', INERTIA).successful
        check_payload(node, MASS, COM, INERTIA, (12, 0))
        # mass 0 removes it; com and inertia are kept for later
        assert set_one(node, 'payload.mass', 0.0).successful
        check_payload(node, *NONE, (13, 0))
        assert node.get_parameters('payload.com', 'payload.inertia') == [COM, INERTIA]
        assert set_one(node, 'payload.mass', 0.7).successful
        check_payload(node, 0.7, COM, INERTIA, (14, 0))
        # inertia first from no payload: kept (even if not physical) until a mass is set
        assert set_one(node, 'payload.mass', 0.0).successful
        rod = [0.0, 0.0, 0.0, 0.02, 0.0, 0.02]
        assert set_one(node, 'payload.inertia', rod).successful
        assert set_one(node, 'payload.com', [0.0, 0.0, 0.1]).successful
        check_payload(node, *NONE, (15, 0))
        assert set_one(node, 'payload.mass', 0.9).successful
        check_payload(node, 0.9, [0.0, 0.0, 0.1], rod, (16, 0))
        # a request is judged by the payload it leaves
        assert set_one(node, 'payload.mass', 0.0).successful
        bad = [0.01, 0.0, 0.0, 0.01, 0.0, 0.05]
        assert set_one(node, 'payload.inertia', bad).successful
        refused = set_one(node, 'payload.mass', 1.0)
        assert not refused.successful and 'payload.inertia' in refused.reason, refused.reason
        assert set_one(node, 'payload.inertia', INERTIA).successful
        assert set_one(node, 'payload.mass', 1.0).successful
        check_payload(node, 1.0, [0.0, 0.0, 0.1], INERTIA, (17, 0))
        refused = set_one(node, 'payload.inertia', bad)
        assert not refused.successful and 'triangle' in refused.reason, refused.reason
        check_payload(node, 1.0, [0.0, 0.0, 0.1], INERTIA, (18, 0))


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


def dump(node):
    """Emulate `ros2 param dump`: every parameter, nested by '.', under the node's name."""
    names = sorted(node.list_parameters())
    values = node.get_parameters(*names)
    tree = {}
    for name, value in zip(names, values):
        *path, leaf = name.split('.')
        branch = tree
        for part in path:
            branch = branch.setdefault(part, {})
        branch[leaf] = value
    fqn = node.node.get_fully_qualified_name()
    return dict(zip(names, values)), {fqn: {'ros__parameters': tree}}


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
    with start({'robot_model': 'panda', 'armature': [0.1] * 7,
                'command_joints': PANDA[::-1], 'diagnostics_period': 0.5,
                'locked_joint_positions.panda_finger_joint1': 0.02,
                'publish_jacobian': False}) as first:
        for name, value in RUNTIME_VALUES.items():
            result = set_one(first, name, value)
            assert result.successful, (name, result.reason)
        payload_message(first, 1.25, COM, INERTIA)
        values, document = dump(first)
        namespace = first.node.get_namespace()
    for name, value in RUNTIME_VALUES.items():
        assert values[name] == value, name
    handle, path = tempfile.mkstemp(suffix='.yaml', dir=PARAMS_FILES.name)
    with os.fdopen(handle, 'w') as stream:
        yaml.dump(document, stream, default_flow_style=False)  # as ros2 param dump does
    with start(params_file=path, args=['-r', f'__ns:={namespace}']) as second:
        restored, _ = dump(second)
        assert sorted(restored) == sorted(values)
        for name in values:
            assert restored[name] == values[name], (name, restored[name], values[name])
        payload_message(second, 1.25, COM, INERTIA)
