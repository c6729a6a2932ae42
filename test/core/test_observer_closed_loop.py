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

"""Closed-loop simulation: the momentum observer on a moving, pushed Panda at 1 kHz.

The plant is the Panda's forward dynamics (Pinocchio's ABA) with viscous and
smoothed Coulomb friction, integrated by RK4 at 1 kHz. A continuous-time
PD + gravity controller, inertia-weighted (tau = g + B (w^2 e + 2 w edot),
evaluated at every RK4 stage), tracks a sum of sinusoids, so the arm moves
with accelerations up to ~25 rad/s^2 on the big joints; the end effector
pushes with SAMPLE_WRENCH for a while. The observer only gets stamped
samples (qd, tau_meas = the commanded torque, and B, C, g, friction from
the model at the sample: CRBA and the Coriolis matrix, not ABA).

The reference is the ideal continuous observer: the exact first-order
low-pass of the true J^T h_e, integrated along the simulated motion
independently of any momentum. Against it the discrete observer must agree
to the discretisation error; against the true torque it must converge within
a few 1/K_O while the arm moves. The inverse-dynamics estimate with qdd = 0
is shown to be off by B qdd.
"""

import functools
import math

import numpy as np
import pytest

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from manip_dynamics import Friction
from manip_dynamics.core.contact import ContactDetector
from manip_dynamics.core.observer import MomentumObserver
from manip_dynamics.tools.demo_motion import SAMPLE_WRENCH
from manip_dynamics.tools.demo_motion import SinusoidTrajectory

DT = 1e-3            # sample and integration step [s]
GAIN = 50.0          # K_O [1/s]: time constant 20 ms
WN = 20.0            # controller bandwidth [rad/s]
DISCRETISATION = 5e-3  # allowed |observer - ideal observer| [N·m]
PUSH = np.array(SAMPLE_WRENCH)
KNOWN = np.array([0.0, 3.0, -15.0, 0.2, 0.0, 0.0])  # e.g. a tool pressed on a fixture
THRESHOLDS = np.array([2.0, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0])  # [N·m]


@functools.lru_cache(maxsize=None)
def panda():
    """Return the plant/model, its friction and the tracked trajectory."""
    model = DynamicsModel.from_robot_name('panda')
    friction = Friction([0.3] * 7, [0.4] * 7, sign_epsilon=0.05)
    trajectory = SinusoidTrajectory.from_model(model, max_amplitude=0.6, frequency=0.3)
    return model, friction, trajectory


def low_pass_step(e, u0, u1, a):
    """Step the exact first-order low-pass over one step for an input linear from u0 to u1."""
    x = -math.log(a)
    return a * e + (1.0 - a) * u0 + (u1 - u0) * (1.0 - (1.0 - a) / x)


@functools.lru_cache(maxsize=None)
def simulate(duration, pushes, known=False, qd_noise=0.0, tau_noise=0.0, seed=0):
    """Run the closed loop; return a dict of per-sample arrays (N x 7) and stamps ``t``.

    Args:
        duration: Simulated time [s].
        pushes: Tuple of (on, off) stamps [s] while the unknown PUSH is applied.
        known: Also apply KNOWN all along and give it to the observer as known.
        qd_noise, tau_noise: Std of white noise on the measured qd [rad/s] and tau [N·m].
        seed: Of the noise.
    """
    model, friction, trajectory = panda()
    rng = np.random.default_rng(seed)
    n = model.n
    steps = int(round(duration / DT))
    keys = ('true', 'true_end', 'obs', 'obs_blind', 'ideal', 'ideal_blind', 'id0', 'id_true',
            'Bqdd', 'known')
    run = {k: np.zeros((steps, n)) for k in keys}
    run['t'] = DT * np.arange(steps)
    observer = MomentumObserver(n, GAIN, max_gap=0.1)
    blind = MomentumObserver(n, GAIN, max_gap=0.1)  # is not told about the known wrench
    h_known = KNOWN if known else np.zeros(6)
    a = math.exp(-GAIN * DT)

    def control(t, q, qd, B=None, g=None):
        q_d, qd_d, _ = trajectory.sample(t)
        if B is None:
            B, g = model.inertia(q), model.gravity_torques(q)
        return g + B @ (WN ** 2 * (q_d - q) + 2.0 * WN * (qd_d - qd))

    q, qd, _ = trajectory.sample(0.0)
    for k in range(steps):
        t = run['t'][k]
        pushing = any(on <= t < off for on, off in pushes)
        h_unknown = PUSH if pushing else np.zeros(6)
        h = h_unknown + h_known
        terms = model.compute(q, qd, friction=friction)
        J = model.jacobian(q)
        tau = control(t, q, qd, terms.B, terms.g)

        def rate(s, q_s, qd_s):
            return qd_s, model.forward_dynamics(q_s, qd_s, control(s, q_s, qd_s), h, None,
                                                friction)

        k1 = rate(t, q, qd)
        qdd = k1[1]
        tau_meas = tau + tau_noise * rng.standard_normal(n)
        qd_meas = qd + qd_noise * rng.standard_normal(n)
        seen = model.compute(q, qd_meas, friction=friction) if qd_noise else terms
        run['known'][k] = J.T @ h_known
        run['true'][k] = J.T @ h_unknown
        run['Bqdd'][k] = terms.B @ qdd
        run['obs'][k] = observer.update(t, qd_meas, tau_meas, seen.B, seen.C, seen.g,
                                        seen.friction, run['known'][k])
        run['obs_blind'][k] = blind.update(t, qd_meas, tau_meas, seen.B, seen.C, seen.g,
                                           seen.friction)
        # Inverse dynamics, known wrench in the model: with qdd = 0, and with the true qdd.
        no_qdd = tau_meas - (seen.coriolis + seen.friction + seen.g) - run['known'][k]
        run['id0'][k] = no_qdd
        run['id_true'][k] = no_qdd - run['Bqdd'][k]
        k2 = rate(t + DT / 2, q + DT / 2 * k1[0], qd + DT / 2 * k1[1])
        k3 = rate(t + DT / 2, q + DT / 2 * k2[0], qd + DT / 2 * k2[1])
        k4 = rate(t + DT, q + DT * k3[0], qd + DT * k3[1])
        q = q + DT / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        qd = qd + DT / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        J_end = model.jacobian(q)
        run['true_end'][k] = J_end.T @ h_unknown
        if k + 1 < steps:
            run['ideal'][k + 1] = low_pass_step(run['ideal'][k], run['true'][k],
                                                run['true_end'][k], a)
            run['ideal_blind'][k + 1] = low_pass_step(
                run['ideal_blind'][k], run['true'][k] + run['known'][k],
                run['true_end'][k] + J_end.T @ h_known, a)
    return run


