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

"""Tests of manip_dynamics.core.model: every term of the equation of motion.

Each term is checked against a route that does not go through the package:
the seed's partial-Jacobian sum for B, the Christoffel symbols of numerical
dB/dq for C, Pinocchio's RNEA on a model loaded straight from
example-robot-data, numerical gradients of a potential energy summed by hand,
and Siciliano's closed-form two-link planar arm.
"""

import numpy as np
import pinocchio as pin
import pytest

from checks import assert_allclose
from checks import gradient
from checks import partial_derivative
from checks import PLANAR
from checks import planar_arm_urdf
from checks import PLANAR_GRAVITY
from checks import random_states
from checks import reference_model
from checks import reference_placement
from checks import virtual_work_torques
from manip_dynamics import DynamicsError
from manip_dynamics import DynamicsModel
from manip_dynamics import Friction
from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.errors import UnknownFrameError

LOCAL = pin.ReferenceFrame.LOCAL
TILTED_GRAVITY = (1.2, -6.0, -7.5)
"""A gravity vector with a component along every base axis [m/s^2]."""


class Robot:
    """One robot under test: how manip_dynamics builds it and an independent reference.

    Attributes:
        name: Label used in test ids.
        ref: Pinocchio model built without manip_dynamics, joints in URDF order.
        ee: Name of the expected end-effector frame.
        states: A few (q, qd, qdd) tuples inside the joint limits.
        model: The DynamicsModel with default options.
    """

    def __init__(self, name, build, ref, ee, seed):
        """Build the default model and draw the test states."""
        self.name = name
        self._build = build
        self.ref = ref
        self.ee = ee
        self.states = random_states(ref, 3, seed)
        self.model = build()

    def build(self, **options):
        """Build a fresh DynamicsModel of this robot with extra keyword options."""
        return self._build(**options)

    def reference_with_gravity(self, g0):
        """Return a copy of the reference model with gravity g0 [m/s^2]."""
        ref = self.ref.copy()
        ref.gravity = pin.Motion(np.asarray(g0, dtype=float), np.zeros(3))
        return ref


def build_planar(**options):
    """Build the planar arm with gravity in its plane unless told otherwise."""
    options.setdefault('gravity', PLANAR_GRAVITY)
    return DynamicsModel.from_urdf(planar_arm_urdf(), **options)


def planar_reference():
    """Return the planar arm's Pinocchio model, built from its URDF by Pinocchio itself."""
    ref = pin.buildModelFromXML(planar_arm_urdf())
    ref.gravity = pin.Motion(np.array(PLANAR_GRAVITY), np.zeros(3))
    return ref


@pytest.fixture(scope='module', params=['panda', 'ur5', 'planar'])
def robot(request):
    """Each robot of the suite: Panda (fingers locked), UR5 and the planar arm."""
    name = request.param
    if name == 'planar':
        return Robot(name, build_planar, planar_reference(), 'tip', seed=3)
    ee = {'panda': 'panda_hand', 'ur5': 'wrist_3_link'}[name]

    def build(**options):
        return DynamicsModel.from_robot_name(name, **options)

    return Robot(name, build, reference_model(name), ee, seed=len(name))


@pytest.fixture
def panda():
    """A fresh Panda model (7 arm joints), for tests that change its settings."""
    return DynamicsModel.from_robot_name('panda')


# -- routes written out from the seed -------------------------------------------------


