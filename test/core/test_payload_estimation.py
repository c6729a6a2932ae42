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

"""Payload estimation on simulated arms carrying a payload the model does not know.

The "true" arm is a URDF with the payload welded to the end effector, loaded
by Pinocchio without manip_dynamics: its inverse dynamics are the measured
efforts (plus seeded noise). The model is the bare arm (or one with another
payload configured), and the residual fed to the estimator is the package's
tau_ext = tau_meas - (B qdd + C qd + g) of that model, as the node computes it.
The regressor is checked against finite differences of the payload's potential.
Last, a PD-controlled Panda (test/payload_pd_arm.py) that, like a real arm, is still
settling when it arrives at a pose and is held there only about a second.
"""

import functools
import math
import re

import numpy as np
import pinocchio as pin
import pytest

from checks import assert_allclose
from checks import gradient
from checks import PANDA_ARM
from checks import planar_arm_urdf
from checks import PLANAR_GRAVITY
from checks import reference_model_from_urdf
from checks import reference_placement
from checks import UR5_ARM
from checks import welded_urdf
from manip_dynamics import DynamicsModel
from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.payload import payload_regressor
from manip_dynamics.core.payload_estimation import PayloadEstimator
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from payload_pd_arm import bare_panda
from payload_pd_arm import estimator_samples
from payload_pd_arm import PAYLOAD as PD_PAYLOAD
from payload_pd_arm import PDPanda
from payload_poses import SIX_POSES

RATE = 100.0      # joint_states rate of the simulation [Hz]
NOISE = 0.05      # effort noise [N·m]
QD_NOISE = 1e-3   # velocity noise of a still arm [rad/s]
INERTIA = (0.004, 0.0002, 0.0, 0.003, -0.0001, 0.002)  # true, not observable statically

ARMS = {
    # name: joints, end-effector link, a pose, tilts of it giving 6 orientations,
    # the true payload (mass [kg], com [m])
    'panda': (PANDA_ARM, 'panda_hand', (0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8),
              ((0, 0, 0, 0, 0, 0, 0), (0, 0, 0, 0, 1.2, 0, 0), (0, 0, 0, 0, -1.2, 0, 0),
               (0, 0, 0, 0, 0, -1.0, 0), (0, 0, 0, 0, 0, 0.9, 0), (0, 0, 0, 0, 1.0, -0.5, 1.5)),
              (1.5, (0.03, -0.02, 0.07))),
    'ur5': (UR5_ARM, 'wrist_3_link', (0.3, -1.4, 1.6, -1.8, -1.57, 0.2),
            ((0, 0, 0, 0, 0, 0), (0, 0, 0, 1.0, 0, 0), (0, 0, 0, -1.0, 0, 0),
             (0, 0, 0, 0, 1.1, 0), (0, 0, 0, 0.6, -0.9, 1.2), (0, 0, 0, -0.5, 0.7, -1.5)),
            (2.2, (0.01, 0.04, 0.05))),
}


class Arm:
    """The true arm (Pinocchio on a welded URDF) and the model the estimator is given."""

    def __init__(self, name, mass=None, com=None, configured=None):
        """Build arm ``name`` carrying (mass, com) (default: its ARMS payload)."""
        joints, self.ee, home, tilts, (m, c) = ARMS[name]
        self.joints = list(joints)
        self.mass = m if mass is None else mass
        self.com = np.array(c if com is None else com, dtype=float)
        self.poses = [np.add(home, tilt) for tilt in tilts]
        urdf = urdf_from_file(urdf_path_from_robot_name(name))
        if self.mass > 0.0:
            true_urdf = welded_urdf(urdf, self.ee, self.mass, self.com, INERTIA)
        else:
            true_urdf = urdf
        self.true = reference_model_from_urdf(true_urdf, self.joints)
        self.true_data = self.true.createData()
        self.model = DynamicsModel.from_urdf(urdf, joints=self.joints)
        if configured is not None:
            self.model.set_payload(*configured)

    def residual(self, q, qd, qdd, rng, bias=0.0, noise=NOISE):
        """tau_meas (true inverse dynamics + noise) minus the model's torques."""
        tau = pin.rnea(self.true, self.true_data, q, qd, qdd)
        tau = tau + rng.normal(0.0, noise, len(q)) + bias
        return tau - self.model.compute(q, qd, qdd).tau

    def feed(self, estimator, poses=None, seed=0, hold=1.0, t=0.0, move=1.0, bias=None,
             moving_offset=0.0, qd_none=False, noise=NOISE):
        """Hold each pose for ``hold`` s and move between them in ``move`` s; return t."""
        rng = np.random.default_rng(seed)
        poses = self.poses if poses is None else poses
        previous = None
        for k, q in enumerate(poses):
            if previous is not None and move > 0.0:
                steps = int(move * RATE)
                for i in range(1, steps):  # smooth cosine move: qd = 0 at both ends
                    s = i / steps
                    dq = q - previous
                    qi = previous + dq * 0.5 * (1.0 - math.cos(math.pi * s))
                    qdi = dq * 0.5 * math.pi / move * math.sin(math.pi * s)
                    qddi = dq * 0.5 * (math.pi / move) ** 2 * math.cos(math.pi * s)
                    r = self.residual(qi, qdi, qddi, rng) + moving_offset
                    estimator.add(t, qi, None if qd_none else qdi, r)
                    t += 1.0 / RATE
            b = 0.0 if bias is None else bias[k]
            for _ in range(int(hold * RATE)):
                qd = rng.normal(0.0, QD_NOISE, len(q))
                estimator.add(t, q, None if qd_none else qd,
                              self.residual(q, qd, np.zeros(len(q)), rng, b, noise))
                t += 1.0 / RATE
            previous = q
        return t


