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

"""Tests of manip_dynamics.core.observer: the momentum observer's discretisation and rules.

The samples come from motions written in closed form: a 1-DoF rotor
b qdd = tau - tau_ext, and the two-link planar arm of Siciliano et al.
(Sec. 7.3.2) with B, C (Christoffel symbols) and g by hand, so that neither
Pinocchio nor manip_dynamics produces the data the observer is checked on.
For a constant tau_ext the continuous observer gives
e(t) = (1 - exp(-K_O (t - t0))) tau_ext; for tau_ext = sin(w t) the
continuous response is known in closed form too, which measures the order.
"""

import math

import numpy as np
import pytest

from checks import assert_allclose
from checks import PLANAR
from manip_dynamics import DynamicsModel
from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.observer import MomentumObserver
from manip_dynamics.core.observer import ResidualTare

ROTOR_B = 0.8  # inertia of the 1-DoF rotor [kg·m^2]


def rotor_sample(t, tau_ext, amplitude=1.5, w=3.0):
    """Return (qd, tau) of the rotor b qdd = tau - tau_ext moving with qd = A sin(w t)."""
    qd = amplitude * math.sin(w * t)
    qdd = amplitude * w * math.cos(w * t)
    return np.array([qd]), np.array([ROTOR_B * qdd + tau_ext(t)])


def feed_rotor(observer, stamps, tau_ext, **motion):
    """Feed the rotor's samples at the given stamps; return the estimates (len(stamps) x 1)."""
    B = np.array([[ROTOR_B]])
    C = np.zeros((1, 1))
    g = np.zeros(1)
    out = []
    for t in stamps:
        qd, tau = rotor_sample(t, tau_ext, **motion)
        out.append(observer.update(t, qd, tau, B, C, g))
    return np.array(out)


def planar_terms(q, qd):
    """Return B, C, g of the planar arm in closed form (gravity along -y)."""
    p = PLANAR
    a1, l1, l2, m1, m2 = p['a1'], p['l1'], p['l2'], p['m1'], p['m2']
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    b11 = p['I1'] + m1 * l1 ** 2 + p['I2'] + m2 * (a1 ** 2 + l2 ** 2 + 2 * a1 * l2 * c2)
    b12 = p['I2'] + m2 * (l2 ** 2 + a1 * l2 * c2)
    b22 = p['I2'] + m2 * l2 ** 2
    h = -m2 * a1 * l2 * s2
    B = np.array([[b11, b12], [b12, b22]])
    C = np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])
    c1, c12 = math.cos(q[0]), math.cos(q[0] + q[1])
    g = p['g'] * np.array([(m1 * l1 + m2 * a1) * c1 + m2 * l2 * c12, m2 * l2 * c12])
    return B, C, g


def planar_motion(t):
    """Return (q, qd, qdd) of an analytic planar-arm motion at t [s]."""
    a = np.array([0.9, 1.2])
    w = np.array([2.1, 3.4])
    phi = np.array([0.3, -0.7])
    q = a * np.sin(w * t + phi)
    qd = a * w * np.cos(w * t + phi)
    qdd = -a * w ** 2 * np.sin(w * t + phi)
    return q, qd, qdd


def test_constant_push_on_a_rotor_gives_the_first_order_response():
    """e(t) = (1 - exp(-K_O t)) tau_ext at every sample, for uneven steps too."""
    rng = np.random.default_rng(1)
    gain = 40.0
    stamps = np.concatenate([[0.0], np.cumsum(rng.uniform(2e-4, 4e-3, 400))])
    observer = MomentumObserver(1, gain)
    est = feed_rotor(observer, stamps, lambda t: 2.5)[:, 0]
    expected = 2.5 * (1.0 - np.exp(-gain * stamps))
    # The only error is the trapezoid of beta = tau over a step (b A w^3 dt^2 / 12).
    bound = ROTOR_B * 1.5 * 27.0 * 4e-3 ** 2 / 12.0 * 2.0
    assert_allclose(est, expected, bound, 'observer vs 1 - exp(-K t)')
    # After one time constant: 63 % of the push.
    k = np.searchsorted(stamps, 1.0 / gain)
    assert abs(est[k] / 2.5 - (1.0 - math.exp(-gain * stamps[k]))) < 1e-3