def partial_jacobian_inertia(ref, q):
    """B(q) = sum_i m_i J_P^T J_P + J_O^T R_i I_i R_i^T J_O, from the seed.

    The columns of each link's CoM Jacobian are built from the joints' world
    axes: j_P = z x (p_l - p_j), j_O = z for a revolute joint, j_P = z,
    j_O = 0 for a prismatic one (the joint's twist carried to the CoM).
    """
    data = ref.createData()
    pin.computeJointJacobians(ref, data, q)
    axes = {}
    for j in range(1, ref.njoints):
        # The joint's own motion subspace, seen from its frame, rotated to base axes.
        S = pin.getJointJacobian(ref, data, j, LOCAL)[:, ref.joints[j].idx_v]
        R_j = data.oMi[j].rotation
        axes[j] = (R_j @ S[:3], R_j @ S[3:], data.oMi[j].translation)
    B = np.zeros((ref.nv, ref.nv))
    for i in range(1, ref.njoints):
        body = ref.inertias[i]
        R_i = data.oMi[i].rotation
        p_l = data.oMi[i].act(body.lever)
        J_P = np.zeros((3, ref.nv))
        J_O = np.zeros((3, ref.nv))
        for j in ref.supports[i][1:]:
            v, z, p_j = axes[j]
            col = ref.joints[j].idx_v
            J_P[:, col] = v + np.cross(z, p_l - p_j)
            J_O[:, col] = z
        B += body.mass * J_P.T @ J_P + J_O.T @ R_i @ body.inertia @ R_i.T @ J_O
    return B


def com_potential(ref, q):
    """U(q) = -sum_i m_i g0^T p_li over the moving links, with CoMs from link placements."""
    data = ref.createData()
    pin.forwardKinematics(ref, data, q)
    g0 = ref.gravity.linear
    return -sum(ref.inertias[i].mass * g0 @ data.oMi[i].act(ref.inertias[i].lever)
                for i in range(1, ref.njoints))


def christoffel(inertia, q, qd):
    """Return (C, Bdot) from numerical dB/dq_k.

    c_ij = sum_k 1/2 (dB_ij/dq_k + dB_ik/dq_j - dB_jk/dq_i) qd_k and
    Bdot = sum_k dB/dq_k qd_k.
    """
    D = np.array([partial_derivative(inertia, q, k) for k in range(len(q))])
    C = 0.5 * (np.einsum('kij,k->ij', D, qd) + np.einsum('jik,k->ij', D, qd)
               - np.einsum('ijk,k->ij', D, qd))
    return C, np.einsum('kij,k->ij', D, qd)


# -- B ------------------------------------------------------------------------------


def test_inertia_is_symmetric_positive_definite(robot):
    """B(q) is symmetric with positive eigenvalues at every test state."""
    for q, qd, _ in robot.states:
        B = robot.model.compute(q, qd).B
        assert_allclose(B, B.T, 1e-12, f'{robot.name}: B - B^T')
        eigenvalues = np.linalg.eigvalsh(B)
        assert eigenvalues.min() > 1e-6, f'{robot.name}: B not positive definite: {eigenvalues}'


def test_inertia_equals_partial_jacobian_sum(robot):
    """B(q) equals the seed's sum of per-link CoM partial Jacobians, via compute and inertia()."""
    for q, qd, _ in robot.states:
        expected = partial_jacobian_inertia(robot.ref, q)
        assert_allclose(robot.model.compute(q, qd).B, expected, 1e-10, f'{robot.name}: B')
        assert_allclose(robot.model.inertia(q), expected, 1e-10, f'{robot.name}: inertia(q)')


# -- C ------------------------------------------------------------------------------


def test_coriolis_matrix_equals_christoffel_symbols(robot):
    """C(q, qd) equals the Christoffel symbols of the first kind of a numerical dB/dq."""
    for q, qd, _ in robot.states:
        expected, _ = christoffel(robot.model.inertia, q, qd)
        assert_allclose(robot.model.compute(q, qd).C, expected, 1e-7, f'{robot.name}: C')
        assert_allclose(robot.model.coriolis_matrix(q, qd), expected, 1e-7,
                        f'{robot.name}: coriolis_matrix')


def test_bdot_minus_two_c_is_skew_symmetric(robot):
    """N = Bdot - 2C is skew-symmetric, Bdot being sum_k dB/dq_k qd_k numerically."""
    for q, qd, _ in robot.states:
        _, Bdot = christoffel(robot.model.inertia, q, qd)
        N = Bdot - 2.0 * robot.model.compute(q, qd).C
        assert_allclose(N + N.T, np.zeros_like(N), 1e-7, f'{robot.name}: N + N^T')
        assert abs(qd @ N @ qd) < 1e-7


