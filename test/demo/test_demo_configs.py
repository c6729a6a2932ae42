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

"""The demo's configurations and the launcher's choice among them, without processes.

config/demo_<robot>.yaml must be config/<robot>.yaml keyed ``/**/dynamics_node:``
with friction, contact thresholds and ``acceleration_source: topic`` set (and
<robot>.yaml stay clean); dynamics_demo serves the demo one unless ``--plain-config``,
and asks the source for its accelerations exactly when the node takes them from the
topic. The demo source's efforts (demo/plant.py), fed to a node on a demo config, show
the unannounced push as an external torque and a contact, and nothing else.
"""

import os

from geometry_msgs.msg import WrenchStamped
from node.inprocess import InProcessNode  # test/node/inprocess.py
from node.inprocess import state
import numpy as np
import pytest
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint
import yaml

from manip_dynamics.demo import launcher as demo_launcher
from manip_dynamics.demo.plant import DemoEfforts
from manip_dynamics.tools.trajectory import SAMPLE_WRENCH
from manip_dynamics.tools.trajectory import SinusoidTrajectory
from manip_dynamics.tools.trajectory import wrench_is_on

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_launcher_config_choice(tmp_path):
    """--robot serves demo_<robot>.yaml, --plain-config <robot>.yaml; the source follows it."""
    config = os.path.join(REPO, 'config')
    assert demo_launcher.find_config('panda') == os.path.join(config, 'demo_panda.yaml')
    assert demo_launcher.find_config('ur5') == os.path.join(config, 'demo_ur5.yaml')
    assert demo_launcher.find_config('ur5', demo=False) == os.path.join(config, 'ur5.yaml')
    demo = demo_launcher.node_parameters(os.path.join(config, 'demo_panda.yaml'))
    plain = demo_launcher.node_parameters(os.path.join(config, 'panda.yaml'))
    assert '--reference-acceleration' in demo_launcher.source_options(demo, str(tmp_path))
    assert '--reference-acceleration' not in demo_launcher.source_options(
        demo, str(tmp_path), acceleration_source='zero')
    assert '--reference-acceleration' not in demo_launcher.source_options(plain, str(tmp_path))
    assert '--reference-acceleration' in demo_launcher.source_options(
        plain, str(tmp_path), acceleration_source='topic')
    # Keyed by the bare name or by /**/: the launcher reads both.
    for key in ('dynamics_node', '/**/dynamics_node', '/left/dynamics_node'):
        path = tmp_path / 'params.yaml'
        path.write_text(yaml.safe_dump({key: {'ros__parameters': {'robot_model': 'ur5'}}}))
        assert demo_launcher.node_parameters(str(path)) == {'robot_model': 'ur5'}


def test_demo_configs_are_the_robot_configs_with_every_term():
    """demo_<robot>.yaml: <robot>.yaml keyed /**/dynamics_node, with friction and qdd set."""
    for robot in ('panda', 'ur5'):
        with open(os.path.join(REPO, 'config', f'demo_{robot}.yaml'), encoding='utf-8') as f:
            raw = yaml.safe_load(f)
        assert list(raw) == ['/**/dynamics_node'], 'keyed to apply in any namespace'
        demo = raw['/**/dynamics_node']['ros__parameters']
        plain = demo_launcher.node_parameters(os.path.join(REPO, 'config', f'{robot}.yaml'))
        assert set(demo) == set(plain) and set(demo['friction']) == set(plain['friction'])
        differing = {key for key in plain if demo[key] != plain[key]}
        assert differing == {'friction', 'acceleration_source', 'contact'}, differing
        assert all(v > 0 for v in demo['contact']['torque_thresholds']), 'the push shows'
        assert not any(plain['contact']['torque_thresholds']), f'{robot}.yaml: no detection'
        assert demo['acceleration_source'] == 'topic'
        assert plain['acceleration_source'] == 'zero', f'{robot}.yaml must stay clean'
        n = len(plain['joints'])
        for key in ('viscous', 'coulomb'):
            values = np.array(demo['friction'][key], dtype=float)
            assert values.shape == (n,) and np.all(values > 0), (robot, key, values)
            assert not any(plain['friction'][key]), f'{robot}.yaml must have no friction'


def flat_parameters(tree, prefix=''):
    """Turn nested ros__parameters into InProcessNode keywords (dots as '__')."""
    flat = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            flat.update(flat_parameters(value, f'{prefix}{key}__'))
        else:
            flat[f'{prefix}{key}'] = [float(v) for v in value] if isinstance(value, list) and \
                value and isinstance(value[0], (int, float)) else value
    return flat


@pytest.mark.parametrize('robot', ['panda', 'ur5'])
def test_the_demo_efforts_show_the_push_and_nothing_else(context, robot):
    """Node on demo_<robot>.yaml fed the demo source's samples (efforts, wrench switches).

    Over one 4 s cycle at 500 Hz: the announced wrench (on for 2 s) is part of the model,
    so neither it nor the motion shows; the unannounced push (2.5 to 3.5 s) shows as
    J^T h_push and raises ~/contact, which falls again after it.
    """
    config = os.path.join(REPO, 'config', f'demo_{robot}.yaml')
    efforts = DemoEfforts(config)
    model = efforts.model
    trajectory = SinusoidTrajectory.from_model(model)
    parameters = flat_parameters(demo_launcher.node_parameters(config))
    node = InProcessNode(context, subscribed=['~/estimated_external_torques', '~/contact'],
                         **parameters)
    wrench = WrenchStamped()
    wrench.header.frame_id = model.base_frame
    rate = 500
    contact, estimate, truth = [], [], []
    try:
        for k in range(4 * rate):
            t = k / rate
            q, qd, qdd = trajectory.sample(t)
            on = bool(wrench_is_on(t))
            h = np.asarray(SAMPLE_WRENCH, dtype=float) if on else np.zeros(6)
            f, m = wrench.wrench.force, wrench.wrench.torque
            f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in h)
            node.node._on_wrench(wrench)  # the source publishes it before the state
            reference = JointTrajectory(joint_names=list(model.joint_names),
                                        points=[JointTrajectoryPoint(accelerations=list(qdd))])
            node.node._on_reference(reference)
            out = node.sample(state(model.joint_names, q, qd,
                                    efforts.effort(t, q, qd, qdd, h if on else None),
                                    (100 + k // rate, (k % rate) * 2_000_000)))
            contact.append(out['~/contact'].data)
            estimate.append(np.array(out['~/estimated_external_torques'].effort))
            truth.append(model.jacobian(q).T @ [0.0, 0.0, -efforts.push, 0.0, 0.0, 0.0]
                         if efforts.pushing(t) else np.zeros(model.n))
    finally:
        node.close()
    contact, estimate, truth = np.array(contact), np.array(estimate), np.array(truth)
    t = np.arange(4 * rate) / rate
    settled = (t > 0.2) & (t < 2.5)  # free motion with and without the announced wrench
    assert np.abs(estimate[settled]).max() < 0.05, np.abs(estimate[settled]).max()
    assert not contact[t < 2.5].any(), 'a contact without a push'
    pushed = (t > 2.6) & (t < 3.5)
    assert contact[pushed].all(), 'the push raised no contact'
    assert np.abs(estimate[pushed] - truth[pushed]).max() < 0.5, 'the estimate misses J^T h'
    assert not contact[t > 3.7].any(), 'the contact outlived the push'