def window(run, start, stop):
    """Return the boolean mask of samples with start <= t < stop."""
    return (run['t'] >= start) & (run['t'] < stop)


def test_observer_matches_the_ideal_continuous_observer():
    """Moving and pushed: |observer - low-pass of the true J^T h_e| < 5e-3 N·m everywhere."""
    run = simulate(3.0, ((1.0, 2.0),))
    assert np.abs(run['true']).max() > 10.0, 'the push loads the joints'
    assert_allclose(run['obs'], run['ideal'], DISCRETISATION, 'observer vs ideal observer')


def test_observer_converges_to_the_true_torques_while_the_arm_moves():
    """From 5/K_O after the onset on, |error| <= the first-order filter's lag bound."""
    run = simulate(3.0, ((1.0, 2.0),))
    push = window(run, 1.0, 2.0)
    true = run['true'][push]
    rate = np.abs(np.diff(true, axis=0)).max(axis=0) / DT    # max |d tau_ext / dt|
    jump = np.abs(true[0])
    settled = window(run, 1.0 + 5.0 / GAIN, 2.0)
    error = np.abs(run['obs'][settled] - run['true'][settled]).max(axis=0)
    # A first-order filter lags a ramp by rate / K; the onset decays as exp(-K t).
    bound = jump * math.exp(-5.0) + rate / GAIN + DISCRETISATION
    assert (error <= bound).all(), f'error {error} > bound {bound}'
    assert error.max() < 0.05 * np.abs(true).max()
    # One time constant after the onset: 1 - 1/e of the torque, on the loaded joints.
    k = int(np.flatnonzero(run['t'] >= 1.0 + 1.0 / GAIN)[0])
    loaded = np.abs(run['true'][k]) > 5.0
    ratio = run['obs'][k][loaded] / run['true'][k][loaded]
    assert_allclose(ratio, np.full(ratio.size, 1.0 - math.exp(-1.0)), 0.03, 'e(1/K) / tau')


def test_observer_stays_near_zero_in_free_motion_where_qdd_zero_does_not():
    """No push: the observer reads < 5e-3 N·m; tau_meas - (C qd + F + g) is off by B qdd."""
    run = simulate(3.0, ((1.0, 2.0),))
    push_size = np.abs(run['true']).max()
    free = window(run, 0.0, 1.0) | window(run, 2.0 + 10.0 / GAIN, 3.0)
    assert np.abs(run['obs'][free]).max() < DISCRETISATION
    # The qdd = 0 residual is exactly B qdd away from the truth (an identity of the plant)...
    assert_allclose(run['id0'] - run['true'], run['Bqdd'], 1e-8, 'residual - true = B qdd')
    assert_allclose(run['id_true'], run['true'], 1e-8, 'inverse dynamics with the true qdd')
    # ... which is large while the arm moves: a quarter of the push in free motion, and
    # more than the whole push in the transient after the push ends.
    free_id0 = np.abs(run['id0'][window(run, 0.0, 1.0)]).max()
    assert free_id0 > 0.2 * push_size, f'{free_id0:.2f} N·m vs push {push_size:.2f} N·m'
    assert np.abs(run['id0'] - run['true']).max() > push_size
    assert free_id0 > 100.0 * np.abs(run['obs'][free]).max()


