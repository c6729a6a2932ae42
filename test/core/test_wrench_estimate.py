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

"""Tests of manip_dynamics.core.wrench_estimate: h_e back from tau_ext = J^T h_e, or a reason.

The torques of a known wrench come from the principle of virtual work on a
reference Pinocchio model (finite differences, no Jacobian), so recovering
the wrench from the package's Jacobian compares two routes. Refusals are
checked physically: a reported unobservable direction must load no joint
(J^T u = 0), and at the UR5's wrist singularity it must be a force along a
line that meets every joint axis (a force on such a line does no virtual
work), with the joint axes read from the reference model.
"""

import math

import numpy as np
import pinocchio as pin
import pytest

from checks import assert_allclose
from checks import random_states
from checks import reference_model
from checks import reference_placement
from checks import virtual_work_torques
from manip_dynamics import DynamicsModel
from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.wrench import WRENCH_LABELS
from manip_dynamics.core.wrench_estimate import describe_directions
from manip_dynamics.core.wrench_estimate import estimate_wrench

EE = {'panda': 'panda_hand', 'ur5': 'wrist_3_link'}
UR5_WRIST_SINGULAR = np.array([0.3, -1.2, 1.5, -1.8, 0.0, 0.4])  # wrist_2 = 0


def well_conditioned_poses(name, count, seed):
    """Return (model, reference, poses) with J's singular values within a factor 20."""
    model = DynamicsModel.from_robot_name(name)
    ref = reference_model(name)
    poses = []
    for q, _, _ in random_states(ref, 200, seed):
        s = np.linalg.svd(model.jacobian(q), compute_uv=False)
        if s[-1] > 0.05 * s[0]:
            poses.append(q)
        if len(poses) == count:
            break
    return model, ref, poses


@pytest.mark.parametrize('name', ['panda', 'ur5'])
def test_recovers_a_known_wrench_exactly_without_damping(name):
    """lambda = 0: the wrench whose virtual-work torques are given comes back."""
    model, ref, poses = well_conditioned_poses(name, 5, seed=11)
    placement = reference_placement(ref, EE[name])
    rng = np.random.default_rng(5)
    for q in poses:
        h_e = np.concatenate([rng.normal(0.0, 20.0, 3), rng.normal(0.0, 2.0, 3)])
        tau = virtual_work_torques(placement, q, h_e)
        result = estimate_wrench(model.jacobian(q), tau)
        assert result.ok and result.reason == '' and result.unobservable == ()
        assert_allclose(result.wrench, h_e, 1e-5 * (1.0 + np.abs(h_e).max()), f'{name} h_e')
        s = np.linalg.svd(model.jacobian(q), compute_uv=False)
        assert result.sigma_min == pytest.approx(s[-1]) and result.sigma_max == pytest.approx(s[0])
        assert result.condition == pytest.approx(s[0] / s[-1])
        assert result.amplification == pytest.approx(1.0 / s[-1])


@pytest.mark.parametrize('name', ['panda', 'ur5'])
def test_small_damping_is_the_closed_form_and_close_to_the_wrench(name):
    """lambda > 0 is (J J^T + lambda^2 I)^-1 J tau; its bias is at most lambda^2 / sigma_min^2."""
    model, ref, poses = well_conditioned_poses(name, 4, seed=12)
    rng = np.random.default_rng(6)
    lam = 0.02
    for q in poses:
        J = model.jacobian(q)
        h_e = np.concatenate([rng.normal(0.0, 20.0, 3), rng.normal(0.0, 2.0, 3)])
        tau = J.T @ h_e
        result = estimate_wrench(J, tau, damping=lam)
        closed = np.linalg.solve(J @ J.T + lam ** 2 * np.eye(6), J @ tau)
        assert_allclose(result.wrench, closed, 1e-9 * np.abs(h_e).max(), 'closed form')
        error = np.linalg.norm(result.wrench - h_e)
        bound = lam ** 2 / result.sigma_min ** 2 * np.linalg.norm(h_e)
        assert 0.0 < error <= bound * 1.0001
        assert result.amplification <= 1.0 / (2.0 * lam) + 1e-9