def test_coriolis_torque_equals_rnea_without_gravity_and_acceleration(robot):
    """C qd = rnea(q, qd, 0) - rnea(q, 0, 0) on the reference model."""
    data = robot.ref.createData()
    zero = np.zeros(robot.ref.nv)
    for q, qd, _ in robot.states:
        expected = (pin.rnea(robot.ref, data, q, qd, zero)
                    - pin.rnea(robot.ref, data, q, zero, zero))
        terms = robot.model.compute(q, qd)
        assert_allclose(terms.coriolis, expected, 1e-9, f'{robot.name}: C qd')
        assert_allclose(terms.C @ qd, expected, 1e-9, f'{robot.name}: C @ qd')


# -- g and U ------------------------------------------------------------------------


def test_gravity_equals_rnea_at_rest(robot):
    """g(q) = rnea(q, 0, 0) on the reference model, via compute and gravity_torques()."""
    data = robot.ref.createData()
    zero = np.zeros(robot.ref.nv)
    for q, qd, _ in robot.states:
        expected = pin.rnea(robot.ref, data, q, zero, zero)
        assert_allclose(robot.model.compute(q, qd).g, expected, 1e-9, f'{robot.name}: g')
        assert_allclose(robot.model.gravity_torques(q), expected, 1e-9,
                        f'{robot.name}: gravity_torques')


def test_gravity_is_gradient_of_potential_energy(robot):
    """g = dU/dq numerically, U = -sum m_i g0^T p_li summed by hand; U matches terms.potential."""
    for q, qd, _ in robot.states:
        terms = robot.model.compute(q, qd)
        assert_allclose(terms.g, gradient(lambda x: com_potential(robot.ref, x), q), 1e-6,
                        f'{robot.name}: g vs dU/dq')
        U = com_potential(robot.ref, q)
        assert_allclose(terms.potential, U, 1e-9, f'{robot.name}: potential')
        assert_allclose(robot.model.potential_energy(q), U, 1e-9, f'{robot.name}: U(q)')


def test_non_default_gravity_vector(robot):
    """A tilted gravity vector changes g and U as RNEA and dU/dq say."""
    model = robot.build(gravity=TILTED_GRAVITY)
    ref = robot.reference_with_gravity(TILTED_GRAVITY)
    data = ref.createData()
    zero = np.zeros(ref.nv)
    assert_allclose(model.gravity, TILTED_GRAVITY, 0.0, 'gravity property')
    for q, qd, qdd in robot.states:
        terms = model.compute(q, qd, qdd)
        assert_allclose(terms.g, pin.rnea(ref, data, q, zero, zero), 1e-9, 'g vs rnea')
        assert_allclose(terms.g, gradient(lambda x: com_potential(ref, x), q), 1e-6,
                        'g vs dU/dq')
        assert_allclose(terms.potential, com_potential(ref, q), 1e-9, 'potential')
        assert_allclose(terms.tau, pin.rnea(ref, data, q, qd, qdd), 1e-8, 'tau vs rnea')


def test_gravity_setter_applies_to_later_computations(panda):
    """Setting model.gravity changes g; gravity reversed reverses g."""
    q = np.array([0.1, -0.4, 0.3, -1.9, 0.2, 1.4, 0.6])
    g_down = panda.gravity_torques(q)
    panda.gravity = (0.0, 0.0, 9.81)
    assert_allclose(panda.gravity, [0.0, 0.0, 9.81], 0.0, 'gravity property')
    assert_allclose(panda.gravity_torques(q), -g_down, 1e-12, 'g with gravity reversed')
    assert abs(np.linalg.norm(g_down)) > 1.0


# -- T and armature -----------------------------------------------------------------


