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


"""The simulated arm of make identify: perturbed within its stated ranges, two routes."""

import numpy as np

from checks import assert_allclose
from identification_data import PANDA
from manip_dynamics.demo.plant import DemoEfforts
from manip_dynamics.demo.simulated_arm import NO_NOISE
from manip_dynamics.demo.simulated_arm import perturbed_urdf
from manip_dynamics.demo.simulated_arm import SensorNoise
from manip_dynamics.demo.simulated_arm import SimulatedArm
from manip_dynamics.identification.consistent import link_problems
from manip_dynamics.identification.regressor import Regressor
from manip_dynamics.node.config import load_config


def test_perturbation_ranges_and_consistency():
    """Masses within 30 %, CoMs moved 0.5-2 cm, every perturbed link consistent."""
    nominal = load_config([PANDA]).model
    import xml.etree.ElementTree as ElementTree

    root = ElementTree.fromstring(nominal.urdf)
    before = {}
    for link in root.iter('link'):
        inertial = link.find('inertial')
        if inertial is not None and float(inertial.find('mass').get('value')) > 0:
            xyz = [float(x) for x in inertial.find('origin').get('xyz').split()]
            before[link.get('name')] = (float(inertial.find('mass').get('value')),
                                        np.array(xyz))
    text, changed = perturbed_urdf(nominal.urdf, seed=5)
    assert set(changed) == set(before)
    for name, (mass, com, inertia) in changed.items():
        m0, c0 = before[name]
        assert 0.7 <= mass / m0 <= 1.3, name
        assert 0.005 - 1e-12 <= np.linalg.norm(com - c0) <= 0.02 + 1e-12, name
        moments = np.linalg.eigvalsh(inertia)
        assert moments[0] >= 0.0 and moments[0] + moments[1] >= moments[2] - 1e-15, name
    assert perturbed_urdf(nominal.urdf, seed=5)[0] == text
    assert perturbed_urdf(nominal.urdf, seed=6)[0] != text
    model = SimulatedArm([PANDA], seed=5).model
    pm = model.pinocchio_model
    for i in range(1, 8):
        assert not link_problems(np.asarray(pm.inertias[i].toDynamicParameters())), i


def test_torques_by_two_routes_and_noise():
    """RNEA + friction (torques) equals the node's compute; noise has its std."""
    arm = SimulatedArm([PANDA], seed=1)
    rng = np.random.default_rng(0)
    q, qd, qdd = (rng.uniform(-1, 1, (10, 7)) for _ in range(3))
    expected = np.array([arm.model.compute(q[k], qd[k], qdd[k], friction=arm.friction).tau
                         for k in range(10)])
    assert_allclose(arm.torques(q, qd, qdd), expected, 1e-11, 'torques vs compute')
    assert arm.friction.viscous.min() > 0.0 and arm.friction.coulomb.min() > 0.0
    zeros = np.zeros((20000, 7))
    q_m, qd_m, tau_m = arm.measure(zeros, zeros, zeros, rng)
    noise = SensorNoise()
    for measured, std in ((q_m, noise.position), (qd_m, noise.velocity), (tau_m, noise.effort)):
        assert abs(measured.std() / std - 1.0) < 0.02
    exact = SimulatedArm([PANDA], seed=1, noise=NO_NOISE)
    assert not np.any(exact.measure(zeros, zeros, zeros, rng)[2])


def test_demo_efforts_of_the_simulated_arm():
    """demo_joint_states --simulated-arm: the arm's efforts, not the config's."""
    efforts = DemoEfforts([PANDA], push=0.0, simulated=2)
    arm = SimulatedArm([PANDA], seed=2)
    q = np.linspace(-0.4, 0.4, 7)
    assert_allclose(efforts.effort(0.0, q, q, q),
                    arm.model.compute(q, q, q, friction=arm.friction).tau, 1e-12, 'efforts')
    assert Regressor(efforts.model).nominal[0] != Regressor(load_config([PANDA]).model).nominal[0]
    measured = efforts.measure(q, q, q)
    assert not np.array_equal(measured[0], q)