def test_planar_arm_in_closed_form_converges_with_time_constant_one_over_gain():
    """The C^T qd term is right: a moving 2-link arm shows exactly the constant tau_ext."""
    gain, dt = 25.0, 1e-3
    tau_ext = np.array([1.7, -0.6])
    friction = np.array([0.3, 0.2])  # viscous [N·m·s/rad]
    observer = MomentumObserver(2, gain)
    errors = []
    for k in range(1001):
        t = k * dt
        q, qd, qdd = planar_motion(t)
        B, C, g = planar_terms(q, qd)
        F = friction * qd
        tau = B @ qdd + C @ qd + F + g + tau_ext
        est = observer.update(t, qd, tau, B, C, g, F)
        errors.append(est - (1.0 - math.exp(-gain * t)) * tau_ext)
    assert np.abs(errors).max() < 2e-4, f'max error {np.abs(errors).max():.2e} N·m'
    # Using C qd in place of C^T qd (the skew property ignored) is visibly wrong.
    wrong = MomentumObserver(2, gain)
    worst = 0.0
    for k in range(1001):
        t = k * dt
        q, qd, qdd = planar_motion(t)
        B, C, g = planar_terms(q, qd)
        tau = B @ qdd + C @ qd + friction * qd + g + tau_ext
        est = wrong.update(t, qd, tau, B, C.T, g, friction * qd)
        worst = max(worst, float(np.abs(est - (1.0 - math.exp(-gain * t)) * tau_ext).max()))
    assert worst > 0.5


def test_the_scheme_is_second_order_for_a_varying_push():
    """Halving dt divides the error against the continuous observer by about 4."""
    gain, w = 30.0, 9.0

    def exact(t):
        return gain / (gain ** 2 + w ** 2) * (gain * np.sin(w * t) - w * np.cos(w * t)
                                              + w * np.exp(-gain * t))

    errors = []
    for dt in (4e-3, 2e-3, 1e-3):
        stamps = np.arange(0.0, 1.0 + dt / 2, dt)
        est = feed_rotor(MomentumObserver(1, gain), stamps, lambda t: math.sin(w * t))[:, 0]
        errors.append(np.abs(est - exact(stamps)).max())
    for coarse, fine in zip(errors, errors[1:]):
        assert 3.0 < coarse / fine < 5.0, f'errors {errors}'
    assert errors[-1] < 1e-3


def test_stable_and_without_ringing_for_any_gain_times_step():
    """K_O dt = 200: no overshoot, no sign change; exact after the first integrated step."""
    observer = MomentumObserver(1, 2.0e4)
    stamps = np.arange(0.0, 0.2, 0.01)
    est = feed_rotor(observer, stamps, lambda t: -3.0, amplitude=0.0)[:, 0]
    assert est[0] == 0.0
    assert_allclose(est[1:], np.full(est.size - 1, -3.0), 1e-9, 'K dt = 200')
    # Moderate K dt with a decaying push never overshoots zero.
    observer = MomentumObserver(1, 300.0)
    stamps = np.arange(0.0, 1.0, 0.01)
    est = feed_rotor(observer, stamps, lambda t: 2.0 if t < 0.5 else 0.0, amplitude=0.0)
    assert (est >= -1e-12).all() and (est <= 2.0 + 1e-12).all()


