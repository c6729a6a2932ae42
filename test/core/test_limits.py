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

"""Effort limits read against the URDF's XML, and the payload capacity against bisection.

The capacity is checked by an independent route: a URDF with a point mass
welded at the end-effector frame, loaded by Pinocchio without manip_dynamics,
and a bisection on that mass until the first joint's gravity torque reaches
its limit.
"""

import math
import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest

from checks import assert_allclose
from checks import bisected_capacity
from checks import PANDA_ARM
from checks import planar_arm_urdf
from checks import PLANAR_GRAVITY
from checks import UR5_ARM
from checks import welded_torques
from manip_dynamics import DynamicsModel
from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.limits import capacity_from_terms
from manip_dynamics.core.limits import capacity_per_joint
from manip_dynamics.core.limits import effort_limits
from manip_dynamics.core.limits import limit_ratio
from manip_dynamics.core.limits import payload_capacity
from manip_dynamics.core.limits import torques_per_kilogram
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from manip_dynamics.core.terms import TermPlan

ROBOTS = {'panda': (PANDA_ARM, 'panda_hand'), 'ur5': (UR5_ARM, 'wrist_3_link')}

MIXED = """<?xml version="1.0"?>
<robot name="mixed">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.1 0 0"/><mass value="2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.1 0 0"/><mass value="1.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l4"><inertial><origin xyz="0.1 0 0"/><mass value="0.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l5"><inertial><mass value="0.2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="revolute" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="11" velocity="1"/></joint>
  <joint name="free_spin" type="continuous"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/></joint>
  <joint name="limited_spin" type="continuous"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit effort="33" velocity="1"/></joint>
  <joint name="locked" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="44" velocity="1"/></joint>
  <joint name="slide" type="prismatic"><parent link="l4"/><child link="l5"/>
    <origin xyz="0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.2" effort="0" velocity="1"/></joint>
</robot>
"""


def xml_effort(urdf, joint):
    """Return the effort attribute of a joint's <limit> in the XML, or None."""
    for element in ElementTree.fromstring(urdf).findall('joint'):
        if element.get('name') == joint:
            limit = element.find('limit')
            return None if limit is None else float(limit.get('effort'))
    raise KeyError(joint)


@pytest.mark.parametrize('name', sorted(ROBOTS))
def test_effort_limits_are_the_urdf_values_in_joint_order(name):
    """Panda and UR5 limits equal the <limit effort> in the XML, in any chosen joint order."""
    urdf = urdf_from_file(urdf_path_from_robot_name(name))
    joints = list(reversed(ROBOTS[name][0]))
    model = DynamicsModel.from_urdf(urdf, joints=joints)
    expected = [xml_effort(urdf, j) for j in joints]
    assert None not in expected
    assert_allclose(effort_limits(model), expected, 0.0, f'{name} effort limits')


def test_missing_and_zero_limits_are_infinite_and_locked_joints_are_left_out():
    """No <limit> on a continuous joint, or effort 0, is no limit; reduced models keep order."""
    model = DynamicsModel.from_urdf(MIXED, joints=['slide', 'limited_spin', 'free_spin',
                                                   'revolute'])
    np.testing.assert_array_equal(effort_limits(model), [np.inf, 33.0, np.inf, 11.0])
    assert xml_effort(MIXED, 'free_spin') is None
    assert xml_effort(MIXED, 'slide') == 0.0


def test_limit_ratio():
    """|tau| / limit, 0 where the limit is infinite."""
    ratio = limit_ratio([-5.0, 3.0, 100.0, 0.0], [10.0, np.inf, 50.0, 1.0])
    assert_allclose(ratio, [0.5, 0.0, 2.0, 0.0], 0.0, 'ratio')
    with pytest.raises(DimensionError):
        limit_ratio([1.0, 2.0], [1.0])