def test_kinetic_energy(robot):
    """T = 1/2 qd^T B qd equals Pinocchio's computeKineticEnergy (armature zero)."""
    assert not robot.ref.armature.any()
    data = robot.ref.createData()
    for q, qd, _ in robot.states:
        terms = robot.model.compute(q, qd)
        expected = pin.computeKineticEnergy(robot.ref, data, q, qd)
        assert_allclose(terms.kinetic, expected, 1e-10, f'{robot.name}: T')
        B = partial_jacobian_inertia(robot.ref, q)
        assert_allclose(terms.kinetic, 0.5 * qd @ B @ qd, 1e-10, f'{robot.name}: 1/2 qd B qd')
    assert robot.model.compute(robot.states[0][0]).kinetic == 0.0


def test_armature_adds_to_inertia_diagonal_and_kinetic_energy(robot):
    """Armature a: B = B_links + diag(a), T = T_links + 1/2 sum a qd^2, tau gains a qdd."""
    n = robot.ref.nv
    armature = np.linspace(0.05, 0.4, n)
    model = robot.build(armature=armature)
    assert_allclose(model.armature, armature, 0.0, 'armature property')
    data = robot.ref.createData()
    for q, qd, qdd in robot.states:
        terms = model.compute(q, qd, qdd)
        assert_allclose(terms.B, partial_jacobian_inertia(robot.ref, q) + np.diag(armature),
                        1e-10, 'B with armature')
        T_links = pin.computeKineticEnergy(robot.ref, data, q, qd)
        assert_allclose(terms.kinetic, T_links + 0.5 * armature @ qd**2, 1e-10,
                        'T with armature')
        assert_allclose(terms.tau, pin.rnea(robot.ref, data, q, qd, qdd) + armature * qdd,
                        1e-8, 'tau with armature')


def test_armature_setter(panda):
    """Setting model.armature later changes B's diagonal by exactly the new values."""
    q = np.array([0.3, 0.2, -0.5, -1.2, 0.4, 1.0, -0.3])
    B0 = panda.inertia(q)
    armature = [0.0, 0.5, 0.0, 0.25, 0.0, 0.0, 1.0]
    panda.armature = armature
    assert_allclose(panda.inertia(q) - B0, np.diag(armature), 1e-12, 'B change')


# -- tau ----------------------------------------------------------------------------


def test_tau_equals_rnea_plus_friction_plus_external(robot):
    """Tau = rnea(q, qd, qdd) + F_v qd + F_s sign(qd) + virtual-work torques of h_e."""
    n = robot.ref.nv
    viscous = np.linspace(0.2, 1.5, n)
    coulomb = np.linspace(0.8, 0.1, n)
    friction = Friction(viscous, coulomb)
    placement = reference_placement(robot.ref, robot.ee)
    data = robot.ref.createData()
    rng = np.random.default_rng(11)
    for q, qd, qdd in robot.states:
        h_e = rng.normal(0.0, 5.0, 6)
        terms = robot.model.compute(q, qd, qdd, h_e=h_e, friction=friction)
        expected = (pin.rnea(robot.ref, data, q, qd, qdd) + viscous * qd
                    + coulomb * np.sign(qd) + virtual_work_torques(placement, q, h_e))
        assert_allclose(terms.tau, expected, 1e-6, f'{robot.name}: tau')
        assert_allclose(terms.friction, viscous * qd + coulomb * np.sign(qd), 1e-12,
                        f'{robot.name}: friction term')
        assert_allclose(terms.B @ qdd + terms.coriolis + terms.g + terms.friction
                        + terms.external, terms.tau, 1e-9, f'{robot.name}: sum of terms')


def test_defaults_are_rest_without_wrench(robot):
    """compute(q) alone means qd = qdd = 0, no wrench, no friction: tau = g."""
    q = robot.states[0][0]
    terms = robot.model.compute(q)
    zero = np.zeros(robot.ref.nv)
    assert_allclose(terms.qd, zero, 0.0, 'qd')
    assert_allclose(terms.qdd, zero, 0.0, 'qdd')
    assert_allclose(terms.external, zero, 0.0, 'external')
    assert_allclose(terms.friction, zero, 0.0, 'friction')
    assert_allclose(terms.h_e, np.zeros(6), 0.0, 'h_e')
    assert terms.J is None
    assert_allclose(terms.tau, pin.rnea(robot.ref, robot.ref.createData(), q, zero, zero),
                    1e-9, 'tau at rest')


