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

"""The node's external-torque estimates in closed loop: a simulated, moving, pushed Panda.

The plant (:func:`manip_dynamics.tools.push.simulate`: forward dynamics with friction and
the push, RK4 at 1 kHz under a PD + gravity controller) gives stamped samples, which are
fed to a real DynamicsNode in-process through its joint_states callback, much faster than
real time (the node only sees the stamps). The node's ~/estimated_external_torques and
~/contact are checked against the plant's true J^T h_e: the momentum observer converges
within a few 1/K_O while the arm moves and reads ~0 in free motion; inverse dynamics with
qdd = 0 is off by exactly B qdd (B from the core, not from the node); with the exact qdd
it equals the truth, in the same sign as the observer; a known ~/external_wrench is never
reported again, by either estimator.
"""

import functools
import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from test_hot_path import Harness
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from manip_dynamics import Friction
from manip_dynamics.tools import push
from manip_dynamics.tools.demo_motion import SAMPLE_WRENCH

GAIN = 50.0                 # the node's default K_O [1/s]
DISCRETISATION = 5e-3       # allowed |observer - truth| in free motion [N·m]
BASE_SEC = 1_700_000_000    # stamps of a wall clock: the estimate must not lose digits
THRESHOLDS = [2.0, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0]  # [N·m]
KNOWN = (0.0, 3.0, -15.0, 0.2, 0.0, 0.0)          # a tool pressed on a fixture, known
ESTIMATES = ('~/estimated_external_torques', '~/estimated_wrench', '~/contact')
PUSH_ON, PUSH_OFF = 1.0, 2.0


@functools.lru_cache(maxsize=None)
def panda():
    """Return the core model (plant) and the plant's friction."""
    return DynamicsModel.from_robot_name('panda'), Friction([0.3] * 7, [0.5] * 7, 0.05)


@functools.lru_cache(maxsize=None)
def plant(known=False):
    """Simulate 3 s at 1 kHz, pushed with SAMPLE_WRENCH from 1 to 2 s (and KNOWN all along)."""
    model, friction = panda()
    return push.simulate(model, friction, 3.0, 1000.0, ((PUSH_ON, PUSH_OFF),), SAMPLE_WRENCH,
                         known=KNOWN if known else None)


def harness(context, subscribed=ESTIMATES, **parameters):
    """A node with the plant's friction; ``subscribed`` outputs listened to."""
    node = Harness(context, subscribed=False, friction__sign_epsilon=0.05, **parameters)
    for topic in subscribed:
        node.subscribed[topic] = True
    return node