def test_first_sample_reset_stamp_and_gap_restart_at_zero():
    """Each restart gives 0 at that sample and a fresh 1 - exp(-K (t - t_restart))."""
    gain = 20.0
    observer = MomentumObserver(1, gain, max_gap=0.05 + 1e-12)
    B, C, g = np.array([[ROTOR_B]]), np.zeros((1, 1)), np.zeros(1)

    def feed(t):
        qd, tau = rotor_sample(t, lambda s: 1.0)
        return float(observer.update(t, qd, tau, B, C, g)[0])

    # The rotor moves, so a restart that kept the old momentum would be off by far
    # more than the trapezoid's 3e-4 N·m at dt = 0.01 s.

    assert observer.last_restart is None and observer.stamp is None
    assert feed(1.0) == 0.0 and observer.last_restart == 'first'
    value = feed(1.01)
    assert observer.last_restart is None
    assert value == pytest.approx(1.0 - math.exp(-gain * 0.01), abs=3e-4)
    for t in np.arange(1.02, 1.2, 0.01):
        feed(t)
    assert observer.estimate[0] > 0.9
    # A stamp that does not increase (equal, then earlier).
    assert feed(1.19) == 0.0 and observer.last_restart == 'stamp'
    assert feed(1.19) == 0.0 and observer.last_restart == 'stamp'
    assert feed(1.2) == pytest.approx(1.0 - math.exp(-gain * 0.01), abs=3e-4)
    # A gap of max_gap is integrated (trapezoid error ~5e-3 N·m over 0.05 s), a longer
    # one restarts.
    assert feed(1.25) == pytest.approx(1.0 - math.exp(-gain * 0.06), abs=6e-3)
    assert observer.last_restart is None
    assert feed(1.3002) == 0.0 and observer.last_restart == 'gap'
    # reset(): the next update restarts, with the reason given.
    observer.reset()
    assert feed(1.31) == 0.0 and observer.last_restart == 'reset'
    assert feed(1.32) == pytest.approx(1.0 - math.exp(-gain * 0.01), abs=3e-4)
    observer.reset('model')
    assert feed(1.33) == 0.0 and observer.last_restart == 'model'
    assert observer.dt == 0.0
    feed(1.34)
    assert observer.dt == pytest.approx(0.01)


def test_changing_the_gain_keeps_the_state():
    """After K changes at t1 the estimate continues from e(t1) with the new time constant."""
    observer = MomentumObserver(1, 10.0)
    dt = 1e-3
    stamps = np.arange(0.0, 0.1 + dt / 2, dt)
    feed_rotor(observer, stamps, lambda t: 4.0)
    e1 = float(observer.estimate[0])
    assert e1 == pytest.approx(4.0 * (1.0 - math.exp(-1.0)), abs=1e-4)
    observer.gain = 80.0
    assert observer.gain == 80.0
    later = stamps[-1] + np.arange(1, 51) * dt
    est = feed_rotor(observer, later, lambda t: 4.0)[:, 0]
    expected = 4.0 + (e1 - 4.0) * np.exp(-80.0 * (later - stamps[-1]))
    assert_allclose(est, expected, 1e-4, 'after the gain change')


def test_sign_agrees_with_the_inverse_dynamics_residual_on_a_panda_push():
    """A pushing h_e (exerted BY the end effector) gives +J^T h_e from both estimators."""
    model = DynamicsModel.from_robot_name('panda')
    q = np.array([0.2, -0.4, 0.1, -2.0, 0.3, 1.6, 0.5])
    h_e = np.array([4.0, -2.0, -15.0, 0.3, 0.0, 0.6])
    pushing = model.compute(q, h_e=h_e)  # tau = g + J^T h_e holds the arm still
    free = model.compute(q)
    residual = pushing.tau - free.tau   # tau_meas - (B qdd + C qd + F + g) at rest
    assert_allclose(residual, pushing.external, 1e-9, 'inverse dynamics residual')
    observer = MomentumObserver(7, 50.0)
    zero = np.zeros(7)
    for k in range(301):
        est = observer.update(k * 1e-3, zero, pushing.tau, free.B, free.C, free.g)
    assert_allclose(est, (1.0 - math.exp(-50.0 * 0.3)) * pushing.external, 1e-9,
                    'observer after 15 time constants')
    assert np.abs(pushing.external).max() > 5.0
    # The same push declared KNOWN (part of the model) is not estimated again.
    observer.reset()
    for k in range(301):
        est = observer.update(k * 1e-3, zero, pushing.tau, free.B, free.C, free.g, zero,
                              pushing.external)
    assert_allclose(est, zero, 1e-12, 'known wrench')


def test_out_argument_friction_and_known_defaults():
    """out= is filled and returned; friction and external_known default to zeros."""
    a = MomentumObserver(2, 30.0)
    b = MomentumObserver(2, 30.0)
    out = np.empty(2)
    for k in range(20):
        t = 0.002 * k
        q, qd, qdd = planar_motion(t)
        B, C, g = planar_terms(q, qd)
        tau = B @ qdd + C @ qd + g + np.array([0.5, 0.1])
        got = a.update(t, qd, tau, B, C, g, out=out)
        ref = b.update(t, qd, tau, B, C, g, np.zeros(2), np.zeros(2))
        assert got is out
        assert_allclose(out, ref, 0.0, 'out= and explicit zeros')
    ref[0] = 99.0
    assert a.estimate[0] != 99.0 and b.estimate[0] != 99.0