@pytest.fixture(scope='module', params=sorted(ARMS))
def arm(request):
    """Each simulated arm with its default payload, unknown to the model."""
    return Arm(request.param)


def test_regressor_is_the_gradient_of_the_payload_potential(arm):
    """Y(q) phi = dU/dq with U = -m g0^T (p_ee + R_ee c), and = g_true - g_bare."""
    placement = reference_placement(arm.true, arm.ee)
    g0 = arm.model.gravity
    m, c = arm.mass, arm.com
    bare = reference_model_from_urdf(arm.model.urdf, arm.joints)
    rng = np.random.default_rng(2)
    for _ in range(3):
        q = rng.uniform(-1.5, 1.5, len(arm.joints))

        def potential(x):
            R, p = placement(x)
            return -m * g0 @ (p + R @ c)

        Y = payload_regressor(arm.model, q)
        phi = np.concatenate(([m], m * c))
        assert_allclose(Y @ phi, gradient(potential, q), 1e-7, 'Y phi vs dU/dq')
        difference = pin.computeGeneralizedGravity(arm.true, arm.true.createData(), q) - \
            pin.computeGeneralizedGravity(bare, bare.createData(), q)
        assert_allclose(Y @ phi, difference, 1e-11, 'Y phi vs g_true - g_bare')


def test_estimate_recovers_a_payload_the_model_does_not_know(arm):
    """Six orientations held 1 s at 100 Hz, 0.05 N·m noise: mass within 1 %, CoM 1 mm."""
    estimator = PayloadEstimator(arm.model)
    arm.feed(estimator)
    result = estimator.estimate()
    assert result.success, result.message
    assert result.poses == 6 and result.orientations >= 5, result
    assert abs(result.mass - arm.mass) < 0.01 * arm.mass, result
    assert_allclose(result.com, arm.com, 1e-3, 'com [m]')
    assert result.inertia == (0.0,) * 6
    # The reported uncertainty explains the error, and the residual is the averaged noise.
    assert abs(result.mass - arm.mass) < 4.0 * result.mass_std
    assert np.all(np.abs(np.subtract(result.com, arm.com)) < 4.0 * np.array(result.com_std))
    assert 0.3 * NOISE / 10.0 < result.residual_rms < 3.0 * NOISE / 10.0
    assert result.payload == (result.mass, result.com, (0.0,) * 6)
    assert f'{result.mass:.4f} kg' in result.message
    assert 'inertia not estimated' in result.message


@pytest.mark.parametrize('configured', [
    (0.8, (0.0, 0.05, 0.02)),   # lighter than the truth: the residual adds mass
    (2.6, (0.02, 0.0, 0.1)),    # heavier: the residual removes some
])
def test_estimate_is_the_configured_payload_plus_the_residual(configured):
    """With a payload configured, the result is the true payload: m0 + m1, combined CoM."""
    arm = Arm('panda', configured=(configured[0], configured[1], (0.0,) * 6))
    estimator = PayloadEstimator(arm.model)
    arm.feed(estimator, seed=4)
    result = estimator.estimate()
    assert result.success, result.message
    assert abs(result.mass - arm.mass) < 0.01 * arm.mass, result
    assert_allclose(result.com, arm.com, 1e-3, 'com [m]')
    m0, c0 = configured
    assert math.isclose(result.added_mass, result.mass - m0, abs_tol=1e-12)
    assert_allclose(result.added_moment, result.mass * np.array(result.com) - m0 * np.array(c0),
                    1e-12, 'm1 c1 = m c - m0 c0')
    # Telling the configured payload explicitly is the same as the model's default.
    explicit = estimator.estimate(configured=(m0, c0))
    assert explicit.mass == result.mass and explicit.com == result.com


