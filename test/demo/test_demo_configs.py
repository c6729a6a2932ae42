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
with friction and ``acceleration_source: topic`` set (and <robot>.yaml stay
clean); dynamics_demo serves the demo one unless ``--plain-config``, and asks
the source for its accelerations exactly when the node takes them from the topic.
"""

import os

import numpy as np
import yaml

from manip_dynamics.demo import launcher as demo_launcher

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
        assert differing == {'friction', 'acceleration_source'}, differing
        assert demo['acceleration_source'] == 'topic'
        assert plain['acceleration_source'] == 'zero', f'{robot}.yaml must stay clean'
        n = len(plain['joints'])
        for key in ('viscous', 'coulomb'):
            values = np.array(demo['friction'][key], dtype=float)
            assert values.shape == (n,) and np.all(values > 0), (robot, key, values)
            assert not any(plain['friction'][key]), f'{robot}.yaml must have no friction'