def test_bad_input_raises_and_leaves_the_state_unchanged():
    """NaN/Inf and wrong shapes raise DynamicsError subclasses; the next sample continues."""
    observer = MomentumObserver(1, 20.0)
    twin = MomentumObserver(1, 20.0)
    B, C, g = np.array([[ROTOR_B]]), np.zeros((1, 1)), np.zeros(1)
    for k in range(10):
        qd, tau = rotor_sample(0.01 * k, lambda t: 1.0)
        observer.update(0.01 * k, qd, tau, B, C, g)
        twin.update(0.01 * k, qd, tau, B, C, g)
    qd, tau = rotor_sample(0.1, lambda t: 1.0)
    bad = [dict(t=math.nan), dict(t=math.inf), dict(qd=np.array([math.nan])),
           dict(tau_meas=np.array([math.inf])), dict(B=np.array([[math.nan]])),
           dict(C=np.array([[math.inf]])), dict(g=np.array([math.nan])),
           dict(friction=np.array([math.nan])), dict(external_known=np.array([-math.inf])),
           dict(B=np.array([[1e308]]), qd=np.array([1e308]))]
    for change in bad:
        args = dict(t=0.1, qd=qd, tau_meas=tau, B=B, C=C, g=g)
        args.update(change)
        with pytest.raises(NonFiniteError), np.errstate(over='ignore', invalid='ignore'):
            observer.update(**args)
    for change, what in ((dict(qd=np.zeros(2)), 'qd'), (dict(B=np.eye(2)), 'B'),
                         (dict(friction=np.zeros(3)), 'friction')):
        args = dict(t=0.1, qd=qd, tau_meas=tau, B=B, C=C, g=g)
        args.update(change)
        with pytest.raises(DimensionError, match=what):
            observer.update(**args)
    assert_allclose(observer.update(0.1, qd, tau, B, C, g), twin.update(0.1, qd, tau, B, C, g),
                    0.0, 'state after rejected samples')
    assert observer.last_restart is None


@pytest.mark.parametrize('gain', [0.0, -1.0, math.nan, math.inf, 'fast', None])
def test_gain_must_be_finite_and_positive(gain):
    """observer_gain <= 0, NaN, Inf or not a number is refused, naming the parameter."""
    with pytest.raises(InvalidParameterError, match='observer_gain'):
        MomentumObserver(3, gain)
    observer = MomentumObserver(3, 5.0)
    with pytest.raises(InvalidParameterError, match='observer_gain'):
        observer.gain = gain
    assert observer.gain == 5.0


def test_max_gap_and_n_are_checked():
    """max_gap must be > 0 (inf allowed), n an integer >= 1."""
    for gap in (0.0, -0.1, math.nan):
        with pytest.raises(InvalidParameterError, match='max_gap'):
            MomentumObserver(2, 1.0, max_gap=gap)
    assert MomentumObserver(2, 1.0, max_gap=math.inf).max_gap == math.inf
    for n in (0, -2, 1.5, 'seven', None):
        with pytest.raises(InvalidParameterError, match='number of joints'):
            MomentumObserver(n, 1.0)
        with pytest.raises(InvalidParameterError, match='number of joints'):
            ResidualTare(n)


def test_residual_tare_stores_the_next_residual_as_bias():
    """reset(): the next residual becomes the bias and reads 0; later ones are offset."""
    tare = ResidualTare(3)
    assert_allclose(tare.update(np.array([1.0, 2.0, 3.0])), [1.0, 2.0, 3.0], 0.0, 'no bias')
    tare.reset()
    assert_allclose(tare.update(np.array([0.5, -1.0, 2.0])), np.zeros(3), 0.0, 'tare sample')
    assert tare.last_restart == 'reset'
    out = np.empty(3)
    assert tare.update(np.array([1.5, -1.0, 0.0]), out=out) is out
    assert_allclose(out, [1.0, 0.0, -2.0], 1e-15, 'after the tare')
    assert tare.last_restart is None
    with pytest.raises(NonFiniteError):
        tare.update(np.array([math.nan, 0.0, 0.0]))
    with pytest.raises(DimensionError):
        tare.update(np.zeros(2))
    tare.clear()
    assert_allclose(tare.bias, np.zeros(3), 0.0, 'cleared')