def test_no_payload_is_mass_zero_and_a_heavier_model_is_refused():
    """A bare arm gives mass 0; a model heavier than the arm is a failure naming it."""
    arm = Arm('ur5', mass=0.0)
    estimator = PayloadEstimator(arm.model)
    arm.feed(estimator, seed=6)
    result = estimator.estimate()
    assert result.success and result.mass == 0.0 and result.com == (0.0, 0.0, 0.0), result
    assert 'no payload' in result.message
    # The payload was removed while the model still carries one: configure none.
    arm = Arm('ur5', mass=0.0, configured=(1.2, (0.0, 0.0, 0.05), (0.0,) * 6))
    estimator = PayloadEstimator(arm.model)
    arm.feed(estimator, seed=7)
    result = estimator.estimate()
    assert result.success and result.mass == 0.0, result
    assert abs(result.added_mass + 1.2) < 0.01
    # The same residual said to come from a bare model: the arm is 1.2 kg lighter.
    refused = estimator.estimate(configured=(0.0, (0.0, 0.0, 0.0)))
    assert not refused.success
    assert 'heavier than the arm' in refused.message and '-1.2' in refused.message


def test_too_few_samples_are_refused_and_reset_forgets():
    """No samples, a handful, or samples before reset(): success False, saying so."""
    arm = Arm('panda')
    estimator = PayloadEstimator(arm.model)
    result = estimator.estimate()
    assert not result.success
    assert 'too few quasi-static samples: 0' in result.message
    arm.feed(estimator, poses=arm.poses[:1], hold=0.15, move=0.0)
    result = estimator.estimate()
    assert not result.success and 0 < result.samples < 10, result
    assert f'too few quasi-static samples: {result.samples} in' in result.message
    assert 'need 10' in result.message
    arm.feed(estimator)
    assert estimator.estimate().success
    estimator.reset()
    result = estimator.estimate()
    assert not result.success and 'too few quasi-static samples: 0' in result.message


def test_one_orientation_is_refused_even_turned_about_the_vertical():
    """Poses turning the whole arm about the vertical (joint 1) count as one orientation."""
    arm = Arm('panda')
    estimator = PayloadEstimator(arm.model)
    turned = [arm.poses[1] + np.array([a, 0, 0, 0, 0, 0, 0]) for a in (-1.5, -0.5, 0.5, 1.5)]
    arm.feed(estimator, poses=turned)
    result = estimator.estimate()
    assert not result.success
    assert result.poses == 4 and result.orientations == 1
    assert '1 distinct end-effector orientations of the 3 needed' in result.message
    arm.feed(estimator, poses=arm.poses[:3], t=10.0)
    result = estimator.estimate()
    assert result.success and result.orientations == 3, result.message
    strict = PayloadEstimator(arm.model, min_orientations=5)
    arm.feed(strict, poses=arm.poses[:3])
    assert '3 distinct end-effector orientations of the 5 needed' in strict.estimate().message


def test_poor_conditioning_is_refused():
    """A planar arm never sees the CoM across its plane: the fit names the missing part."""
    model = DynamicsModel.from_urdf(planar_arm_urdf(), gravity=PLANAR_GRAVITY)
    true = DynamicsModel.from_urdf(planar_arm_urdf(payload=1.0), gravity=PLANAR_GRAVITY)
    estimator = PayloadEstimator(model)
    t = 0.0
    for q in ([0.0, 0.0], [0.8, 0.0], [1.0, 0.6], [-0.3, -0.5]):  # tip at 0, 46, 92, -46 deg
        for _ in range(100):
            estimator.add(t, q, [0.0, 0.0], true.gravity_torques(q) - model.gravity_torques(q))
            t += 0.01
    result = estimator.estimate()
    assert not result.success and result.orientations == 4, result
    assert 'condition number' in result.message and '> 100' in result.message
    assert 'least determined: mass·com.z' in result.message