def test_three_joint_panda_is_refused_naming_the_directions():
    """n = 3 < 6: no wrench; the reason names 3 directions that load no joint."""
    model = DynamicsModel.from_robot_name(
        'panda', joints=['panda_joint1', 'panda_joint2', 'panda_joint4'])
    q = np.array([0.3, -0.5, -1.7])
    J = model.jacobian(q)
    h_e = np.array([3.0, -4.0, 10.0, 0.5, 0.2, -0.1])
    result = estimate_wrench(J, J.T @ h_e)
    assert result.wrench is None and not result.ok
    assert 'only 3 joint(s) for 6 wrench direction(s)' in result.reason
    assert len(result.unobservable) == 3 and result.null_space.shape == (3, 6)
    for text in result.unobservable:
        assert text in result.reason
    assert_allclose(result.null_space @ J, np.zeros((3, 3)), 1e-12, 'J^T u = 0')
    assert_allclose(result.null_space @ result.null_space.T, np.eye(3), 1e-12, 'orthonormal')
    assert result.sigma_min == 0.0 and math.isinf(result.condition)
    # The suggested subset works when the moment really is zero.
    assert "directions ['force.x', 'force.y', 'force.z']" in result.reason
    force = np.array([3.0, -4.0, 10.0, 0.0, 0.0, 0.0])
    subset = estimate_wrench(J, J.T @ force, directions=('force.z', 'force.x', 'force.y'))
    assert subset.ok and subset.directions == ('force.x', 'force.y', 'force.z')
    assert_allclose(subset.wrench, force, 1e-9, 'force alone')


def test_ur5_wrist_singularity_names_an_invisible_force_line():
    """wrist_2 = 0: one direction, a force on a line meeting all six joint axes."""
    model = DynamicsModel.from_robot_name('ur5')
    J = model.jacobian(UR5_WRIST_SINGULAR)
    result = estimate_wrench(J, np.ones(6))
    assert result.wrench is None and 'singular configuration' in result.reason
    assert len(result.unobservable) == 1 and 'a force along' in result.reason
    u = result.null_space[0]
    assert_allclose(J.T @ u, np.zeros(6), 1e-12, 'J^T u')
    f, mu = u[:3], u[3:]
    assert abs(f @ mu) < 1e-9 * (f @ f), 'a pure force (no pitch)'
    ref = reference_model('ur5')
    data = ref.createData()
    pin.computeJointJacobians(ref, data, UR5_WRIST_SINGULAR)
    fid = ref.getFrameId(EE['ur5'])
    pin.updateFramePlacements(ref, data)
    origin = data.oMf[fid].translation
    point = origin + np.cross(f, mu) / (f @ f)  # on the line, in the base frame
    d = f / np.linalg.norm(f)
    for j in range(1, ref.njoints):
        axis_point = data.oMi[j].translation
        axis = data.J[3:, ref.joints[j].idx_v]  # the joint's angular velocity direction
        normal = np.cross(d, axis)
        gap = 0.0 if np.linalg.norm(normal) < 1e-9 else \
            abs((axis_point - point) @ normal) / np.linalg.norm(normal)
        assert gap < 1e-9, f'line misses the axis of {ref.names[j]} by {gap:.2e} m'
    # Away from the singularity the same arm is accepted.
    q = UR5_WRIST_SINGULAR + np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    assert estimate_wrench(model.jacobian(q), np.ones(6)).ok


def test_stretched_panda_cannot_see_a_moment_about_x():
    """At q = 0 every Panda axis is along base z or y: a moment about x loads no joint."""
    model = DynamicsModel.from_robot_name('panda')
    result = estimate_wrench(model.jacobian(np.zeros(7)), np.ones(7))
    assert result.wrench is None
    assert result.unobservable == ('torque.x',)
    assert 'a moment about (1, 0, 0)' in result.reason
    assert 'the forces alone are observable' in result.reason


def test_never_nan_or_inf_for_huge_or_zero_inputs():
    """Zero torques give zero; extreme scales give a finite wrench or a refusal with a reason."""
    model = DynamicsModel.from_robot_name('ur5')
    q = UR5_WRIST_SINGULAR + np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    J = model.jacobian(q)
    zero = estimate_wrench(J, np.zeros(6))
    assert zero.ok and not zero.wrench.any()
    cases = [(J, np.full(6, 1e300)), (J * 1e300, np.full(6, 1e-300)), (J * 1e-300, np.ones(6)),
             (J, np.full(6, 1.7e308)), (J * 1e-300, np.full(6, 1e300)), (np.zeros((6, 6)),
                                                                         np.ones(6))]
    for Jx, tau in cases:
        with np.errstate(over='raise', invalid='raise', divide='raise'):
            result = estimate_wrench(Jx, tau, damping=1e-3)
        if result.ok:
            assert np.isfinite(result.wrench).all()
        else:
            assert result.reason
    assert 'overflows' in estimate_wrench(J * 1e-300, np.full(6, 1e300)).reason
    assert 'J is zero' in estimate_wrench(np.zeros((6, 6)), np.ones(6)).reason
    huge = estimate_wrench(J * 1e300, J.T @ np.arange(6.0) * 1e-300)
    assert huge.ok and np.isfinite(huge.wrench).all()


