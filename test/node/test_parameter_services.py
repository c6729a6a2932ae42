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

"""The parameter services of a running node over DDS, as the ros2 param CLI uses them.

A request is all or nothing: a malformed value (an unknown ParameterValue type), a
wrong type, length or sign, a read-only name each refuse the whole request with a
reason and change nothing, on set_parameters and set_parameters_atomically alike; a
read-only parameter sent with its current value is no change (``ros2 param load`` of
the node's own config); and requests that toggle two arrays together during a 1 kHz
stream never show a sample with half of them. One real Panda node serves the module;
each test reads what it checks before it changes anything.
"""

import time

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterValue
from rcl_interfaces.srv import SetParameters
from rcl_interfaces.srv import SetParametersAtomically
import yaml

from manip_dynamics import Friction
from ros_harness import joint_state
from ros_harness import parameter_value
from ros_harness import REPO
from ros_harness import Session

PANDA = [f'panda_joint{i}' for i in range(1, 8)]


@pytest.fixture(scope='module')
def panda():
    """A Panda node, linked (the probe listens to ~/torques and ~/friction_torques)."""
    session = Session({'robot_model': 'panda'}, namespace='parameters',
                      outputs=('torques', 'friction_torques'))
    session.link(joint_state(PANDA, np.zeros(7)))
    yield session
    assert session.close() == 0, session.node.output()


def test_a_malformed_value_is_refused_and_the_node_keeps_serving(panda):
    """set_parameters with ParameterValue.type = 42: a reason, no crash."""
    client = panda.service(SetParameters, 'set_parameters')
    request = SetParameters.Request(parameters=[
        ParameterMsg(name='wrench_timeout', value=ParameterValue(type=42))])
    results = panda.call(client, request).results
    assert len(results) == 1 and not results[0].successful
    assert 'malformed' in results[0].reason, results[0].reason
    # The other standard service takes the same requests, by the same rules.
    atomic = panda.service(SetParametersAtomically, 'set_parameters_atomically')
    result = panda.call(atomic, SetParametersAtomically.Request(parameters=[
        ParameterMsg(name='wrench_timeout', value=ParameterValue(type=42))])).result
    assert not result.successful and 'malformed' in result.reason, result.reason
    panda.exchange(joint_state(PANDA, np.zeros(7), stamp=(3, 0)))
    assert panda.node.alive()
    assert panda.set_parameters(wrench_timeout=2.0)[0].successful
    unchanged_read_only = ParameterMsg(name='robot_model', value=parameter_value('panda'))
    result = panda.call(atomic, SetParametersAtomically.Request(parameters=[
        unchanged_read_only,
        ParameterMsg(name='wrench_timeout', value=parameter_value(3.0))])).result
    assert result.successful, result.reason
    assert panda.get_parameters('wrench_timeout') == [3.0]
    result = panda.call(atomic, SetParametersAtomically.Request(parameters=[
        ParameterMsg(name='wrench_timeout', value=parameter_value(4.0)),
        ParameterMsg(name='joint_state_timeout', value=parameter_value(-1.0))])).result
    assert not result.successful and 'nothing in this request' in result.reason
    assert panda.get_parameters('wrench_timeout') == [3.0]


def config_parameters(path):
    """Flatten a --params-file's ros__parameters into (name, value) pairs."""
    with open(path, encoding='utf-8') as stream:
        (_, section), = yaml.safe_load(stream).items()
    flat = []

    def walk(tree, prefix):
        for key, value in tree.items():
            if isinstance(value, dict):
                walk(value, f'{prefix}{key}.')
            else:
                flat.append((f'{prefix}{key}', value))
    walk(section['ros__parameters'], '')
    return flat


def test_loading_the_config_into_a_running_node_applies_it(panda):
    """ros2 param load of config/panda.yaml (read-only values unchanged) applies the rest."""
    config = f'{REPO}/config/panda.yaml'
    request = {name.replace('.', '__'): value for name, value in config_parameters(config)}
    request['wrench_timeout'] = 7.0  # one runtime change among the unchanged values
    results = panda.set_parameters(**request)
    assert all(r.successful for r in results), {r.reason for r in results}
    assert panda.get_parameters('wrench_timeout') == [7.0]
    changed = panda.set_parameters(joints=PANDA[:3], wrench_timeout=1.0)
    assert not any(r.successful for r in changed), 'a read-only change was accepted'
    assert panda.get_parameters('wrench_timeout') == [7.0]