def test_both_estimators_agree_in_sign_on_the_push():
    """Settled on the push, the observer and inverse dynamics (true qdd) give +J^T h_e."""
    run = simulate(3.0, ((1.0, 2.0),))
    settled = window(run, 1.0 + 5.0 / GAIN, 2.0)
    obs, ident, true = run['obs'][settled], run['id_true'][settled], run['true'][settled]
    big = np.abs(true) > 1.0
    assert big.sum() > 1000
    assert (np.sign(obs[big]) == np.sign(true[big])).all()
    assert (np.sign(ident[big]) == np.sign(true[big])).all()
    assert np.abs(obs - ident).max() < 0.05 * np.abs(true).max()


def test_a_known_wrench_is_not_reported_again():
    """KNOWN applied all along and given as external_known: only the unknown push shows."""
    run = simulate(3.0, ((1.0, 2.0),), known=True)
    assert np.abs(run['known']).max() > 5.0
    assert_allclose(run['obs'], run['ideal'], DISCRETISATION, 'observer, known wrench given')
    free = window(run, 0.0, 1.0) | window(run, 2.0 + 10.0 / GAIN, 3.0)
    assert np.abs(run['obs'][free]).max() < DISCRETISATION
    # Not told about it, the observer does report it (so the check above can fail).
    assert_allclose(run['obs_blind'], run['ideal_blind'], DISCRETISATION, 'blind observer')
    late = window(run, 0.5, 1.0)
    assert np.abs(run['obs_blind'][late] - run['known'][late]).max() < 0.05 * \
        np.abs(run['known']).max()


@pytest.fixture(scope='module')
def noisy():
    """Two pushes with velocity noise 1e-3 rad/s and torque noise 0.05 N·m, detector fed."""
    pushes = ((0.8, 1.6), (2.4, 3.2))
    run = simulate(4.0, pushes, qd_noise=1e-3, tau_noise=0.05, seed=4)
    detector = ContactDetector(THRESHOLDS, release_ratio=0.5)
    flags = np.array([detector.update(e, t=t) for t, e in zip(run['t'], run['obs'])])
    return run, pushes, detector, flags


def test_noise_level_of_the_estimate_matches_k_b_sigma(noisy):
    """Free motion: the estimate's noise is about K_O sigma_qd |B_i,:|, well below thresholds."""
    run, pushes, _, _ = noisy
    model, _, trajectory = panda()
    free = window(run, 0.2, 0.8) | window(run, 1.8, 2.4) | window(run, 3.4, 4.0)
    std = run['obs'][free].std(axis=0)
    q, _, _ = trajectory.sample(run['t'][free][::50])
    rows = np.sqrt(np.mean([(model.inertia(x) ** 2).sum(axis=1) for x in q], axis=0))
    predicted = GAIN * rows * 1e-3  # white qd noise through p = B qd
    big = predicted > 0.05  # the joints where the velocity noise dominates
    assert big.sum() >= 3
    assert_allclose(std[big] / predicted[big], np.ones(big.sum()), 0.2, 'std / (K |B_i| s)')
    # Even the largest free-motion reading stays under 3/4 of the release level.
    assert (np.abs(run['obs'][free]).max(axis=0) < 0.75 * 0.5 * THRESHOLDS).all()


def test_contact_onset_and_release_timing_without_chatter(noisy):
    """One onset per push within the filter's rise time, release after it, nothing between."""
    run, pushes, detector, flags = noisy
    t = run['t']
    edges = np.flatnonzero(np.diff(flags.astype(int))) + 1
    assert edges.size == 2 * len(pushes), f'flag changes at {t[edges]}'
    assert detector.onset_count == len(pushes) and not detector.in_contact
    for (on, off), rise, fall in zip(pushes, edges[::2], edges[1::2]):
        k_on = int(np.flatnonzero(t >= on)[0])
        true = np.abs(run['true'][k_on])
        # Rise: the first joint to cross its threshold on a noise-free first-order response.
        reach = min(-math.log(1.0 - th / x) / GAIN for x, th in zip(true, THRESHOLDS) if x > th)
        assert on <= t[rise] <= on + reach + 0.005, f'onset {t[rise] - on:.4f} s after the push'
        k_off = int(np.flatnonzero(t >= off)[0])
        level = np.abs(run['obs'][k_off - 1]) / (0.5 * THRESHOLDS)
        decay = math.log(level.max()) / GAIN
        assert off <= t[fall] <= off + decay + 0.01, f'release {t[fall] - off:.4f} s after'
    assert not flags[:edges[0]].any()