def test_moving_and_accelerating_samples_are_ignored():
    """Samples moving between poses never enter the fit, whatever their residual."""
    arm = Arm('panda')
    plain, offset = PayloadEstimator(arm.model), PayloadEstimator(arm.model)
    arm.feed(plain, seed=9)
    arm.feed(offset, seed=9, moving_offset=100.0)
    a, b = plain.estimate(), offset.estimate()
    assert a.success and b.success
    assert (a.mass, a.com, a.samples) == (b.mass, b.com, b.samples)
    assert plain.moving > 5 * RATE  # the five moves, and samples just after them
    # Nearly still but accelerating: every |qd| <= qd_tol = 0.02 rad/s. Stretches of
    # samples are more than max_gap = 1 s apart, so each starts without a reference.
    estimator = PayloadEstimator(arm.model, accel_span=0.045)  # qdd over 5 samples
    q = arm.poses[0]
    vibrating = [estimator.add(k / RATE, q, np.full(7, 0.015 * (-1) ** k), np.zeros(7))
                 for k in range(50)]
    assert not any(vibrating)
    ramp = [estimator.add(2.0 + k / RATE, q, np.full(7, -0.018 + 0.003 * k), np.zeros(7))
            for k in range(13)]                                # qdd = 0.3 rad/s^2
    assert not any(ramp)
    kept = [estimator.add(4.0 + k / RATE, q, np.full(7, 0.004), np.zeros(7)) for k in range(50)]
    assert not any(kept[:5]) and all(kept[5:])  # still once a reference is 45 ms old
    assert estimator.estimate().samples == 45 - 5  # the newest accel_span not yet used
    assert not estimator.add(4.6, q, np.full(7, 0.03), np.zeros(7))  # |qd| > qd_tol
    assert estimator.estimate().samples == 45 - 5  # and never: a motion came after them


def test_velocities_are_differenced_when_absent():
    """Without qd, q differences judge stillness: the estimate holds, moves are dropped."""
    arm = Arm('ur5')
    estimator = PayloadEstimator(arm.model)
    arm.feed(estimator, seed=3, qd_none=True, moving_offset=100.0)
    result = estimator.estimate()
    assert result.success, result.message
    assert abs(result.mass - arm.mass) < 0.01 * arm.mass
    assert_allclose(result.com, arm.com, 1e-3, 'com [m]')


def test_window_is_measured_in_sample_stamps():
    """Only samples stamped within the window before the newest one are used."""
    arm = Arm('panda')
    estimator = PayloadEstimator(arm.model, window=20.0)
    end = arm.feed(estimator, poses=arm.poses[3:], t=100.0)       # 100 .. 105 s
    end = arm.feed(estimator, poses=arm.poses[:3], t=end + 20.0)  # 125 .. 130 s
    result = estimator.estimate()
    assert result.success and result.poses == 3, result.message  # the first three expired
    estimator.add(end + 25.0, arm.poses[0], np.full(7, 1.0), np.zeros(7))  # a moving one
    result = estimator.estimate()
    assert not result.success and 'too few quasi-static samples: 0 in the last 20 s' in \
        result.message


def test_a_clock_jump_backwards_resets():
    """A stamp older than the previous one (a restarted bag or sim clock) starts afresh."""
    arm = Arm('panda')
    estimator = PayloadEstimator(arm.model)
    arm.feed(estimator, t=500.0)
    assert estimator.estimate().success
    estimator.add(10.0, arm.poses[0], np.zeros(7), np.zeros(7))
    assert estimator.received == 1
    assert 'too few quasi-static samples: 0' in estimator.estimate().message


def test_every_pose_weighs_the_same_however_long_it_is_held():
    """A pose held 20 times longer does not pull the fit: poses are averaged first."""
    arm = Arm('panda')
    bias = [np.full(7, 0.3)] + [0.0] * 5   # a model error at the first pose only
    short, long = PayloadEstimator(arm.model), PayloadEstimator(arm.model)
    arm.feed(short, bias=bias, noise=0.0)
    t = arm.feed(long, poses=arm.poses[:1], hold=20.0, bias=bias[:1], noise=0.0)
    arm.feed(long, poses=arm.poses, t=t, bias=bias, noise=0.0)
    a, b = short.estimate(), long.estimate()
    assert a.success and b.success and b.samples > 4 * a.samples
    assert b.poses == a.poses == 6
    assert abs(a.mass - b.mass) < 1e-7 and np.max(np.abs(np.subtract(a.com, b.com))) < 1e-7
    assert abs(a.mass - arm.mass) > 1e-3  # the bias does move the fit


def test_bad_arguments_raise():
    """Settings name the parameter; a bad sample raises and adds nothing."""
    model = Arm('ur5').model
    with pytest.raises(InvalidParameterError, match='payload_estimation.window'):
        PayloadEstimator(model, window=0.0)
    with pytest.raises(InvalidParameterError, match='payload_estimation.qd_tol'):
        PayloadEstimator(model, qd_tol=float('nan'))
    estimator = PayloadEstimator(model)
    with pytest.raises(DimensionError, match='tau_residual'):
        estimator.add(0.0, np.zeros(6), np.zeros(6), np.zeros(5))
    with pytest.raises(NonFiniteError, match='q'):
        estimator.add(0.0, [0, 0, float('nan'), 0, 0, 0], None, np.zeros(6))
    assert estimator.received == 0