@pytest.mark.parametrize('name', sorted(ROBOTS))
def test_capacity_matches_bisection_on_a_welded_point_mass(name):
    """The capacity is the mass at which a welded point mass first reaches a limit."""
    joints, ee = ROBOTS[name]
    urdf = urdf_from_file(urdf_path_from_robot_name(name))
    model = DynamicsModel.from_urdf(urdf, joints=list(joints))
    limits = effort_limits(model)
    rng = np.random.default_rng(5)
    lower, upper = model.position_limits
    for _ in range(4):
        q = rng.uniform(np.maximum(lower, -2.5), np.minimum(upper, 2.5))
        capacity = payload_capacity(model, q)
        expected = bisected_capacity(urdf, joints, ee, limits, q)
        assert math.isclose(capacity, expected, rel_tol=1e-9), (q, capacity, expected)
        torques = welded_torques(urdf, joints, ee, capacity, q)
        assert math.isclose(float(np.max(limit_ratio(torques, limits))), 1.0, rel_tol=1e-9)
        assert int(np.argmin(capacity_per_joint(model, q))) == \
            int(np.argmax(limit_ratio(torques, limits)))


def test_capacity_from_planned_terms_matches_bisection():
    """capacity_from_terms on g and J planned by compute_into (as the node does)."""
    joints, ee = ROBOTS['panda']
    urdf = urdf_from_file(urdf_path_from_robot_name('panda'))
    model = DynamicsModel.from_urdf(urdf, joints=list(joints))
    limits = effort_limits(model)
    rng = np.random.default_rng(6)
    plan = TermPlan(['tau', 'g', 'J'])
    for _ in range(3):
        q = rng.uniform(-1.5, 1.5, model.n)
        terms = model.compute_into(model.compute(q), q, rng.uniform(-1, 1, model.n),
                                   plan=plan)
        capacity = capacity_from_terms(terms.g, terms.J, model.gravity, limits)
        assert math.isclose(float(np.min(capacity)),
                            bisected_capacity(urdf, joints, ee, limits, q), rel_tol=1e-9)
    with pytest.raises(DimensionError):
        capacity_from_terms(np.zeros(6), terms.J, model.gravity, limits)


def test_capacity_counts_the_configured_payload_and_gravity():
    """A point-mass payload at the EE origin takes its own mass off the capacity."""
    urdf = urdf_from_file(urdf_path_from_robot_name('panda'))
    model = DynamicsModel.from_urdf(urdf, joints=list(PANDA_ARM))
    q = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 1.8, 0.7])
    bare = payload_capacity(model, q)
    assert 1.0 < bare < np.inf
    model.set_payload(1.0, (0.0, 0.0, 0.0))
    assert math.isclose(payload_capacity(model, q), bare - 1.0, rel_tol=1e-9)
    model.set_payload(0.0)
    # g(q) and a(q) are linear in g0: at half gravity the joints hold what they would
    # hold at full gravity with twice the limits.
    a = torques_per_kilogram(model, q)
    doubled = payload_capacity(model, q, limits=2.0 * effort_limits(model))
    model.gravity = (0.0, 0.0, -9.81 / 2.0)
    assert_allclose(torques_per_kilogram(model, q), a / 2.0, 1e-12, 'a at half gravity')
    assert math.isclose(payload_capacity(model, q), doubled, rel_tol=1e-9)
    assert doubled > bare


def test_capacity_is_zero_over_a_limit_and_infinite_when_nothing_is_loaded():
    """Already over a limit: 0. Gravity along every joint axis, or no limits: +inf."""
    urdf = planar_arm_urdf()
    model = DynamicsModel.from_urdf(urdf, gravity=PLANAR_GRAVITY)
    q = np.array([0.3, -0.4])
    g = model.gravity_torques(q)
    assert payload_capacity(model, q, limits=np.abs(g) * 0.99) == 0.0
    assert payload_capacity(model, q, limits=[np.inf, np.inf]) == np.inf
    within = payload_capacity(model, q, limits=np.abs(g) * 1.5)
    assert 0.0 < within < np.inf
    flat = DynamicsModel.from_urdf(urdf, gravity=(0.0, 0.0, -9.81))  # axes along gravity
    assert_allclose(torques_per_kilogram(flat, q), [0.0, 0.0], 1e-12, 'a')
    assert payload_capacity(flat, q) == np.inf