def stamp_of(t):
    """Return the header stamp of plant time t [s] (on a wall-clock-sized base)."""
    ns = int(round(t * 1e9))
    return Time(sec=BASE_SEC + ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def feed(node, run, reference=False):
    """Feed every plant sample; return the estimates and contact flags the node published.

    With ``reference`` each sample's exact qdd goes to ~/reference_acceleration first.
    """
    names = list(node.model.joint_names)
    steps = run['t'].size
    est = np.full((steps, len(names)), np.nan)
    contact = np.zeros(steps, dtype=bool)
    for k in range(steps):
        if reference:
            node.node._on_reference(JointTrajectory(joint_names=names, points=[
                JointTrajectoryPoint(accelerations=[float(a) for a in run['qdd'][k]])]))
        msg = JointState(name=names, position=[float(x) for x in run['q'][k]],
                         velocity=[float(x) for x in run['qd'][k]],
                         effort=[float(x) for x in run['tau'][k]])
        msg.header.stamp = stamp_of(run['t'][k])
        out = node.sample(msg, refresh=k == 0)
        if '~/estimated_external_torques' in out:
            est[k] = out['~/estimated_external_torques'].effort
        if '~/contact' in out:
            contact[k] = out['~/contact'].data
    assert not np.isnan(est).any(), 'a sample with efforts published no estimate'
    return est, contact


def window(run, start, stop):
    """Return the mask of samples with start <= t < stop."""
    return (run['t'] >= start) & (run['t'] < stop)


class Warnings:
    """Records the node's warning lines (its ThrottledLog's logger)."""

    def __init__(self, node):
        self.lines = []
        self._logger = node.node.log.logger
        node.node.log.logger = self

    def warning(self, text):
        """Record a warning."""
        self.lines.append(text)

    def __getattr__(self, name):
        return getattr(self._logger, name)


def diagnostics(node):
    """Return {status suffix: (level, message, values)} of the node's /diagnostics now."""
    sent = []
    node.node.topics['/diagnostics'].publish = sent.append
    node.node._publish_diagnostics()
    return {s.name.split(': ', 1)[1]: (s.level, s.message, {v.key: v.value for v in s.values})
            for s in sent[0].status}


def test_observer_converges_while_moving_and_ignores_free_motion(context):
    """Moving arm, 1 kHz: ~0 before the push, J^T h_e within the filter bound after 5/K_O."""
    node = harness(context, contact__torque_thresholds=THRESHOLDS)
    warnings = Warnings(node)
    try:
        run = plant()
        est, contact = feed(node, run)
        true = run['true']
        assert np.abs(true).max() > 10.0, 'the push loads the joints'
        free = window(run, 0.0, PUSH_ON) | window(run, PUSH_OFF + 10.0 / GAIN, 3.0)
        assert np.abs(est[free]).max() < DISCRETISATION, np.abs(est[free]).max()
        on = window(run, PUSH_ON, PUSH_OFF)
        rate = np.abs(np.diff(true[on], axis=0)).max(axis=0) * 1000.0  # max |dtau_ext/dt|
        settled = window(run, PUSH_ON + 5.0 / GAIN, PUSH_OFF)
        error = np.abs(est[settled] - true[settled]).max(axis=0)
        bound = np.abs(true[on][0]) * math.exp(-5.0) + rate / GAIN + DISCRETISATION
        assert (error <= bound).all(), f'error {error} > bound {bound}'
        assert error.max() < 0.05 * np.abs(true).max()
        k = int(np.flatnonzero(run['t'] >= PUSH_ON + 1.0 / GAIN)[0])
        loaded = np.abs(true[k]) > 5.0
        assert_allclose(est[k][loaded] / true[k][loaded], np.full(loaded.sum(),
                        1.0 - math.exp(-1.0)), 0.03, 'one time constant after the onset')
        # Contact: one onset within the rise time of the first joint to cross, one release.
        edges = run['t'][np.flatnonzero(np.diff(contact.astype(int))) + 1]
        assert edges.size == 2, edges
        first = np.flatnonzero(run['t'] >= PUSH_ON)[0]
        reach = min(-math.log(1.0 - th / abs(x)) / GAIN
                    for x, th in zip(true[first], THRESHOLDS) if abs(x) > th)
        assert PUSH_ON <= edges[0] <= PUSH_ON + reach + 0.002, edges
        assert PUSH_OFF < edges[1] < PUSH_OFF + 5.0 / GAIN, edges
        onsets = [line for line in warnings.lines if line.startswith('contact #')]
        assert len(onsets) == 1 and 'panda_joint' in onsets[0], warnings.lines
        _, message, values = diagnostics(node)['external torques']
        assert values['contact_count'] == '1' and values['in_contact'] == 'False'
        assert float(values['last_onset_stamp']) == pytest.approx(BASE_SEC + edges[0],
                                                                  abs=1e-3)
        assert values['estimator'] == 'momentum_observer' and 'no contact' in message
    finally:
        node.close()


def test_inverse_dynamics_with_zero_qdd_is_off_by_b_qdd(context):
    """acceleration_source zero: tau_ext - truth = B(q) qdd, large while the arm moves."""
    node = harness(context, external_torque_estimator='inverse_dynamics')
    try:
        run = plant()
        est, _ = feed(node, run)
        model, _ = panda()
        Bqdd = np.array([model.inertia(q) @ a for q, a in zip(run['q'], run['qdd'])])
        assert_allclose(est - run['true'], Bqdd, 1e-8, 'residual - truth vs B qdd')
        free = window(run, 0.0, PUSH_ON)
        assert np.abs(est[free]).max() > 0.2 * np.abs(run['true']).max()
        assert np.abs(est - run['true']).max() > np.abs(run['true']).max()
    finally:
        node.close()


def test_both_estimators_agree_in_sign_on_the_same_push(context):
    """With the exact qdd, inverse dynamics is the truth; the settled observer agrees."""
    observer = harness(context)
    exact = harness(context, external_torque_estimator='inverse_dynamics',
                    acceleration_source='topic')
    try:
        run = plant()
        obs, _ = feed(observer, run)
        ident, _ = feed(exact, run, reference=True)
        assert_allclose(ident, run['true'], 1e-8, 'inverse dynamics, exact qdd')
        settled = window(run, PUSH_ON + 5.0 / GAIN, PUSH_OFF)
        big = np.abs(run['true'][settled]) > 1.0
        assert big.sum() > 1000
        for est in (obs, ident):
            assert (np.sign(est[settled][big]) == np.sign(run['true'][settled][big])).all()
        assert np.abs(obs[settled] - ident[settled]).max() < 0.05 * np.abs(run['true']).max()
    finally:
        observer.close()
        exact.close()


def known_wrench(node):
    """Give the node KNOWN on ~/external_wrench, in base axes."""
    msg = WrenchStamped()
    msg.header.frame_id = 'panda_link0'
    f, m = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, m.x, m.y, m.z = KNOWN
    node.node._on_wrench(msg)


def test_a_known_wrench_is_not_estimated_again(context):
    """KNOWN pressed all along and published on ~/external_wrench: only the push shows."""
    observer = harness(context, wrench_timeout=0.0)
    exact = harness(context, external_torque_estimator='inverse_dynamics',
                    acceleration_source='topic', wrench_timeout=0.0)
    try:
        run = plant(known=True)
        assert np.abs(run['known']).max() > 5.0, 'the known wrench loads the joints'
        for node in (observer, exact):
            known_wrench(node)
        ident, _ = feed(exact, run, reference=True)
        assert_allclose(ident, run['true'], 1e-8, 'inverse dynamics: the push alone')
        obs, _ = feed(observer, run)
        free = window(run, 0.0, PUSH_ON) | window(run, PUSH_OFF + 10.0 / GAIN, 3.0)
        assert np.abs(obs[free]).max() < DISCRETISATION
        settled = window(run, PUSH_ON + 5.0 / GAIN, PUSH_OFF)
        assert np.abs(obs[settled] - run['true'][settled]).max() < \
            0.05 * np.abs(run['true']).max()
    finally:
        observer.close()
        exact.close()
