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

dynamics_demo serves config/<robot>.yaml with the demo's overrides demo_<robot>.yaml
unless ``--plain-config``, and asks the source for its accelerations exactly when the
node takes them from the topic. Params files are read as rcl reads them: every section
that applies merged in order, nested and dotted keys alike; a file that applies to
nothing here is refused. The demo source's efforts (demo/plant.py), fed to a node on a
demo config, show the unannounced push as an external torque and a contact, and nothing
else.
"""

import os

from geometry_msgs.msg import WrenchStamped
import numpy as np
import pytest
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint
import yaml

from inprocess import InProcessNode
from inprocess import state
from manip_dynamics.demo import launcher as demo_launcher
from manip_dynamics.demo.plant import DemoEfforts
from manip_dynamics.node.config import load_config
from manip_dynamics.tools.demo_motion import SAMPLE_WRENCH
from manip_dynamics.tools.demo_motion import SinusoidTrajectory
from manip_dynamics.tools.demo_motion import wrench_is_on

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_launcher_config_choice(tmp_path):
    """--robot serves <robot>.yaml + demo_<robot>.yaml, --plain-config <robot>.yaml alone."""
    config = os.path.join(REPO, 'config')
    for robot in ('panda', 'ur5'):
        assert demo_launcher.find_configs(robot) == [
            os.path.join(config, f'{robot}.yaml'), os.path.join(config, f'demo_{robot}.yaml')]
        assert demo_launcher.find_configs(robot, demo=False) == [
            os.path.join(config, f'{robot}.yaml')]
    with pytest.raises(demo_launcher.LaunchError, match='available: panda, ur5'):
        demo_launcher.find_configs('ur10')
    demo = demo_launcher.node_parameters(demo_launcher.find_configs('panda'))
    plain = demo_launcher.node_parameters(demo_launcher.find_configs('panda', demo=False))
    assert '--reference-acceleration' in demo_launcher.source_options(demo, str(tmp_path))
    assert '--reference-acceleration' not in demo_launcher.source_options(
        demo, str(tmp_path), acceleration_source='zero')
    assert '--reference-acceleration' not in demo_launcher.source_options(plain, str(tmp_path))
    assert '--reference-acceleration' in demo_launcher.source_options(
        plain, str(tmp_path), acceleration_source='topic')


def write(tmp_path, document, name='params.yaml'):
    """Write a params file and return its path."""
    path = tmp_path / name
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return str(path)


def test_every_section_that_applies_is_merged_in_file_order(tmp_path):
    """As rcl merges them: /** first, then /**/dynamics_node, a namespaced one last."""
    path = write(tmp_path, {
        '/**': {'ros__parameters': {'use_sim_time': False, 'robot_model': 'panda'}},
        '/**/dynamics_node': {'ros__parameters': {'robot_model': 'ur5',
                                                  'payload': {'mass': 1.0}}},
        'left': {'dynamics_node': {'ros__parameters': {'payload.mass': 2.0}}},
        '/right/dynamics_node': {'ros__parameters': {'robot_model': 'panda'}}})
    root = demo_launcher.node_parameters([path])
    assert root == {'use_sim_time': False, 'robot_model': 'ur5', 'payload.mass': 1.0}
    assert demo_launcher.node_parameters([path], '/left/dynamics_node')['payload.mass'] == 2.0
    assert demo_launcher.node_parameters([path], '/right/dynamics_node')['robot_model'] == \
        'panda'
    # The plant serves what the node serves, in its namespace.
    assert DemoEfforts(path).model.n == 6
    assert DemoEfforts(path, fqn='/right/dynamics_node').model.n == 7
    # A later file wins over an earlier one, key by key.
    later = write(tmp_path, {'/**/dynamics_node': {'ros__parameters': {'payload.mass': 3.0}}},
                  'later.yaml')
    both = demo_launcher.node_parameters([path, later])
    assert both['payload.mass'] == 3.0 and both['robot_model'] == 'ur5'


def test_files_it_cannot_interpret_are_refused(tmp_path):
    """Keyed for another name, or without ros__parameters: one line naming the file."""
    plain = write(tmp_path, {'dynamics_node': {'ros__parameters': {'robot_model': 'ur5'}}})
    assert demo_launcher.node_parameters([plain]) == {'robot_model': 'ur5'}
    with pytest.raises(demo_launcher.LaunchError,
                       match=r"none of its sections \['dynamics_node'\] applies to "
                       '/left/dynamics_node; key it /\\*\\*/dynamics_node:'):
        demo_launcher.node_parameters([plain], '/left/dynamics_node')
    flat = write(tmp_path, {'/**': {'use_sim_time': False}}, 'flat.yaml')
    with pytest.raises(demo_launcher.LaunchError, match="section '/\\*\\*' has no "
                       "ros__parameters: mapping \\('use_sim_time' is directly under it\\)"):
        demo_launcher.node_parameters([flat])


@pytest.mark.parametrize('form', ['nested', 'dotted'])
def test_the_plant_reads_nested_and_dotted_keys_alike(tmp_path, form):
    """payload.mass / friction.viscous as dotted keys reach the plant as nested ones do."""
    values = {'payload': {'mass': 1.5, 'com': [0.0, 0.0, 0.1]},
              'friction': {'viscous': [0.3] * 7, 'coulomb': [0.5] * 7}}
    if form == 'dotted':
        values = {f'{group}.{key}': value for group, entries in values.items()
                  for key, value in entries.items()}
    path = write(tmp_path, {'/**/dynamics_node': {'ros__parameters': values}})
    efforts = DemoEfforts(path, push=0.0)
    assert efforts.model.payload.mass == 1.5
    assert list(efforts.friction.viscous) == [0.3] * 7
    assert list(efforts.friction.coulomb) == [0.5] * 7


@pytest.mark.parametrize('robot', ['panda', 'ur5'])
def test_the_demo_efforts_show_the_push_and_nothing_else(context, robot):
    """Node on demo_<robot>.yaml fed the demo source's samples (efforts, wrench switches).

    Over one 4 s cycle at 500 Hz: the announced wrench (on for 2 s) is part of the model,
    so neither it nor the motion shows; the unannounced push (2.5 to 3.5 s) shows as
    J^T h_push and raises ~/contact, which falls again after it.
    """
    configs = demo_launcher.find_configs(robot)
    efforts = DemoEfforts(configs)
    model = efforts.model
    trajectory = SinusoidTrajectory.from_model(model)
    parameters = {name.replace('.', '__'): value
                  for name, value in load_config(configs).values.items()}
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
