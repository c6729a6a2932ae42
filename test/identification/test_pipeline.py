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


"""The pipeline with what BASE knows besides the links: a payload, armature, a locked joint."""

import contextlib
import io

import numpy as np

from checks import assert_allclose
import identification_data as data
from manip_dynamics.demo.simulated_arm import NO_NOISE
from manip_dynamics.demo.simulated_arm import SimulatedArm
from manip_dynamics.demo.simulated_arm import write_bag
from manip_dynamics.node.config import load_config
from manip_dynamics.tools import identify

BASE = """/**/dynamics_node:
  ros__parameters:
    payload: {mass: 1.2, com: [0.01, 0.0, 0.05], inertia: [0.002, 0.0, 0.0, 0.002, 0.0, 0.001]}
    armature: [0.1, 0.1, 0.1, 0.1, 0.05, 0.05, 0.05]
    locked_joint_positions: {panda_finger_joint1: 0.03}
    friction: {sign_epsilon: 0.05}
"""


def test_known_payload_armature_and_locked_fingers(tmp_path):
    """They are subtracted as known, kept in identified.yaml, and the arm is identified."""
    extra = tmp_path / 'extra.yaml'
    extra.write_text(BASE)
    config = [data.PANDA, str(extra)]
    write_bag(SimulatedArm(config, seed=5), data.motion(), str(tmp_path / 'bag'), 250.0, 16.0)
    with contextlib.redirect_stdout(io.StringIO()):
        code = identify.main(['--params-file', data.PANDA, '--params-file', str(extra),
                              '--bag', str(tmp_path / 'bag'), '--output-dir',
                              str(tmp_path / 'out')])
    assert code == 0
    served = load_config([str(tmp_path / 'out' / 'identified.yaml')])
    nominal = load_config(config)
    assert served.model.payload == nominal.model.payload and served.model.payload.mass == 1.2
    assert_allclose(served.model.armature, nominal.model.armature, 0.0, 'armature')
    assert served.model.locked_joint_positions['panda_finger_joint1'] == 0.03
    assert served.friction.sign_epsilon == 0.05
    truth = SimulatedArm(config, seed=5, noise=NO_NOISE)
    q, qd, qdd = data.held_out_motion(nominal.model)
    expected = truth.torques(q, qd, qdd)
    error = data.relative_error(data.torques(served.model, served.friction, q, qd, qdd),
                                expected)
    before = data.relative_error(data.torques(nominal.model, nominal.friction, q, qd, qdd),
                                 expected)
    assert error <= 0.003 and error <= 0.1 * before, (error, before)
    assert np.all(np.abs(served.friction.coulomb / truth.friction.coulomb - 1.0) < 0.15)