def test_refused_changes_leave_everything_unchanged(panda):
    """Wrong type, length, sign or a read-only name: refused with a reason, nothing changes."""
    names = ['friction.viscous', 'friction.coulomb', 'friction.sign_epsilon', 'gravity',
             'wrench_timeout', 'acceleration_source', 'joints', 'robot_model',
             'joint_state_timeout', 'command_excludes_gravity']
    before = panda.get_parameters(*names)
    cases = [
        {'friction__viscous': 'fast'},                       # wrong type
        {'friction__viscous': [1, 1, 1, 1, 1, 1, 1]},        # integers at runtime
        {'gravity': [0.0, 0.0]},                             # wrong length
        {'friction__coulomb': [-0.1] * 7},                   # negative
        {'friction__sign_epsilon': -1.0},
        {'joints': PANDA[:3]},                               # read-only
        {'robot_model': 'ur5'},
        {'acceleration_source': 'psychic'},
        {'joint_state_timeout': 0.0},
        {'friction__viscous': [0.5] * 7, 'gravity': [0.0, 0.0]},  # valid + invalid
        {'command_excludes_gravity': True, 'robot_model': 'ur5'},
    ]
    for case in cases:
        results = panda.set_parameters(**case)
        assert results and not any(r.successful for r in results), case
        assert all(r.reason for r in results), case
        assert panda.get_parameters(*names) == before, f'{case} changed something'


def test_two_arrays_changed_in_one_request_during_a_stream_never_half_apply(panda):
    """Toggling two friction arrays in one request during a 1 kHz stream: never a mix.

    The stream goes on until the node has answered enough samples and requests for
    both settings to show, however slowly a busy machine serves it.
    """
    q = np.linspace(-0.3, 0.3, 7)
    qd = np.linspace(0.2, 0.8, 7)
    settings = [([0.0] * 7, [0.0] * 7), ([1.0] * 7, [0.0] * 7), ([0.0] * 7, [2.0] * 7)]
    allowed = [Friction(viscous, coulomb).torques(qd) for viscous, coulomb in settings]
    assert all(r.successful for r in panda.set_parameters(
        friction__viscous=settings[0][0], friction__coulomb=settings[0][1]))
    client = panda.service(SetParameters, 'set_parameters')
    pending = []
    friction = panda.outputs('friction_torques')
    panda.probe.clear()
    start = time.monotonic()
    sent = 0
    while len(friction) < 300 or len(pending) < 8:
        assert time.monotonic() - start < 30.0, (
            f'{len(friction)} answers to {sent} samples, {len(pending)} requests')
        while sent <= (time.monotonic() - start) * 1000.0:
            panda.states.publish(joint_state(PANDA, q, qd, stamp=(1, sent)))
            sent += 1
            if sent % 25 == 0 and (not pending or pending[-1].done()):
                viscous, coulomb = settings[1 + len(pending) % 2]
                pending.append(client.call_async(SetParameters.Request(parameters=[
                    ParameterMsg(name='friction.viscous', value=parameter_value(viscous)),
                    ParameterMsg(name='friction.coulomb', value=parameter_value(coulomb))])))
        for _ in range(10):
            panda.probe.executor.spin_once(timeout_sec=0.0)
        time.sleep(0.001)
    panda.probe.spin_until(lambda: all(f.done() for f in pending), 30.0,
                           'the parameter responses', panda.node)
    assert all(r.successful for f in pending for r in f.result().results)
    panda.drain()
    seen = set()
    for msg in friction:
        match = [k for k, v in enumerate(allowed) if np.allclose(msg.effort, v, atol=1e-12)]
        assert match, f'half-applied friction: {list(msg.effort)}'
        seen.add(match[0])
    assert {1, 2} <= seen, 'the toggling never showed both settings'