def test_in_axes_expresses_the_wrench_in_the_end_effector_frame():
    """J_local^T h_local = tau: the wrench in EE axes fits the LOCAL Jacobian (reference model)."""
    model, ref, poses = well_conditioned_poses('panda', 3, seed=13)
    data = ref.createData()
    fid = ref.getFrameId(EE['panda'])
    rng = np.random.default_rng(7)
    for q in poses:
        h_e = rng.normal(0.0, 5.0, 6)
        result = estimate_wrench(model.jacobian(q), model.jacobian(q).T @ h_e)
        R, _ = model.frame_placement(q, EE['panda'])
        local = result.in_axes(R)
        J_local = pin.computeFrameJacobian(ref, data, q, fid, pin.ReferenceFrame.LOCAL)
        assert_allclose(J_local.T @ local, model.jacobian(q).T @ h_e, 1e-9, 'J_local^T h_local')
        assert_allclose(np.concatenate([R @ local[:3], R @ local[3:]]), h_e, 1e-9, 'back')
    refused = estimate_wrench(model.jacobian(np.zeros(7)), np.ones(7))
    assert refused.in_axes(np.eye(3)) is None


def test_describe_directions_gives_pure_labels_and_combinations():
    """A pure axis shows as its label; a mix as 'label + c label'; any basis of the span."""
    assert describe_directions(np.eye(6)[[5]]) == ['torque.z']
    mix = np.array([[1.0, 0.0, 0.0, 0.0, -0.35, 0.0]])
    mix /= np.linalg.norm(mix)
    assert describe_directions(mix) == ['force.x - 0.35 torque.y']
    rotation = np.array([[0.6, 0.8], [-0.8, 0.6]])
    basis = rotation @ np.eye(6)[[2, 3]]
    assert describe_directions(basis) == ['force.z', 'torque.x']


@pytest.mark.parametrize('kwargs, error, match', [
    (dict(J=np.zeros((5, 7)), tau_ext=np.zeros(7)), DimensionError, 'Jacobian'),
    (dict(J=np.zeros(6), tau_ext=np.zeros(1)), DimensionError, 'Jacobian'),
    (dict(J=np.ones((6, 7)), tau_ext=np.zeros(6)), DimensionError, 'tau_ext'),
    (dict(J=np.full((6, 7), np.nan), tau_ext=np.zeros(7)), NonFiniteError, 'Jacobian'),
    (dict(J=np.ones((6, 7)), tau_ext=np.full(7, np.inf)), NonFiniteError, 'tau_ext'),
    (dict(J=np.ones((6, 7)), tau_ext=np.zeros(7), damping=-1.0), InvalidParameterError,
     'wrench_estimate_damping'),
    (dict(J=np.ones((6, 7)), tau_ext=np.zeros(7), damping=np.nan), InvalidParameterError,
     'wrench_estimate_damping'),
    (dict(J=np.ones((6, 7)), tau_ext=np.zeros(7), rcond=1.0), InvalidParameterError, 'rcond'),
    (dict(J=np.ones((6, 7)), tau_ext=np.zeros(7), directions=['force.w']),
     InvalidParameterError, 'directions'),
    (dict(J=np.ones((6, 7)), tau_ext=np.zeros(7), directions=['force.x', 'force.x']),
     InvalidParameterError, 'directions'),
    (dict(J=np.ones((6, 7)), tau_ext=np.zeros(7), directions=[]), InvalidParameterError,
     'directions'),
])
def test_arguments_are_validated(kwargs, error, match):
    """Shapes, NaN/Inf, damping, rcond and labels raise DynamicsError subclasses."""
    with pytest.raises(error, match=match):
        estimate_wrench(**kwargs)


def test_labels_are_the_wrench_convention():
    """The directions are named as the wrench components are everywhere else."""
    assert estimate_wrench(np.eye(6), np.ones(6)).directions == WRENCH_LABELS