@functools.lru_cache(maxsize=None)
def pd_tour(hold, seed=0):
    """A PD tour of SIX_POSES held ``hold`` s, and what the node's feed makes of it."""
    run = PDPanda(*PD_PAYLOAD, seed=seed).tour(SIX_POSES, hold)
    return run, estimator_samples(run, bare_panda())


def pd_estimate(hold, seed=0, qdd=None, residual=None, **options):
    """Feed a PD tour to an estimator; return its estimate."""
    _, (t, q, qd, tau_ext) = pd_tour(hold, seed)
    tau_ext = tau_ext if residual is None else residual
    estimator = PayloadEstimator(bare_panda(), **options)
    for k in range(t.size):
        estimator.add(t[k], q[k], qd[k], tau_ext[k], None if qdd is None else qdd[k])
    return estimator.estimate()


def assert_pd_payload(result):
    """All six poses fitted; mass within 0.1 %, CoM within 0.1 mm, both within 4 sigmas."""
    mass, com, _ = PD_PAYLOAD
    assert result.success, result.message
    assert result.poses == 6 and result.orientations >= 5, result
    assert abs(result.mass - mass) <= 1e-3 * mass, result
    assert abs(result.mass - mass) <= 4.0 * result.mass_std, result
    error = np.abs(np.subtract(result.com, com))
    assert np.all(error <= 1e-4), f'com error {error} m: {result.message}'
    assert np.all(error <= 4.0 * np.array(result.com_std)), result


def test_the_pd_arm_settles_for_0_4_to_0_5_s_after_it_arrives():
    """The scenario: after the reference arrives the arm needs 0.4-0.5 s below 0.02 rad/s."""
    run, _ = pd_tour(1.2)
    settling = run.settling_times(0.02)
    assert all(0.35 <= s <= 0.5 for s in settling), settling
    assert max(settling) > 0.45, settling


def test_a_pd_arm_held_1_2_s_per_pose_gives_the_payload():
    """Six poses held 1.2 s, 0.4-0.5 s of which settling: every pose is used, accurately."""
    assert_pd_payload(pd_estimate(1.2))


@pytest.mark.parametrize('seed', [0, 1])
def test_holds_of_1_s_after_arrival_are_enough(seed):
    """Held 1 s after the reference arrives (about 0.5 s still): the same accuracy."""
    result = pd_estimate(1.0, seed)
    assert_pd_payload(result)
    assert all(0.3 < still < 0.6 for still in result.still), result.still


def test_a_residual_that_took_out_some_qdd_is_told_so():
    """A model that used a qdd (acceleration_source topic) gives the same fit when told."""
    _, (t, q, _, residual) = pd_tour(1.0)
    model = bare_panda()
    rng = np.random.default_rng(5)
    qdd = rng.normal(0.0, 0.05, q.shape)  # e.g. a noisy reference acceleration
    taken_out = np.array([model.inertia(q[k]) @ qdd[k] for k in range(t.size)])
    plain = pd_estimate(1.0)
    told = pd_estimate(1.0, qdd=qdd, residual=residual - taken_out)
    assert told.success and told.poses == plain.poses, told.message
    assert abs(told.mass - plain.mass) < 1e-4 * plain.mass, (told.mass, plain.mass)
    assert np.max(np.abs(np.subtract(told.com, plain.com))) < 1e-5, (told.com, plain.com)


def test_a_refusal_says_how_long_each_pose_was_still_and_needed_to_be():
    """Holds too short: the message lists each pose's still time and the time needed."""
    run, _ = pd_tour(0.7)
    result = pd_estimate(0.7)
    assert not result.success
    assert 'distinct end-effector orientations' in result.message, result.message
    match = re.search(r'still per pose ([\d., ]+) s; a pose needs >= 0.2 s', result.message)
    assert match, result.message
    listed = [float(x) for x in match.group(1).split(', ')]
    assert listed == [round(s, 2) for s in result.still] and len(listed) == 6, result
    assert result.poses == sum(s >= 0.2 for s in result.still) < 3
    # Each is the time the arm was still: from its settling to the end of the hold, less
    # the qdd span at each end (0.05 s) and up to one bin (0.05 s).
    for still, settled in zip(result.still, run.settling_times(0.02)):
        assert 0.7 - settled - 0.2 <= still <= 0.7 - settled, (still, settled)