def test_terms_are_fresh_arrays(panda):
    """Terms kept from one call survive later calls and the caller reusing its buffers."""
    q = np.array([0.1, -0.3, 0.2, -1.5, 0.1, 1.2, 0.4])
    qd = np.linspace(-1.0, 1.0, 7)
    qdd = np.linspace(0.5, -0.5, 7)
    h_e = np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])
    first = panda.compute(q, qd, qdd, h_e=h_e)
    kept = {name: np.copy(getattr(first, name)) for name in first.__slots__}
    q[:] = 0.7
    qd[:] = -2.0
    qdd[:] = 3.0
    h_e[:] = 9.0
    second = panda.compute(q, qd, qdd, h_e=h_e)
    second.B[:] = 0.0
    for name, value in kept.items():
        assert_allclose(getattr(first, name), value, 0.0, f'kept terms.{name}')
    assert_allclose(panda.compute(q, qd, qdd, h_e=h_e).B, partial_jacobian_inertia(
        reference_model('panda'), q), 1e-10, 'B after the caller zeroed an earlier B')


# -- the two-link planar arm in closed form (Siciliano et al., Sec. 7.3.2) ------------


PLANAR_STATES = [
    ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0)),
    ((0.4, -0.9), (1.3, -0.7), (0.5, 2.0)),
    ((-1.2, 1.5707963267948966), (-2.0, 0.4), (-1.0, 0.3)),
    ((2.5, 2.9), (0.6, 1.8), (2.2, -1.4)),
    ((-2.8, -0.3), (-0.2, -1.5), (0.0, 0.0)),
]


