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


"""The identified URDF: new inertials on the moving links, everything else kept."""

import xml.etree.ElementTree as ElementTree

import numpy as np

from checks import assert_allclose
from identification_data import arm
from identification_data import PANDA
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.identification.pipeline import regressor_of
from manip_dynamics.identification.regressor import Regressor
from manip_dynamics.identification.urdf_writer import bodies
from manip_dynamics.identification.urdf_writer import write_identified_urdf
from manip_dynamics.node.config import load_config


def test_bodies_of_the_panda():
    """Link 8, the hand and the fingers (locked) merge into body 7."""
    config = load_config([PANDA])
    found = bodies(config.model.urdf, config.model.joint_names)
    assert found['panda_joint1'] == ('panda_link1', [])
    child, merged = found['panda_joint7']
    assert child == 'panda_link7'
    assert set(merged) == {'panda_link8', 'panda_hand', 'panda_hand_tcp', 'panda_leftfinger',
                           'panda_rightfinger'}


def test_written_bodies_reload_exactly():
    """The model of the written URDF has the given bodies (the true arm's here)."""
    config = load_config([PANDA])
    model = config.model
    truth = arm(seed=4, noise=False)
    links = Regressor(truth.model).nominal[:70]
    urdf = write_identified_urdf(model.urdf, model.joint_names, links)
    reloaded = DynamicsModel.from_urdf(urdf, joints=model.joint_names,
                                       end_effector_frame=model.end_effector_frame)
    assert_allclose(Regressor(reloaded).nominal[:70], links, 1e-12, 'bodies after reload')
    q = np.random.default_rng(0).uniform(-1, 1, 7)
    assert_allclose(reloaded.compute(q, q, q).tau, truth.model.compute(q, q, q).tau, 1e-10,
                    'torques of the written URDF vs the true arm')


def test_only_inertials_change():
    """Joints, limits, geometry and the base's inertial are those of the nominal URDF."""
    config = load_config([PANDA])
    model = config.model
    urdf = write_identified_urdf(model.urdf, model.joint_names,
                                 regressor_of(config).nominal[:70] * 1.1)
    old, new = ElementTree.fromstring(model.urdf), ElementTree.fromstring(urdf)
    assert [ElementTree.tostring(j) for j in old.iter('joint')] == \
        [ElementTree.tostring(j) for j in new.iter('joint')]
    for a, b in zip(old.iter('link'), new.iter('link')):
        assert a.get('name') == b.get('name')
        assert [c.tag for c in a if c.tag != 'inertial'] == \
            [c.tag for c in b if c.tag != 'inertial']
        if a.get('name') == 'panda_link0':
            assert ElementTree.tostring(a.find('inertial')) == \
                ElementTree.tostring(b.find('inertial'))
        if a.get('name') in ('panda_hand', 'panda_leftfinger'):
            assert float(b.find('inertial/mass').get('value')) == 0.0