def planar_closed_form(q, qd):
    """Return B, C, g, U and the tip Jacobian of the planar arm, written by hand."""
    p = PLANAR
    c1, s1 = np.cos(q[0]), np.sin(q[0])
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    c12, s12 = np.cos(q[0] + q[1]), np.sin(q[0] + q[1])
    b11 = (p['I1'] + p['m1'] * p['l1']**2 + p['I2']
           + p['m2'] * (p['a1']**2 + p['l2']**2 + 2.0 * p['a1'] * p['l2'] * c2))
    b12 = p['I2'] + p['m2'] * (p['l2']**2 + p['a1'] * p['l2'] * c2)
    b22 = p['I2'] + p['m2'] * p['l2']**2
    h = -p['m2'] * p['a1'] * p['l2'] * s2
    B = np.array([[b11, b12], [b12, b22]])
    C = np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])
    g = np.array([(p['m1'] * p['l1'] + p['m2'] * p['a1']) * p['g'] * c1
                  + p['m2'] * p['l2'] * p['g'] * c12,
                  p['m2'] * p['l2'] * p['g'] * c12])
    U = p['g'] * (p['m1'] * p['l1'] * s1 + p['m2'] * (p['a1'] * s1 + p['l2'] * s12))
    J = np.array([[-p['a1'] * s1 - p['a2'] * s12, -p['a2'] * s12],
                  [p['a1'] * c1 + p['a2'] * c12, p['a2'] * c12],
                  [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
    return B, C, g, U, J


@pytest.fixture(scope='module')
def planar():
    """The planar arm, gravity along -y of its base."""
    return build_planar()


@pytest.mark.parametrize('q, qd, qdd', PLANAR_STATES)
def test_planar_arm_matches_closed_form(planar, q, qd, qdd):
    """B, C, g, C qd, T, U and tau of the planar arm equal Siciliano's closed form."""
    q, qd, qdd = np.array(q), np.array(qd), np.array(qdd)
    B, C, g, U, _ = planar_closed_form(q, qd)
    terms = planar.compute(q, qd, qdd)
    assert_allclose(terms.B, B, 1e-12, 'B')
    assert_allclose(terms.C, C, 1e-12, 'C')
    assert_allclose(terms.g, g, 1e-12, 'g')
    assert_allclose(terms.coriolis, C @ qd, 1e-12, 'C qd')
    assert_allclose(terms.kinetic, 0.5 * qd @ B @ qd, 1e-12, 'T')
    assert_allclose(terms.potential, U, 1e-12, 'U')
    assert_allclose(terms.tau, B @ qdd + C @ qd + g, 1e-12, 'tau')


@pytest.mark.parametrize('q, qd, qdd', PLANAR_STATES)
def test_planar_arm_jacobian_and_tip_placement(planar, q, qd, qdd):
    """The tip's placement and geometric Jacobian in base axes equal the closed form."""
    q = np.array(q)
    _, _, _, _, J = planar_closed_form(q, qd)
    R, p = planar.frame_placement(q, 'tip')
    a1, a2 = PLANAR['a1'], PLANAR['a2']
    angle = q[0] + q[1]
    assert_allclose(p, [a1 * np.cos(q[0]) + a2 * np.cos(angle),
                        a1 * np.sin(q[0]) + a2 * np.sin(angle), 0.0], 1e-12, 'tip position')
    assert_allclose(R, [[np.cos(angle), -np.sin(angle), 0.0],
                        [np.sin(angle), np.cos(angle), 0.0], [0.0, 0.0, 1.0]], 1e-12, 'tip R')
    assert_allclose(planar.jacobian(q), J, 1e-12, 'J(q)')
    assert_allclose(planar.jacobian(q, 'tip'), J, 1e-12, 'J(q, tip)')
    assert planar.end_effector_frame == 'tip'
    assert planar.base_frame == 'base'


def test_planar_arm_gravity_in_the_plane_matters(planar):
    """With gravity along -y the horizontal arm needs the full static torque, vertical none."""
    p = PLANAR
    horizontal = planar.gravity_torques([0.0, 0.0])
    assert_allclose(horizontal, [(p['m1'] * p['l1'] + p['m2'] * (p['a1'] + p['l2'])) * p['g'],
                                 p['m2'] * p['l2'] * p['g']], 1e-12, 'g horizontal')
    assert_allclose(planar.gravity_torques([np.pi / 2, 0.0]), [0.0, 0.0], 1e-12, 'g vertical')
    flat = build_planar(gravity=(0.0, 0.0, -9.81))
    assert_allclose(flat.gravity_torques([0.3, 0.5]), [0.0, 0.0], 1e-12,
                    'g with gravity normal to the plane')


# -- errors -------------------------------------------------------------------------


@pytest.mark.parametrize('what', ['q', 'qd', 'qdd'])
@pytest.mark.parametrize('shape', [(6,), (8,), (7, 1), ()])
def test_wrong_length_state_vector_raises(panda, what, shape):
    """A q, qd or qdd of the wrong length raises DimensionError naming it and the joints."""
    state = {'q': np.zeros(7), 'qd': np.zeros(7), 'qdd': np.zeros(7)}
    state[what] = np.zeros(shape)
    with pytest.raises(DimensionError) as info:
        panda.compute(**state)
    message = str(info.value)
    assert message.startswith(f'{what} (panda_joint1, '), message
    assert 'expected length 7' in message


def test_wrong_length_in_single_term_methods_raises(panda):
    """inertia, coriolis_matrix, gravity_torques, jacobian, ... check the length too."""
    short = np.zeros(6)
    calls = [lambda: panda.inertia(short), lambda: panda.gravity_torques(short),
             lambda: panda.potential_energy(short), lambda: panda.jacobian(short),
             lambda: panda.frame_placement(short, 'panda_hand'),
             lambda: panda.configuration(short),
             lambda: panda.coriolis_matrix(np.zeros(7), short)]
    for call in calls:
        with pytest.raises(DimensionError, match='expected length 7, got 6'):
            call()


@pytest.mark.parametrize('what', ['q', 'qd', 'qdd'])
@pytest.mark.parametrize('bad', [np.nan, np.inf, -np.inf])
def test_non_finite_state_raises(panda, what, bad):
    """NaN or Inf in q, qd or qdd raises NonFiniteError naming the vector, index and joint."""
    state = {'q': np.zeros(7), 'qd': np.zeros(7), 'qdd': np.zeros(7)}
    state[what][3] = bad
    with pytest.raises(NonFiniteError) as info:
        panda.compute(**state)
    message = str(info.value)
    assert message.startswith(f'{what}: non-finite'), message
    assert 'index 3 (panda_joint4)' in message


def test_unknown_end_effector_frame_raises():
    """An end_effector_frame that is not a frame raises UnknownFrameError naming it."""
    with pytest.raises(UnknownFrameError) as info:
        DynamicsModel.from_robot_name('panda', end_effector_frame='panda_gripper_tip')
    message = str(info.value)
    assert message.startswith('end_effector_frame: '), message
    assert "'panda_gripper_tip'" in message
    assert 'panda_hand' in message


def test_unknown_frame_in_jacobian_and_placement_raises(panda):
    """jacobian() and frame_placement() name an unknown frame."""
    for call in (lambda: panda.jacobian(np.zeros(7), 'nowhere'),
                 lambda: panda.frame_placement(np.zeros(7), 'nowhere')):
        with pytest.raises(UnknownFrameError, match="unknown frame 'nowhere'"):
            call()


@pytest.mark.parametrize('bad, expected', [(-0.1, 'must be finite and >= 0'),
                                           (np.nan, 'must be finite and >= 0')])
def test_invalid_armature_raises(panda, bad, expected):
    """A negative or NaN armature raises at construction and in the setter, naming the joint."""
    armature = np.zeros(7)
    armature[2] = bad
    with pytest.raises(InvalidParameterError) as info:
        DynamicsModel.from_robot_name('panda', armature=armature)
    assert str(info.value).startswith('armature[2] (panda_joint3): ' + expected)
    before = panda.armature
    with pytest.raises(InvalidParameterError, match=r'armature\[2\] \(panda_joint3\)'):
        panda.armature = armature
    assert_allclose(panda.armature, before, 0.0, 'armature after a refused update')


def test_wrong_length_armature_raises(panda):
    """An armature with one value per joint missing raises DimensionError naming armature."""
    with pytest.raises(DimensionError, match='armature: expected length 7'):
        DynamicsModel.from_robot_name('panda', armature=[0.1] * 6)
    with pytest.raises(DimensionError, match='armature: expected length 7'):
        panda.armature = [0.1] * 8


@pytest.mark.parametrize('bad, error, expected', [
    ((0.0, -9.81), DimensionError, 'gravity: expected length 3, got 2'),
    ((0.0, 0.0, 0.0, -9.81), DimensionError, 'gravity: expected length 3, got 4'),
    ((0.0, np.nan, -9.81), NonFiniteError, 'gravity: non-finite value (NaN or Inf) at index 1'),
    ((0.0, 0.0, -np.inf), NonFiniteError, 'gravity: non-finite value (NaN or Inf) at index 2'),
])
def test_invalid_gravity_raises(panda, bad, error, expected):
    """A gravity of the wrong length or non-finite raises; a refused update changes nothing."""
    with pytest.raises(error) as info:
        DynamicsModel.from_robot_name('panda', gravity=bad)
    assert str(info.value) == expected
    with pytest.raises(error):
        panda.gravity = bad
    assert_allclose(panda.gravity, [0.0, 0.0, -9.81], 0.0, 'gravity after a refused update')


def test_every_error_is_a_dynamics_error_and_a_value_error(panda):
    """The package's errors are one family: DynamicsError, itself a ValueError."""
    for call in (lambda: panda.compute(np.zeros(3)),
                 lambda: panda.compute(np.full(7, np.nan)),
                 lambda: panda.jacobian(np.zeros(7), 'nowhere'),
                 lambda: DynamicsModel.from_robot_name('panda', gravity=[1.0])):
        with pytest.raises(DynamicsError) as info:
            call()
        assert isinstance(info.value, ValueError)
